"""Integrating the equation of motion ``M q̈ + C q̇ + N = τ_q + τ_f + τ_i + τ_o`` in time.

Arrays of a trajectory have time along the first axis: ``q`` is ``(T, ..., n)`` for initial states of shape
``(..., n)`` (a batch of initial states is integrated together).

Faults stop the run or are reported, never computed through: a state that stops being finite raises
:class:`NonFiniteState` naming the time and the first non-finite coordinate; a joint that leaves its URDF limits is
warned about once per joint (:class:`JointLimitWarning`), or clamped, or raises :class:`JointLimitError`
(``limits="warn" | "clamp" | "error" | "ignore"``). With ``contacts`` (:mod:`liescrew.algorithms.contacts`) the motion is
constrained (holonomic contacts held where they are at ``q0``, Baumgarte-stabilised) and the trajectory records
the contact forces and the constraint's drift.
"""

from __future__ import annotations

import sys
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from liescrew.api.policy import flat_states
from liescrew.lie import se3
from liescrew.multibody import checks

Array = NDArray[np.float64]
METHODS = ("rk4", "symplectic_euler")
LIMITS = ("warn", "clamp", "error", "ignore")
LIMIT_TOLERANCE = 1e-9  # rad or m past a URDF limit before a joint counts as having left it
BAUMGARTE = (100.0, 20.0)  # (kp, kd) for contacts: ë + 20 ė + 100 e = 0, critically damped at 10 rad/s


class NonFiniteState(FloatingPointError):
    """The simulated state stopped being finite (the message names the time and the coordinate)."""


class JointLimitError(ValueError):
    """A joint left its URDF limits under ``limits="error"``."""


class JointLimitWarning(UserWarning):
    """A joint left its URDF limits (once per joint and run)."""


@dataclass(frozen=True)
class Trajectory:
    """``t`` (T,); ``q``, ``qd``, ``qdd``, ``tau`` (T, ..., n) — ``tau`` is the actuation τ_q applied —;
    ``kinetic``, ``potential`` (T, ...)."""

    t: Array
    q: Array
    qd: Array
    qdd: Array
    tau: Array
    kinetic: Array
    potential: Array
    contact_forces: Array | None = None  # (T, ..., m): λ of each contact, stacked (liescrew.algorithms.contacts)
    constraint_error: Array | None = None  # (T, ..., m): the contacts' position errors e(q)

    @property
    def energy(self) -> Array:
        """``K + P`` along the trajectory."""
        return self.kinetic + self.potential

    @property
    def drift(self) -> Array | None:
        """``max |e(q)|`` over the contacts' rows, ``(T, ...)`` (``None`` without contacts)."""
        return None if self.constraint_error is None else np.abs(self.constraint_error).max(axis=-1)


class _Progress:
    """A progress bar on stderr (tqdm), drawn only when stderr is a terminal: no ``\\r`` frames in a log file."""

    def __init__(self, total: int, enabled: bool, label: str = "simulating"):
        self.bar = None
        if enabled and total > 0 and sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(
                total=total,
                desc=label,
                file=sys.stderr,
                mininterval=0.2,
                leave=True,
                bar_format="{desc} [{bar:25}] {percentage:3.0f}% {elapsed}<{remaining}",
            )
        self.done = 0

    def __call__(self, k: int) -> None:
        if self.bar is None:
            return
        self.bar.update(k - self.done)
        self.done = k
        if k >= self.bar.total:
            self.bar.close()


