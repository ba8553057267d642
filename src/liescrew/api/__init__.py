"""Layer 5, the user's API: :class:`~liescrew.api.robot.Robot` (the immutable model and its methods),
:mod:`~liescrew.api.policy` (the one state policy every public method goes through) and
:mod:`~liescrew.api.mimic` (mimic joints as a projection). Imports the layers below.
"""
