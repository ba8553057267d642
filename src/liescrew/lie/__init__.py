"""Layer 1, the algebra: SO(3), SE(3) and spatial inertias, on plain arrays.

:mod:`~liescrew.lie.soa` writes each operation once over components (a float, a NumPy row with the batch axis
last, a tracer node, a SymPy expression); :mod:`~liescrew.lie.so3`, :mod:`~liescrew.lie.se3` and
:mod:`~liescrew.lie.inertia` are the public batch-first form; :mod:`~liescrew.lie.consistency` the one
physical-consistency test of an inertia. Imports nothing else of liescrew.
"""
