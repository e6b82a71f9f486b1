"""Print the environment (as shell exports) that turns this machine's SIMD code paths down
one level: NumPy's highest dispatch target found (X86_V4 on AVX-512, X86_V3 on AVX2),
OpenBLAS's kernels to those of a CPU without AVX2 (Sandybridge), numba's to a plain x86-64."""

from __future__ import annotations

from numpy._core._multiarray_umath import __cpu_features__ as found  # what this CPU has

levels = [level for level in ("X86_V4", "X86_V3") if found.get(level)]
disabled = " ".join(levels[:1] + (["AVX512_ICL", "AVX512_SPR"] if levels[:1] == ["X86_V4"] else []))
print(f"export NPY_DISABLE_CPU_FEATURES='{disabled}'")
print("export OPENBLAS_CORETYPE=Sandybridge")
print("export NUMBA_CPU_NAME=generic")
print(f"echo 'code paths turned down: NumPy without {disabled or 'nothing'}, OpenBLAS Sandybridge, numba generic'")
