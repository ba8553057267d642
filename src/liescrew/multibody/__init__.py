"""Layer 2, the multibody model: the URDF reader (the only module that imports yourdfpy), the shipped and random
robots, the coordinate spaces (fixed, floating, mimic) and the free base's group, forward kinematics, the checks of
arguments and the batching of states. Imports only :mod:`liescrew.lie` and :mod:`liescrew.errors`.
"""