def integrate(
    acceleration: Callable[[float, Array, Array], Array],
    q0: ArrayLike,
    qd0: ArrayLike,
    t_final: float,
    dt: float,
    method: str = "rk4",
    *,
    progress: bool = False,
    retract: Callable[[Array, Array], Array] | None = None,
    dexpinv: Callable[[Array, Array], Array] | None = None,
    names: tuple[tuple[str, ...], tuple[str, ...]] | None = None,
    after_step: Callable[[float, Array, Array], tuple[Array, Array]] | None = None,
) -> tuple[Array, Array, Array]:
    """Integrates ``q̈ = acceleration(t, q, q̇)`` from ``(q0, q̇0)``; returns ``t`` (T,), ``q``, ``q̇`` (T, ..., n).

    ``method="rk4"``: classical Runge–Kutta 4 on ``(q, q̇)``. ``"symplectic_euler"``: semi-implicit Euler,
    ``q̇_{k+1} = q̇_k + h q̈(q_k, q̇_k)``, ``q_{k+1} = q_k + h q̇_{k+1}`` (first order, bounded energy error).

    On a Lie group (a floating robot's SE(3) × Rⁿ) ``retract(q, θ)`` is ``q ⊕ θ`` (``H exp(θ̂)``) and ``dexpinv(θ,
    ξ)`` is ``dexp_{−θ}⁻¹ ξ`` to third order: RK4 becomes Runge–Kutta–Munthe-Kaas 4 (stages ``q_k ⊕ θ``, ``θ̇ =
    dexp_{−θ}⁻¹ v``), never a sum of group elements. Without them (``q + θ``, identity) it is the classical RK4.

    After each step the state must be finite, else :class:`NonFiniteState` names the time and the first non-finite
    coordinate (``names``: the labels of ``q``'s and ``q̇``'s entries); ``after_step(t, q, q̇) -> (q, q̇)`` may then
    change it (joint limits).
    """
    checks.choice(method, METHODS, "method")
    steps, h = steps_of(t_final, dt)
    plus = retract if retract is not None else (lambda q, th: q + th)
    dinv = dexpinv if dexpinv is not None else (lambda th, xi: xi)
    q, qd = _initial(q0, qd0)
    check_memory(steps, q.size + qd.size)
    Q = np.empty((steps + 1,) + q.shape)
    QD = np.empty((steps + 1,) + qd.shape)
    Q[0], QD[0] = q, qd
    bar = _Progress(steps, progress)
    rates = lambda t, q, v: (v, acceleration(t, q(), v))  # noqa: E731  (the velocity is the state's second half: ξ = q̇, ẋ = q̈)
    for k in range(steps):
        t = k * h
        if method == "rk4":
            q, qd = _rkmk4_step(rates, t, q, qd, h, plus, dinv)
        else:
            qd = qd + h * acceleration(t, q, qd)
            q = plus(q, h * qd)
        if not (np.isfinite(q).all() and np.isfinite(qd).all()):
            _non_finite((k + 1) * h, q, qd, names)
        if after_step is not None:
            q, qd = after_step((k + 1) * h, q, qd)
        Q[k + 1], QD[k + 1] = q, qd
        bar(k + 1)
    return h * np.arange(steps + 1), Q, QD


def _rkmk4_step(
    rates: Callable[[float, Callable[[], Array], Array], tuple[Array, Array]],
    t: float,
    g: Array,
    x: Array,
    h: float,
    retract: Callable[[Array, Array], Array],
    dexpinv: Callable[[Array, Array], Array],
) -> tuple[Array, Array]:
    """One Runge–Kutta–Munthe-Kaas 4 step of ``ġ = g ξ̂``, ``ẋ = f`` from ``(g, x)`` at ``t``: ``rates(t, g, x) ->
    (ξ, f)``, its ``g`` a callable giving the stage's group element (computed only if asked). The stages live in
    the Lie algebra, ``g ⊕ θ = retract(g, θ)`` with ``θ̇ = dexpinv(θ, ξ)`` (:func:`liescrew.lie.se3.dexpinv` on
    SE(3); ``q + θ`` and the identity make it the classical RK4); ``x`` is a vector. Returns ``(g, x)`` at
    ``t + h``. The one copy of the method: :func:`integrate` and :func:`liescrew.tools.rigid_body.simulate`."""
    xi1, f1 = rates(t, lambda: g, x)
    th2 = 0.5 * h * xi1
    xi2, f2 = rates(t + 0.5 * h, lambda: retract(g, th2), x + 0.5 * h * f1)
    k2 = dexpinv(th2, xi2)
    th3 = 0.5 * h * k2
    xi3, f3 = rates(t + 0.5 * h, lambda: retract(g, th3), x + 0.5 * h * f2)
    k3 = dexpinv(th3, xi3)
    th4 = h * k3
    xi4, f4 = rates(t + h, lambda: retract(g, th4), x + h * f3)
    k4 = dexpinv(th4, xi4)
    return retract(g, (h / 6.0) * (xi1 + 2.0 * k2 + 2.0 * k3 + k4)), x + (h / 6.0) * (f1 + 2.0 * f2 + 2.0 * f3 + f4)


