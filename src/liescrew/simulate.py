"""Integrating the equation of motion ``M q̈ + C q̇ + N = τ_q + τ_f + τ_i + τ_o`` in time.

Arrays of a trajectory have time along the first axis: ``q`` is ``(T, ..., n)`` for initial states of shape
``(..., n)`` (a batch of initial states is integrated together).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from typing import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]
METHODS = ("rk4", "symplectic_euler")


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

    @property
    def energy(self) -> Array:
        """``K + P`` along the trajectory."""
        return self.kinetic + self.potential


class _Progress:
    """A progress bar on stderr (tqdm), drawn only when stderr is a terminal: no ``\\r`` frames in a log file."""

    def __init__(self, total: int, enabled: bool, label: str = "simulating"):
        self.bar = None
        if enabled and total > 0 and sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc=label, file=sys.stderr, mininterval=0.2, leave=True,
                            bar_format="{desc} [{bar:25}] {percentage:3.0f}% {elapsed}<{remaining}")
        self.done = 0

    def __call__(self, k: int) -> None:
        if self.bar is None:
            return
        self.bar.update(k - self.done)
        self.done = k
        if k >= self.bar.total:
            self.bar.close()


def integrate(acceleration: Callable[[float, Array, Array], Array], q0: ArrayLike, qd0: ArrayLike, t_final: float,
              dt: float, method: str = "rk4", progress: bool = False,
              retract: Callable[[Array, Array], Array] | None = None,
              dexpinv: Callable[[Array, Array], Array] | None = None) -> tuple[Array, Array, Array]:
    """Integrates ``q̈ = acceleration(t, q, q̇)`` from ``(q0, q̇0)``; returns ``t`` (T,), ``q``, ``q̇`` (T, ..., n).

    ``method="rk4"``: classical Runge–Kutta 4 on ``(q, q̇)``. ``"symplectic_euler"``: semi-implicit Euler,
    ``q̇_{k+1} = q̇_k + h q̈(q_k, q̇_k)``, ``q_{k+1} = q_k + h q̇_{k+1}`` (first order, bounded energy error).

    On a Lie group (a floating robot's SE(3) × Rⁿ) ``retract(q, θ)`` is ``q ⊕ θ`` (``H exp(θ̂)``) and ``dexpinv(θ,
    ξ)`` is ``dexp_{−θ}⁻¹ ξ`` to third order: RK4 becomes Runge–Kutta–Munthe-Kaas 4 (stages ``q_k ⊕ θ``, ``θ̇ =
    dexp_{−θ}⁻¹ v``), never a sum of group elements. Without them (``q + θ``, identity) it is the classical RK4.
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    if not dt > 0 or not t_final >= 0:
        raise ValueError(f"need dt > 0 and t_final >= 0, got dt={dt}, t_final={t_final}")
    plus = retract if retract is not None else (lambda q, th: q + th)
    dinv = dexpinv if dexpinv is not None else (lambda th, xi: xi)
    steps = int(round(t_final / dt))
    q = np.array(q0, dtype=float)
    qd = np.array(qd0, dtype=float)
    Q = np.empty((steps + 1,) + q.shape)
    QD = np.empty((steps + 1,) + qd.shape)
    Q[0], QD[0] = q, qd
    h = float(dt)
    bar = _Progress(steps, progress)
    for k in range(steps):
        t = k * h
        if method == "rk4":
            a1 = acceleration(t, q, qd)
            th2, v2 = 0.5 * h * qd, qd + 0.5 * h * a1
            a2 = acceleration(t + 0.5 * h, plus(q, th2), v2)
            k2 = dinv(th2, v2)
            th3, v3 = 0.5 * h * k2, qd + 0.5 * h * a2
            a3 = acceleration(t + 0.5 * h, plus(q, th3), v3)
            k3 = dinv(th3, v3)
            th4, v4 = h * k3, qd + h * a3
            a4 = acceleration(t + h, plus(q, th4), v4)
            k4 = dinv(th4, v4)
            q = plus(q, (h / 6.0) * (qd + 2.0 * k2 + 2.0 * k3 + k4))
            qd = qd + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        else:
            qd = qd + h * acceleration(t, q, qd)
            q = plus(q, h * qd)
        Q[k + 1], QD[k + 1] = q, qd
        bar(k + 1)
    return h * np.arange(steps + 1), Q, QD


def _base_dexpinv(theta: Array, xi: Array) -> Array:
    """``dexp_{−θ}⁻¹ ξ = ξ + ½[θ, ξ] + 1/12 [θ, [θ, ξ]]`` on the base block of ``(…, 6 + n)`` (the joints'
    part is Euclidean: identity)."""
    from . import se3

    b = se3.bracket(theta[..., :6], xi[..., :6])
    base = xi[..., :6] + 0.5 * b + se3.bracket(theta[..., :6], b) / 12.0
    return np.concatenate([base, xi[..., 6:]], axis=-1)


def simulate(robot, q0: ArrayLike, qd0: ArrayLike, t_final: float, dt: float,
             torque: ArrayLike | Callable[[float, Array, Array], ArrayLike] | None = None, method: str = "rk4",
             progress: bool = False, **parts) -> Trajectory:
    """Simulates ``robot`` from ``(q0, q̇0)`` for ``t_final`` seconds with step ``dt``. A floating robot's base
    moves on SE(3) (:func:`integrate` with its group step); ``q`` is then ``(T, ..., 7 + n)``, the rest ``6 + n``.

    ``torque`` is the actuation τ_q: ``None`` (zero), a constant ``(n,)`` array, or ``torque(t, q, q̇)``.
    Keyword ``parts`` as :meth:`Robot.external_torque` (``friction=True``, ``friction_smoothing``,
    ``wrenches``, ``wrench_frame``, ``torque_other``) add τ_f, τ_i, τ_o.
    """
    n = robot.nv
    if callable(torque):
        actuation = lambda t, q, qd: np.asarray(torque(t, q, qd), dtype=float)  # noqa: E731
    else:
        const = np.zeros(n) if torque is None else np.asarray(torque, dtype=float)
        actuation = lambda t, q, qd: np.broadcast_to(const, qd.shape)  # noqa: E731

    def acceleration(t, q, qd):
        return robot.forward_dynamics(q, qd, actuation(t, q, qd), t=t, **parts) if parts else \
            robot.forward_dynamics(q, qd, actuation(t, q, qd))

    group = {}
    if robot.floating:  # the base on SE(3): RKMK4 / a group Euler step, never a sum of quaternions
        from . import floating

        robot._states(q=q0, qd=qd0)  # checks sizes and the quaternion once
        group = dict(retract=lambda q, th: floating.integrate(q, th), dexpinv=_base_dexpinv)
    t, Q, QD = integrate(acceleration, q0, qd0, t_final, dt, method, progress, **group)
    # the recorded terms, batched over all samples at once
    tau = np.stack([actuation(tk, Q[k], QD[k]) for k, tk in enumerate(t)]) if callable(torque) else \
        np.broadcast_to(actuation(0.0, Q, QD), QD.shape).copy()
    if parts and parts.get("torque_other") is None:
        qdd = robot.forward_dynamics(Q, QD, tau, **parts)
    else:
        qdd = np.stack([acceleration(tk, Q[k], QD[k]) for k, tk in enumerate(t)])
    return Trajectory(t, Q, QD, qdd, tau, robot.kinetic_energy(Q, QD), robot.potential_energy(Q))
