"""The parts of ``τ`` that are not the actuation: friction ``τ_f``, external wrenches' ``τ_i = Σ J_linkᵀ W_link``
and the user's ``τ_o = torque_other(t, q, q̇)`` (:meth:`liescrew.api.robot.Robot.external_torque`), the checks
of their arguments (:func:`check_parts`, :func:`check_torque_other`, :func:`other_torque`: shared with the mimic
robot), and their derivatives, added to RNEA's (:func:`with_part_derivatives`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from liescrew.algorithms import jacobian
from liescrew.multibody import batch, checks

Array = NDArray[np.float64]


def friction_coefficients(
    robot, damping: Mapping[str, float] | Sequence[float] | None, friction: Mapping[str, float] | Sequence[float] | None
) -> tuple[Array, Array]:
    """``(b, f_c)``, each ``(n,)``: the robot's viscous and Coulomb coefficients with the given ones merged in (by
    joint name or one value per joint, each ≥ 0)."""

    def merged(current: np.ndarray, new, what: str) -> np.ndarray:
        if new is None:
            return current
        return checks.per_joint(robot, current, new, what, nonnegative=True)

    return merged(robot.damping, damping, "damping"), merged(robot.friction, friction, "friction")


def friction_torque(robot, qd: ArrayLike, smoothing: float | None) -> Array:
    """``τ_f = −b q̇ − f_c sign(q̇)`` (``−f_c tanh(q̇/ε)`` with ``smoothing = ε``), ``(..., nv)``; none on a free
    base."""
    robot._states(qd=qd)  # checks the shape
    qd = np.asarray(qd, dtype=float)
    if smoothing is not None:
        smoothing = checks.number(smoothing, "smoothing", positive=True)
    coulomb = np.sign(qd) if smoothing is None else np.tanh(qd / smoothing)
    b, f = robot.damping, robot.friction
    if robot.floating:  # friction acts on the joints only, never on the free base
        b, f = np.concatenate([np.zeros(6), b]), np.concatenate([np.zeros(6), f])
    return -b * qd - f * coulomb


def external_torque(
    robot,
    q: ArrayLike,
    qd: ArrayLike,
    t: float,
    wrenches: Mapping[str, ArrayLike] | None,
    wrench_frame: str,
    friction: bool,
    friction_smoothing: float | None,
    torque_other: Callable | None,
) -> Array:
    """``τ_f + τ_i + τ_o``, ``(..., nv)``, each as asked (see :meth:`liescrew.api.robot.Robot.external_torque`)."""
    lead, (qf, _) = robot._states(q=q, qd=qd)
    smoothing, Ws = check_parts(robot, friction_smoothing, wrenches, wrench_frame, lead)
    check_torque_other(torque_other)
    t = checks.number(t, "t")
    tau = np.zeros(lead + (robot.nv,))
    if friction:
        tau = tau + robot.friction_torque(np.broadcast_to(np.asarray(qd, dtype=float), lead + (robot.nv,)), smoothing)
    if Ws:
        Bn = qf.shape[0]
        names = list(Ws)
        kernel = lambda q, *W: jacobian.wrench_torque(robot, q, dict(zip(names, W)), wrench_frame)  # noqa: E731
        tau = tau + batch.run(
            kernel, lead, [qf] + [W.reshape(Bn, 6) for W in Ws.values()], (robot.nv,), chunk=batch.chunk_for(robot.nv)
        )
    if torque_other is not None:
        tau = tau + other_torque(
            torque_other, t, np.asarray(q, dtype=float), np.asarray(qd, dtype=float), lead + (robot.nv,)
        )
    return tau


def check_parts(
    robot,
    friction_smoothing: float | None,
    wrenches: Mapping[str, ArrayLike] | None,
    wrench_frame: str,
    lead: tuple[int, ...],
) -> tuple[float | None, dict[str, Array]]:
    """The checks of :meth:`~liescrew.api.robot.Robot.external_torque`'s arguments, shared by every method that
    takes them (the derivatives too): ``(smoothing or None, {link: W broadcast to lead + (6,)})``."""
    if wrench_frame not in jacobian.FRAMES:
        raise ValueError(
            f"wrench_frame must be one of {', '.join(map(repr, jacobian.FRAMES))}, got "
            f"{wrench_frame!r}" + checks.closest(wrench_frame, jacobian.FRAMES)
        )
    if friction_smoothing is not None:
        friction_smoothing = checks.number(friction_smoothing, "friction_smoothing", positive=True)
    if wrenches is None:
        return friction_smoothing, {}
    if isinstance(wrenches, Mapping):
        for link in wrenches:
            jacobian.link_frame(robot, link)  # an unknown link is named with the closest ones
    found = checks.wrenches(wrenches, list(wrenches) if isinstance(wrenches, Mapping) else [], lead)
    out = {link: np.broadcast_to(W, lead + (6,)) for link, W in found.items()}
    return friction_smoothing, out


def check_torque_other(torque_other) -> None:
    """``torque_other`` is ``None`` or a function, else ``TypeError``."""
    if torque_other is not None and not callable(torque_other):
        raise TypeError(f"torque_other must be a function (t, q, qd) -> (..., n), got {type(torque_other).__name__}")


def other_torque(torque_other: Callable, t: float, q: Array, qd: Array, shape: tuple[int, ...]) -> Array:
    """``torque_other(t, q, qd)`` checked: numbers, finite, broadcasting to ``shape`` (``TypeError``/``ValueError``
    naming it otherwise); shared by :meth:`Robot.external_torque` and the mimic robot's."""
    raw = torque_other(t, q, qd)
    if raw is None:
        raise TypeError(f"torque_other returned None; it must return an array of shape {shape}")
    try:
        extra = np.asarray(raw, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"torque_other must return numbers of shape {shape}, got {type(raw).__name__}") from None
    try:
        extra = np.broadcast_to(extra, shape)
    except ValueError:
        raise ValueError(f"torque_other must return shape {shape}, got {extra.shape}") from None
    if not np.all(np.isfinite(extra)):
        raise ValueError("torque_other returned a non-finite value")
    return extra