def steps_of(t_final: float, dt: float) -> tuple[int, float]:
    """``(steps, dt)`` of a run of ``t_final`` seconds (finite, ≥ 0: 0 records the initial state only) at step
    ``dt`` (finite, > 0): ``round(t_final / dt)`` steps, at most :data:`liescrew.multibody.checks.MAX_SAMPLES`."""
    h = checks.number(dt, "dt", positive=True)
    T = checks.number(t_final, "t_final", nonnegative=True)
    n = T / h
    if not n <= checks.MAX_SAMPLES:
        raise ValueError(
            f"t_final / dt must be at most {checks.MAX_SAMPLES:.0e} steps, got {n:.3g} (t_final={T:g}, dt={h:g})"
        )
    return int(round(n)), h


def check_memory(steps: int, numbers: int) -> None:
    """Refuses a trajectory of ``steps + 1`` samples of ``numbers`` floats each that would not fit in memory
    (:func:`liescrew.multibody.checks.memory`), before it is allocated."""
    checks.memory(8.0 * (steps + 1) * numbers, "t_final / dt", f"a trajectory of {steps + 1:.6g} samples")


def _initial(q0: ArrayLike, qd0: ArrayLike) -> tuple[Array, Array]:
    """``(q0, q̇0)`` as float arrays whose leading axes are broadcast together (one ``q̇0`` for a batch of ``q0``,
    or the other way round), ``(..., nq)`` and ``(..., nv)``."""
    q = checks.real_array(q0, "q0", "numbers of shape (..., nq)")
    qd = checks.real_array(qd0, "qd0", "numbers of shape (..., nv)")
    if q.ndim == 0 or qd.ndim == 0:
        raise ValueError(f"q0 and qd0 must be arrays (..., n), got shapes {q.shape} and {qd.shape}")
    try:
        lead = np.broadcast_shapes(q.shape[:-1], qd.shape[:-1])
    except ValueError:
        raise ValueError(
            f"the leading batch axes of q0{q.shape} and qd0{qd.shape} disagree; expected the same leading axes "
            "(or one of them a single state)"
        ) from None
    return np.array(np.broadcast_to(q, lead + q.shape[-1:])), np.array(np.broadcast_to(qd, lead + qd.shape[-1:]))


def _non_finite(t: float, q: Array, qd: Array, names) -> None:
    for what, x, labels in (("q", q, names[0] if names else None), ("qd", qd, names[1] if names else None)):
        bad = ~np.isfinite(x)
        if bad.any():
            idx = tuple(int(i) for i in np.argwhere(bad)[0])
            k = idx[-1]
            label = labels[k] if labels else str(k)
            where = f" (initial state {idx[:-1] if len(idx) > 2 else idx[0]} of the batch)" if len(idx) > 1 else ""
            raise NonFiniteState(
                f"the simulated state stopped being finite at t = {t:.6g} s: {what}[{label}] = "
                f"{x[idx]}{where}; the run is stopped (an unstable controller or a too large dt?)"
            )


def _base_dexpinv(theta: Array, xi: Array) -> Array:
    """:func:`liescrew.lie.se3.dexpinv` on the base block of ``(…, 6 + n)`` (the joints' part is Euclidean:
    identity)."""
    return np.concatenate([se3.dexpinv(theta[..., :6], xi[..., :6]), xi[..., 6:]], axis=-1)


def _limited_joints(robot) -> tuple[tuple[str, ...], Array, Array, Array, Array]:
    """``(names, G, b, lower, upper)`` of every joint, its position an affine function of the robot's joint
    coordinates ``x``: ``G x + b``, ``G`` ``(k, dof)``, and its URDF limits (±inf where it has none, so that it never
    leaves them). A mimic robot's mimic joints are among them (their positions computed from the joints they follow,
    :class:`liescrew.multibody.space.MimicSpace`); every other robot's joints are its coordinates (``G = 1``,
    ``b = 0``)."""
    sp = robot.space
    if sp.kind == "mimic":
        names, G, b, lo, hi = sp.full.joint_names, sp.G, sp.offset, sp.full.lower, sp.full.upper
    else:
        names, G, b, lo, hi = robot.joint_names, np.eye(robot.dof), np.zeros(robot.dof), robot.lower, robot.upper
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    lo, hi = np.where(np.isfinite(lo), lo, -np.inf), np.where(np.isfinite(hi), hi, np.inf)
    return tuple(names), np.asarray(G), np.asarray(b), lo, hi


