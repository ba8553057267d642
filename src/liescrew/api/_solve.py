"""Solving ``M(q) q̈ = rhs``, shared by :class:`~liescrew.api.robot.Robot` and the mimic robot
(:mod:`liescrew.api.mimic`): the check that names the joint of a singular ``M`` from ABA's pivots
(:func:`check_pivots`; the other solves are ``M = Lᵀ D L``'s, :func:`liescrew.algorithms.taskspace.mass_solve`), and
forward dynamics' derivatives ``∂q̈/∂x = −M⁻¹ ∂τ/∂x`` (:func:`forward_dynamics_derivatives`).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

from liescrew.multibody import space

Array = NDArray[np.float64]


def check_pivots(robot, pivot: Array, scale: Array, what: str, deepest: bool) -> None:
    """``pivot``, ``scale``: ``(..., n)``. Raises ``LinAlgError`` naming the first singular configuration's batch
    index and its joint: ABA's deepest (the one the others inherit from, ``deepest``) or the first pivot that
    fails (a factorisation from the root: the later ones follow from it); rows of non-finite input are skipped
    (:func:`liescrew.multibody.space.check_pivots`, the one check of every factorisation of ``M``)."""
    space.check_pivots(robot, pivot, scale, what, deepest)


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
