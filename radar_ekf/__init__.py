"""radar-ekf: tracking a manoeuvring target from a moving observer with 3-D radar
measurements, filterpy's Extended Kalman Filter and a chi-square manoeuvre detector
(after Jahan et al.; the model as corrected in MODEL.md), compared with a fading-memory
detector, an IMM and an unscented filter.

The library API (docs/api.md) is importable from here; the names load on first use, so
``radar-ekf --help`` does not pay for numpy, pandas and filterpy::

    import radar_ekf as rk
    scenario = rk.load_scenario("scenarios/s2.yaml")
    rk.run_scenario(scenario).convergence
"""

from __future__ import annotations

import importlib
import typing

from radar_ekf.version import __version__

if typing.TYPE_CHECKING:
    from radar_ekf.api import (
        Comparison,
        MonteCarlo,
        Run,
        compare_filters,
        load_scenario,
        monte_carlo,
        run_scenario,
        run_sweep,
        simulate_run,
        tune,
    )
    from radar_ekf.errors import InputError
    from radar_ekf.scenario.schema import Scenario

_EXPORTS = {
    "Comparison": "radar_ekf.api",
    "MonteCarlo": "radar_ekf.api",
    "Run": "radar_ekf.api",
    "compare_filters": "radar_ekf.api",
    "load_scenario": "radar_ekf.api",
    "monte_carlo": "radar_ekf.api",
    "run_scenario": "radar_ekf.api",
    "simulate_run": "radar_ekf.api",
    "run_sweep": "radar_ekf.api",
    "tune": "radar_ekf.api",
    "InputError": "radar_ekf.errors",
    "Scenario": "radar_ekf.scenario.schema",
}
__all__ = [
    "Comparison",
    "InputError",
    "MonteCarlo",
    "Run",
    "Scenario",
    "__version__",
    "compare_filters",
    "load_scenario",
    "monte_carlo",
    "run_scenario",
    "run_sweep",
    "simulate_run",
    "tune",
]


def __getattr__(name: str) -> typing.Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'radar_ekf' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)


def __dir__() -> list[str]:
    return __all__