def with_part_derivatives(
    robot,
    both: Array,
    q: ArrayLike,
    qd: ArrayLike,
    friction: bool,
    friction_smoothing: float | None,
    wrenches: Mapping[str, ArrayLike] | None,
    wrench_frame: str,
) -> tuple[Array, Array]:
    """``(∂τ/∂q, ∂τ/∂q̇)`` of ``τ_q = RNEA − τ_f − τ_i`` from RNEA's ``both = (∂/∂q, ∂/∂q̇)``, ``(..., 2, nv, nv)``:
    friction's ``diag(b)`` (and with ``friction_smoothing = ε`` the Coulomb part's ``f_c / (ε cosh²(q̇/ε))``) on
    the joints' diagonal of ``∂/∂q̇``, the wrenches' ``−∂(Σ Jᵀ W)/∂q`` (``W`` constant in ``wrench_frame``) on
    ``∂/∂q``."""
    from liescrew.algorithms import derivatives

    nv, o = robot.nv, robot.nv - robot.dof
    lead = both.shape[:-3]
    # the checks of what is differentiated (external_torque's)
    smoothing, Ws = check_parts(robot, friction_smoothing, wrenches, wrench_frame, lead)
    dq, dv = both[..., 0, :, :], both[..., 1, :, :]
    if friction:  # on the joints only, never on a free base
        qd = np.broadcast_to(np.asarray(qd, dtype=float), lead + (nv,))[..., o:]
        slope = np.broadcast_to(robot.damping, qd.shape)
        if smoothing is not None:
            eps = smoothing
            slope = slope + robot.friction / (eps * np.cosh(qd / eps) ** 2)
        j = np.arange(o, nv)
        dv = dv.copy()
        dv[..., j, j] += slope  # the joints' diagonal
    if Ws:
        Bn = int(np.prod(lead, dtype=np.int64))
        qf = np.broadcast_to(np.asarray(q, dtype=float), lead + (robot.nq,)).reshape(Bn, robot.nq)
        D = derivatives.wrench_torque_derivative(
            robot, qf, {link: W.reshape(Bn, 6) for link, W in Ws.items()}, wrench_frame
        )
        dq = dq - D.reshape(lead + (nv, nv))
    return dq, dv