def _clamp(x: Array, v: Array, G: Array, b: Array, below: Array, above: Array, lo: Array, hi: Array) -> None:
    """Stops each joint that left its limits at the limit, in place on the joint coordinates ``x`` and rates ``v``
    ``(B, dof)``: the coordinate that moves it (``G``'s one non-zero entry in its row: itself, or the joint a mimic
    joint follows) is set where the joint is at its limit, and that coordinate's rate is zeroed where it points the
    joint outwards (its sign through the multiplier)."""
    for j in np.nonzero((below | above).any(axis=0))[0]:
        k = int(np.argmax(np.abs(G[j])))
        g = G[j, k]
        for rows, limit, outwards in ((below[:, j], lo[j], -1.0), (above[:, j], hi[j], 1.0)):
            if rows.any():
                x[rows, k] = (limit - b[j]) / g
                going = rows & (outwards * g * v[:, k] > 0)
                v[going, k] = 0.0  # stopped at the limit


def _limit_guard(robot, mode: str) -> Callable[[float, Array, Array], tuple[Array, Array]] | None:
    """The ``after_step`` of :func:`integrate` for the joints' URDF limits (``mode`` in :data:`LIMITS`): warn once
    per joint, clamp (the joint stops at its limit: its rate is zeroed if it points outwards), or raise. A mimic
    robot's mimic joints are held to their own limits too (:func:`_limited_joints`)."""
    if mode not in LIMITS:
        raise ValueError(f"limits must be one of {', '.join(map(repr, LIMITS))}, got {mode!r}")
    names, G, b, lo, hi = _limited_joints(robot)
    if mode == "ignore" or not (np.isfinite(lo) | np.isfinite(hi)).any():
        return None
    oq, ov, n = robot.nq - robot.dof, robot.nv - robot.dof, robot.dof
    plain = robot.space.kind != "mimic"  # the joints are their coordinates: no product G x + b at each step
    fresh = np.ones(len(names), dtype=bool)  # the joints not warned of yet ("warn": once per joint)

    def guard(t: float, q: Array, qd: Array) -> tuple[Array, Array]:
        x = q[..., oq:].reshape(-1, n)
        pos = x if plain else x @ G.T + b
        below, above = pos < lo - LIMIT_TOLERANCE, pos > hi + LIMIT_TOLERANCE  # rounding at a limit is not leaving it
        out = below | above
        if not out.any() or (mode == "warn" and not (out.any(axis=0) & fresh).any()):
            return q, qd  # inside the limits, or only joints already warned of
        if mode == "clamp":
            q, qd = q.copy(), qd.copy()
            xs, vs = q[..., oq:].reshape(-1, n), qd[..., ov:].reshape(-1, n)
            _clamp(xs, vs, G, b, below, above, lo, hi)
            q[..., oq:], qd[..., ov:] = xs.reshape(q[..., oq:].shape), vs.reshape(qd[..., ov:].shape)
            return q, qd

        def text(j: int) -> str:
            value = float(pos[out[:, j], j][0])
            return f"joint {names[j]!r} left its URDF limits [{lo[j]:g}, {hi[j]:g}] at t = {t:.6g} s (q = {value:.6g})"

        joints = [int(j) for j in np.nonzero(out.any(axis=0))[0]]
        if mode == "error":
            raise JointLimitError(
                text(joints[0])
                + "; simulate(..., limits='clamp') stops joints at their limits, limits='ignore' lets them pass"
            )
        for j in joints:
            if fresh[j]:
                fresh[j] = False
                warnings.warn(
                    text(j) + "; limits='clamp' or 'error' to stop it, 'ignore' to silence this",
                    JointLimitWarning,
                    stacklevel=4,
                )
        return q, qd

    return guard


