"""The environment (as shell exports) that turns this machine's code paths down a level, for
the committed-results tests (docs/numerical-contract.md):

* NumPy's highest SIMD dispatch target found (X86_V4 on AVX-512, X86_V3 on AVX2) disabled;
* OpenBLAS's kernels those of a CPU without AVX2 (Sandybridge);
* numba's code for a plain x86-64 (``NUMBA_CPU_NAME=generic``);
* glibc's libm functions those of a CPU without FMA and AVX2 (``GLIBC_TUNABLES``), the one
  emulated code path that moves numbers.

    python .ci/lower_simd.py            # print the exports; exit 1 if there is nothing to lower
    python .ci/lower_simd.py --check    # in that environment: exit 1 unless NumPy took them
"""

from __future__ import annotations

import os
import sys

from numpy.lib.introspect import opt_func_info

LEVELS = ("X86_V4", "X86_V3")  # NumPy 2.4's names of its x86-64 dispatch targets


def current_target() -> str:
    """The target NumPy dispatches float64 ``sin`` to here (``X86_V3``, ``baseline(X86_V2)``...)."""
    return str(opt_func_info("sin", "float64")["sin"]["dd"]["current"])


def main() -> int:
    if sys.argv[1:] == ["--check"]:
        disabled = os.environ.get("NPY_DISABLE_CPU_FEATURES", "").split()
        target = current_target()
        if not disabled or any(level in target for level in disabled[:1]):
            print(f"NumPy still dispatches to {target} (disabled: {disabled})", file=sys.stderr)
            return 1
        print(f"NumPy dispatches sin to {target}; {' '.join(f'{k}={os.environ.get(k)}' for k in EXPORTS)}")
        return 0
    top = next((level for level in LEVELS if level in current_target()), None)
    if top is None:
        print(f"no NumPy dispatch level to turn down here (sin runs {current_target()})", file=sys.stderr)
        return 1
    # The AVX-512 targets above X86_V4 go with it (NumPy accepts them named where absent).
    exports = {
        "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR" if top == "X86_V4" else top,
        "OPENBLAS_CORETYPE": "Sandybridge",
        "NUMBA_CPU_NAME": "generic",
        "GLIBC_TUNABLES": "glibc.cpu.hwcaps=-AVX2,-FMA",
    }
    for key, value in exports.items():
        print(f"export {key}='{value}'")
    return 0


EXPORTS = ("NPY_DISABLE_CPU_FEATURES", "OPENBLAS_CORETYPE", "NUMBA_CPU_NAME", "GLIBC_TUNABLES")

if __name__ == "__main__":
    sys.exit(main())
