"""The scenario's clutter (``radar.clutter``) and track-loss (``track_loss``) sections.

Clutter is false detections: per scan a Poisson number, uniform in range x bearing x
elevation over the radar's tracking region around the target (radar_ekf/sensor/clutter.py says
which region and why), of a density given either per unit of measurement space or as the
expected number inside the radar's noise gate. docs/clutter.md gives the definitions."""

from __future__ import annotations

import math
from typing import Annotated

from pydantic import Field, model_validator

from radar_ekf.scenario.fields import StrictModel

MAX_DETECTIONS_PER_SCAN = 2000  # a scan past this (simulated on average, or read from a file) is refused
NOISE_GATE_PROBABILITY = 0.99  # the gate of ``per_gate``: (z - h)^T R^-1 (z - h) <= chi2_3(0.99) = 11.34


class Clutter(StrictModel):
    """False alarms: a Poisson number per scan, uniform in (range, bearing, elevation) over a
    region of two lattice cells a side, ``cell_sigmas`` standard deviations of each
    measurement wide (the radar's cells around the target, radar_ekf/sensor/clutter.py). Give exactly
    one of ``density_per_m_rad2`` and ``per_gate``."""

    density_per_m_rad2: float | None = Field(
        default=None, ge=0.0, le=1e12, description="false alarms per m x rad x rad of (range, bearing, elevation)"
    )
    per_gate: float | None = Field(
        default=None,
        ge=0.0,
        le=1000.0,
        description="expected false alarms inside the radar's noise gate (z - h)^T R^-1 (z - h) <= chi2_3(0.99) "
        "(the ellipsoid of volume 4/3 pi 11.34^1.5 sigma_r sigma_b sigma_e)",
    )
    cell_sigmas: list[Annotated[float, Field(ge=2.0, le=500.0)]] = Field(
        default_factory=lambda: [40.0, 12.0, 12.0],
        min_length=3,
        max_length=3,
        description="the side of the lattice cells clutter is simulated in, in standard deviations of range, "
        "bearing and elevation: the region is 2 cells a side, and the target lies at least half a cell inside it",
    )
    bound_gate_probability: float = Field(
        default=0.99, gt=0.0, lt=1.0, description="P_G of the clutter bound's information reduction factor"
    )

    def density(self, sigmas: tuple[float, float, float]) -> float:
        """lambda, false alarms per m x rad x rad, for noise ``sigmas`` (m, rad, rad): as given,
        or ``per_gate`` over the noise gate's volume c_3 gamma^(3/2) sigma_r sigma_b sigma_e."""
        if self.density_per_m_rad2 is not None:
            return float(self.density_per_m_rad2)
        from radar_ekf.stats import chi2_quantile  # scipy.special: 0.3 s, paid by scenarios with clutter only

        gate = 4.0 / 3.0 * math.pi * chi2_quantile(NOISE_GATE_PROBABILITY, 3) ** 1.5 * math.prod(sigmas)
        return float(self.per_gate or 0.0) / float(gate)

    def expected_per_scan(self, sigmas: tuple[float, float, float]) -> float:
        """The mean count of false alarms in a scan's whole region, prod(2 cell_sigmas sigma) in volume."""
        return self.density(sigmas) * math.prod(2.0 * c * s for c, s in zip(self.cell_sigmas, sigmas, strict=True))

    @model_validator(mode="after")
    def _one_density(self) -> Clutter:
        if (self.density_per_m_rad2 is None) == (self.per_gate is None):
            raise ValueError("give exactly one of density_per_m_rad2 and per_gate")
        return self


DEFAULT_ENVELOPE_SPEED_MPS = 1000.0  # Mach 3: past any aircraft a surveillance radar tracks
DEFAULT_ENVELOPE_RANGE_M = 1e6  # 1000 km: past any radar's horizon for a target below 20 km


class TrackLoss(StrictModel):
    """When a run's track counts as lost (docs/compare.md, "Track loss and divergence"), in every
    scenario: from the first of ``scans`` consecutive scans at which the estimate's predicted
    measurement h(x) lies more than ``sigmas`` measurement standard deviations (the Mahalanobis
    distance with R) from the truth's, or from the first scan at which the estimate leaves the
    physical envelope (a speed above ``max_speed_mps``, a distance from the radar above
    ``max_range_m``): the run has diverged there, and nothing after it is scored. A lost run
    stays lost."""

    sigmas: float = Field(default=10.0, gt=0.0, le=1e6, description="the distance, in R's standard deviations")
    scans: int = Field(default=5, ge=1, le=100_000, description="consecutive scans past it")
    max_speed_mps: float = Field(
        default=DEFAULT_ENVELOPE_SPEED_MPS, gt=0.0, le=1e6, description="an estimate faster than this has diverged"
    )
    max_range_m: float = Field(
        default=DEFAULT_ENVELOPE_RANGE_M, gt=0.0, le=1e9, description="an estimate farther than this has diverged"
    )