def simulate(
    robot,
    q0: ArrayLike,
    qd0: ArrayLike,
    t_final: float,
    dt: float,
    torque: ArrayLike | Callable[[float, Array, Array], ArrayLike] | None = None,
    method: str = "rk4",
    *,
    progress: bool = False,
    contacts=None,
    baumgarte: tuple[float, float] = BAUMGARTE,
    limits: str = "warn",
    **parts,
) -> Trajectory:
    """Simulates ``robot`` from ``(q0, q̇0)`` for ``t_final`` seconds with step ``dt``. A floating robot's base
    moves on SE(3) (:func:`integrate` with its group step); ``q`` is then ``(T, ..., 7 + n)``, the rest ``6 + n``.

    ``q0`` ``(..., nq)`` and ``qd0`` ``(..., nv)`` go through the state policy (:func:`liescrew.api.policy.flat_states`):
    their leading axes broadcast together (one ``qd0`` for a batch of ``q0``, or the other way round) and they must
    be finite (``ValueError`` naming the argument, the coordinate and the batch index). ``t_final`` (finite, ≥ 0)
    and ``dt`` (finite, > 0) are checked before anything runs, and the trajectory's memory is estimated before it
    is allocated (:func:`liescrew.multibody.checks.memory`).

    ``torque`` is the actuation τ_q: ``None`` (zero), a constant ``(nv,)`` array (or one row per initial state),
    or ``torque(t, q, q̇)`` returning ``q̇``'s shape; another shape is refused naming ``torque``.
    Keyword ``parts`` as :meth:`Robot.external_torque` (``friction=True``, ``friction_smoothing``,
    ``wrenches``, ``wrench_frame``, ``torque_other``) add τ_f, τ_i, τ_o.

    ``contacts``: rigid contacts as for :meth:`Robot.constrained_forward_dynamics`, ``(link, "point" | "frame",
    frame)``, held where they are at ``q0`` (unless given a reference), stabilised by ``baumgarte = (kp, kd)``
    (default :data:`BAUMGARTE`); ``q̇0`` should satisfy them (``Robot.impulse_dynamics`` projects it). The
    trajectory then has ``contact_forces``, ``constraint_error`` and ``drift``. A mimic robot's contacts are
    solved on its full tree at the mapped states, in its independent coordinates (:func:`_contact_tree`).

    ``limits`` (a mimic robot's mimic joints are held to their own limits too): ``"warn"`` (default: once per joint
    that leaves its URDF limits by more than :data:`LIMIT_TOLERANCE`), ``"clamp"``, ``"error"`` or ``"ignore"``.
    A state that stops being finite raises :class:`NonFiniteState`.
    """
    from liescrew.multibody.floating import configuration_names, velocity_names

    steps, dt = steps_of(t_final, dt)
    checks.choice(method, METHODS, "method")
    guard = _limit_guard(robot, limits)
    # sizes, broadcasting (one qd0 for a batch of q0, or the other way), finite rows, a floating base's quaternion
    lead, (q0f, qd0f) = flat_states(robot, finite=True, q0=q0, qd0=qd0)
    actuation = _actuation(robot, torque, lead)
    held = None if contacts is None else _Held.at(robot, contacts, q0f, baumgarte)
    m = 0 if held is None else held.rows
    check_memory(steps, q0f.shape[0] * (robot.nq + 3 * robot.nv + 2 + 2 * m))  # q, q̇, q̈, τ, K, P (λ, e)
    acceleration = _acceleration(robot, actuation, parts, held)
    start = q0f.reshape(lead + (robot.nq,)), qd0f.reshape(lead + (robot.nv,))
    names, group = (configuration_names(robot), velocity_names(robot)), _group_step(robot)
    t, Q, QD = integrate(
        acceleration, *start, t_final, dt, method, progress=progress, names=names, after_step=guard, **group
    )
    tau, qdd, forces, error = _recorded(robot, actuation, torque, acceleration, parts, held, t, Q, QD)
    return Trajectory(t, Q, QD, qdd, tau, robot.kinetic_energy(Q, QD), robot.potential_energy(Q), forces, error)


