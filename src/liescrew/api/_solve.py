"""Forward dynamics' derivatives, shared by :class:`~liescrew.api.robot.Robot` and the mimic robot
(:mod:`liescrew.api.mimic`): ``∂q̈/∂x = −M⁻¹ ∂τ/∂x``
(:func:`forward_dynamics_derivatives`, ``M⁻¹`` that of ``inverse_mass_matrix``). The solves themselves are ABA's and
``M = Lᵀ D L``'s (:func:`liescrew.algorithms.taskspace.mass_solve`), their pivots checked by
:func:`liescrew.multibody.space.check_pivots`.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]


def forward_dynamics_derivatives(
    robot,
    q: ArrayLike,
    qd: ArrayLike,
    tau: ArrayLike,
    friction: bool,
    friction_smoothing: float | None,
    wrenches: Mapping[str, ArrayLike] | None,
    wrench_frame: str,
) -> tuple[Array, Array, Array]:
    """``(∂q̈/∂q, ∂q̈/∂q̇, M⁻¹)`` at ``q̈ = robot.forward_dynamics(q, qd, tau, ...)``: from ``M q̈ + b = τ``,
    ``∂q̈/∂x = −M⁻¹ ∂τ/∂x`` with ``robot.inverse_dynamics_derivatives`` (any robot with those methods: the mimic
    robot's are in its own coordinates)."""
    parts: dict[str, object] = dict(friction=True, friction_smoothing=friction_smoothing) if friction else {}
    if wrenches:
        parts.update(wrenches=wrenches, wrench_frame=wrench_frame)
    qdd = robot.forward_dynamics(q, qd, tau, **parts)
    dq, dv = robot.inverse_dynamics_derivatives(
        q,
        qd,
        qdd,
        friction=friction,
        friction_smoothing=friction_smoothing,
        wrenches=wrenches,
        wrench_frame=wrench_frame,
    )
    Minv = robot.inverse_mass_matrix(np.broadcast_to(np.asarray(q, dtype=float), qdd.shape[:-1] + (robot.nq,)))
    return -Minv @ dq, -Minv @ dv, Minv
