"""Layer 6, tools built on :class:`liescrew.Robot`: simulation and the free rigid body, identification, sweeps on
Dask, the comparison with Pinocchio, symbolic forms by tracing the kernels onto SymPy.
"""