@dataclass(frozen=True)
class _Held:
    """:func:`simulate`'s contacts: where they are held (a reference per initial state), the Baumgarte gains, the
    tree they are solved on (:func:`_contact_tree`) and their number of rows ``m``."""

    robot: object
    on: _ContactTree
    contacts: tuple
    gains: tuple[float, float]
    rows: int

    @classmethod
    def at(cls, robot, contacts, q0f: Array, baumgarte) -> _Held:
        """The contacts parsed for ``robot`` and held where they are at the initial states ``q0f`` ``(B0, nq)``
        (unless given a reference); ``baumgarte`` checked."""
        from liescrew.algorithms import contacts as _contacts

        on = _contact_tree(robot)
        cs = _per_state(_contacts.references(on.robot, on.q(q0f), _contacts.parse(robot, contacts)), q0f.shape[0])
        kp, kd = _contacts.check_baumgarte(baumgarte, cs)
        return cls(robot, on, cs, (kp, kd), _contacts.rows(cs))

    def solve(self, q: Array, qd: Array, tau: Array) -> tuple[Array, Array]:
        """``(q̈, λ)`` at states of shape ``(...) + lead + (·,)`` (the references are per initial state), ``λ``
        ``(..., m)``."""
        from liescrew.algorithms import contacts as _contacts

        robot, on = self.robot, self.on
        B = int(np.prod(q.shape[:-1], dtype=np.int64))
        a, lam = _contacts.constrained_forward_dynamics(
            on.robot,
            on.q(q.reshape(B, robot.nq)),
            on.v(qd.reshape(B, robot.nv)),
            np.broadcast_to(tau, qd.shape).reshape(B, robot.nv),
            _tiled(self.contacts, B),
            self.gains,
            _contacts.RTOL,
            on.G,
            on.pivots(B),
        )
        return a.reshape(qd.shape), lam.reshape(qd.shape[:-1] + (self.rows,))

    def error(self, Q: Array) -> Array:
        """The contacts' position errors ``e(q)`` along a trajectory ``(T, ..., nq) -> (T, ..., m)``."""
        from liescrew.algorithms import contacts as _contacts
        from liescrew.algorithms.taskspace import tree

        on = self.on
        B = int(np.prod(Q.shape[:-1], dtype=np.int64))
        flatQ = on.q(Q.reshape(B, self.robot.nq))
        error = _contacts.constraint_error(
            on.robot, tree(on.robot, flatQ, np.zeros((B, on.robot.nv))), _tiled(self.contacts, B)
        )
        return error.reshape(Q.shape[:-1] + (self.rows,))


def _acceleration(robot, actuation, parts: dict, held: _Held | None) -> Callable[[float, Array, Array], Array]:
    """``q̈(t, q, q̇)`` that :func:`simulate` integrates: forward dynamics under the actuation and the ``parts`` of
    :meth:`Robot.external_torque`, constrained by the contacts where there are some."""
    if held is not None:

        def constrained(t, q, qd):
            tau = actuation(t, q, qd)
            if parts:
                tau = tau + robot.external_torque(q, qd, t=t, **parts)
            return held.solve(q, qd, tau)[0]

        return constrained

    def free(t, q, qd):
        return (
            robot.forward_dynamics(q, qd, actuation(t, q, qd), t=t, **parts)
            if parts
            else robot.forward_dynamics(q, qd, actuation(t, q, qd))
        )

    return free


def _group_step(robot) -> dict:
    """:func:`integrate`'s ``retract`` and ``dexpinv`` for a floating robot (its base on SE(3): RKMK4 / a group
    Euler step, never a sum of quaternions); none for another robot."""
    if not robot.floating:
        return {}
    from liescrew.multibody import floating

    return dict(retract=lambda q, th: floating.integrate(q, th), dexpinv=_base_dexpinv)


def _recorded(
    robot, actuation, torque, acceleration, parts: dict, held: _Held | None, t: Array, Q: Array, QD: Array
) -> tuple[Array, Array, Array | None, Array | None]:
    """The trajectory's ``(τ_q, q̈, contact forces, constraint errors)`` (the last two ``None`` without contacts),
    batched over all samples at once unless the torque or ``torque_other`` is a function of time."""
    tau = (
        np.stack([actuation(tk, Q[k], QD[k]) for k, tk in enumerate(t)])
        if callable(torque)
        else np.broadcast_to(actuation(0.0, Q, QD), QD.shape).copy()
    )
    if held is None:
        if parts and parts.get("torque_other") is None:
            return tau, robot.forward_dynamics(Q, QD, tau, **parts), None, None
        return tau, np.stack([acceleration(tk, Q[k], QD[k]) for k, tk in enumerate(t)]), None, None
    if parts.get("torque_other") is None:  # every sample at once
        qdd, forces = held.solve(Q, QD, tau + robot.external_torque(Q, QD, **parts) if parts else tau)
    else:
        pairs = [
            held.solve(Q[k], QD[k], tau[k] + robot.external_torque(Q[k], QD[k], t=tk, **parts))
            for k, tk in enumerate(t)
        ]
        qdd, forces = np.stack([p[0] for p in pairs]), np.stack([p[1] for p in pairs])
    return tau, qdd, forces, held.error(Q)


