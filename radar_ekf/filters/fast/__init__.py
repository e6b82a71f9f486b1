"""The fast engine: numba kernels, one module per filter family (``ekf``, ``imm``), over the
shared compiled step (``steps``), small-matrix operations (``linalg``) and the marshalling of
setups into arrays (``marshal``). Imported only when the fast engine is used, so numba's
start-up is paid only then."""