def _actuation(robot, torque, lead: tuple[int, ...]) -> Callable[[float, Array, Array], Array]:
    """``τ_q(t, q, q̇)`` from simulate's ``torque``: zero for ``None``, a constant (one value per coordinate,
    ``(nv,)``, or one row per initial state, ``lead + (nv,)``: finite) or a callable, whose every answer must
    broadcast to ``q̇``'s shape; each refused naming ``torque`` and the shape expected."""
    nv = robot.nv
    expect = f"(nv,) = ({nv},) ({', '.join(robot.velocity_names)})" + (f" or {lead + (nv,)}" if lead else "")
    if callable(torque):

        def actuation(t: float, q: Array, qd: Array) -> Array:
            out = checks.real_array(torque(t, q, qd), "torque(t, q, qd)", f"numbers of shape {qd.shape}")
            if out.shape == qd.shape:
                return out
            try:
                return np.broadcast_to(out, qd.shape)
            except ValueError:
                raise ValueError(
                    f"torque(t, q, qd) must return shape {qd.shape} (one value per coordinate: {expect}), "
                    f"got {out.shape} at t = {t:.6g} s"
                ) from None

        return actuation
    const = np.zeros(nv) if torque is None else checks.floats(torque, "torque", f"a callable, None or numbers {expect}")
    if const.ndim == 0 or const.shape[-1] != nv or not _broadcasts(const.shape[:-1], lead):
        raise ValueError(f"torque must have shape {expect}, got {const.shape}")
    if not np.isfinite(const).all():
        raise ValueError(f"torque must be finite, got {const.tolist()}")
    shaped: dict[tuple[int, ...], Array] = {}  # the constant at each state shape, broadcast once (not every stage)

    def constant(t: float, q: Array, qd: Array) -> Array:
        out = shaped.get(qd.shape)
        if out is None:
            out = shaped[qd.shape] = np.broadcast_to(const, qd.shape)
        return out

    return constant


def _broadcasts(shape: tuple[int, ...], lead: tuple[int, ...]) -> bool:
    """Whether ``shape`` broadcasts to ``lead`` (and not beyond it)."""
    try:
        return np.broadcast_shapes(shape, lead) == lead
    except ValueError:
        return False


class _ContactTree(NamedTuple):
    """What the contact functions (:mod:`liescrew.algorithms.contacts`) are given for a robot: the tree they run
    on, the map of the robot's states to the tree's (``q`` ``(B, nq) -> (B, nq_tree)``, ``v`` for ``q̇``), ``G``
    (a mimic robot's projection, else ``None``) and ``pivots(B)``, the check of ``M``'s pivots for a batch of
    ``B`` states (``None``: the contact functions' own)."""

    robot: object
    q: Callable[[Array], Array]
    v: Callable[[Array], Array]
    G: Array | None
    pivots: Callable[[int], Callable[[Array, Array], None] | None]


def _contact_tree(robot) -> _ContactTree:
    """A mimic robot's contacts are solved on its full tree at the mapped states, ``q_full = G q + b``,
    ``q̇_full = G q̇`` (its own map, :class:`liescrew.multibody.space.MimicSpace`), in its independent
    coordinates (``G``: ``Gᵀ M G``, ``Gᵀ h``, rows ``J G``; ``M_r``'s pivots named by its independent joints);
    every other robot's on itself, its states as they are."""
    sp = robot.space
    if sp.kind == "mimic":
        return _ContactTree(robot.full, sp.to_full, sp.rate_to_full, sp.G, lambda B: robot._pivots((B,)))
    return _ContactTree(robot, _same, _same, None, lambda B: None)


def _same(x: Array) -> Array:
    return x


def _per_state(contacts: tuple, B0: int) -> tuple:
    """The contacts with each reference broadcast to one per initial state, ``(B0, 3)`` or ``(B0, 4, 4)`` (a
    reference given with the contact is the same for every initial state)."""
    return tuple(
        c._replace(reference=np.array(np.broadcast_to(c.reference, (B0,) + ((3,) if c.kind == "point" else (4, 4)))))
        for c in contacts
    )


def _tiled(contacts: tuple, B: int) -> list:
    """The contacts with references repeated for ``B`` states that are ``B // B0`` copies of the initial states'
    batch (the samples of a trajectory, ``(T, *lead)`` flattened); as they are where ``B`` is that batch (each
    stage of a step)."""
    if all(len(c.reference) == B for c in contacts):
        return list(contacts)
    return [
        c._replace(reference=np.tile(c.reference, (B // max(1, len(c.reference)),) + (1,) * (c.reference.ndim - 1)))
        for c in contacts
    ]
