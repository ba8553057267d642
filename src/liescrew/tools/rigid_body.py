"""One free rigid body (section 6.1): momentum ``P = I T`` and ``Ṗ = ad_Tᵀ P + W``, its pose integrated on SE(3).

``T`` is the body twist ``T_i^{i,0} = (ω, v)`` in body coordinates, ``P`` and ``W`` are moment first, ``I`` the 6x6
inertia in the body frame. The term ``ad_Tᵀ P`` does no work (``(ad_Tᵀ P)·T = P·(ad_T T) = 0``) yet makes the
intermediate-axis (Dzhanibekov) flip. The pose follows ``Ḣ = H T̂`` and is integrated with the Runge–Kutta–
Munthe-Kaas method of order 4 (RKMK4): stages in the Lie algebra, ``H_{k+1} = H_k exp(θ)`` — never by adding to
a 4x4 matrix, so ``H`` stays in SE(3) to rounding.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.special
from numpy.typing import ArrayLike, NDArray

from liescrew.algorithms import taskspace
from liescrew.lie import inertia as _inertia
from liescrew.lie import se3
from liescrew.multibody.space import FloatingSpace
from liescrew.tools.simulate import _Progress, _rkmk4_step

Array = NDArray[np.float64]


@dataclass(frozen=True)
class RigidBody:
    """A rigid body by its 6x6 inertia ``I`` in the body frame (angular block first): a free base alone, whose mass
    matrix ``I`` is inverted as every robot's ``M`` is (:func:`liescrew.algorithms.taskspace.minv_factors`, its one
    pivot check: a singular ``I`` raises ``LinAlgError`` saying the body has no mass or no rotational inertia)."""

    inertia: Array
    name = "rigid body"  # what the pivot check names, with its coordinates: a free base's six
    space = FloatingSpace((), (), ())

    def __post_init__(self) -> None:
        I = np.array(self.inertia, dtype=float)
        if I.shape != (6, 6):
            raise ValueError(f"inertia must have shape (6, 6), got {I.shape}")
        object.__setattr__(self, "inertia", I)
        Iinv, D = taskspace.minv_factors(self, I[None], taskspace.chain_parents(6))
        taskspace.check_pivots(self, D[0], np.diag(I))
        object.__setattr__(self, "_inverse", Iinv[0])

    @classmethod
    def from_principal(cls, mass: float, moments: ArrayLike, com: ArrayLike = (0.0, 0.0, 0.0)) -> "RigidBody":
        """Principal moments ``(J1, J2, J3)`` about the centre of mass, principal axes along the body axes."""
        return cls(_inertia.spatial(float(mass), np.asarray(com, dtype=float), np.diag(np.asarray(moments, float))))

    def twist(self, P: ArrayLike) -> Array:
        """``T = I⁻¹ P``, ``(..., 6) -> (..., 6)``."""
        return np.einsum("ij,...j->...i", self._inverse, np.asarray(P, dtype=float))

    def momentum(self, T: ArrayLike) -> Array:
        """``P = I T``."""
        return np.einsum("ij,...j->...i", self.inertia, np.asarray(T, dtype=float))

    def gyroscopic(self, T: ArrayLike) -> Array:
        """``ad_Tᵀ P`` with ``P = I T``: the workless term of ``Ṗ``."""
        return se3.bracket_dual(T, self.momentum(T))

    def kinetic_energy(self, T: ArrayLike) -> Array:
        """``K = ½ Tᵀ I T`` (eq. 6.5)."""
        T = np.asarray(T, dtype=float)
        return 0.5 * np.einsum("...i,...i->...", T, self.momentum(T))


@dataclass(frozen=True)
class BodyTrajectory:
    """``t`` (N,), ``H`` (N, 4, 4), body twists ``T`` and momenta ``P`` (N, 6), ``kinetic`` (N,), and the
    spatial momentum in the inertial frame ``momentum_world = Ad_{H_0^b}ᵀ P`` (N, 6)."""

    t: Array
    H: Array
    T: Array
    P: Array
    kinetic: Array
    momentum_world: Array


def simulate(
    body: RigidBody,
    H0: ArrayLike,
    T0: ArrayLike,
    t_final: float,
    dt: float,
    wrench: Callable[[float, Array, Array], ArrayLike] | None = None,
    progress: bool = False,
) -> BodyTrajectory:
    """Integrates ``Ḣ = H T̂``, ``Ṗ = ad_Tᵀ P + W(t, H, T)`` (``W`` in body coordinates, moment first) by RKMK4."""
    steps = int(round(t_final / dt))
    h = float(dt)
    H = np.array(H0, dtype=float)
    P = body.momentum(T0)
    Hs = np.empty((steps + 1, 4, 4))
    Ps = np.empty((steps + 1, 6))
    Hs[0], Ps[0] = H, P

    inv = body._inverse
    bar = _Progress(steps, progress)

    def rates(t, Hk, Pk):
        T = inv @ Pk
        if wrench is None:
            return T, se3.bracket_dual(T, Pk)  # Ṗ = ad_Tᵀ P
        W = np.asarray(wrench(t, Hk(), T), dtype=float)  # the stage pose, only when a wrench asks for it
        return T, se3.bracket_dual(T, Pk) + W  # Ṗ = ad_Tᵀ P + W

    for k in range(steps):
        # RKMK4: H(t) = H_k exp(θ(t)), θ̇ = dexp_{−θ}⁻¹(T)
        H, P = _rkmk4_step(rates, k * h, H, P, h, lambda H, th: H @ se3.exp(th), se3.dexpinv)
        Hs[k + 1], Ps[k + 1] = H, P
        bar(k + 1)
    Ts = body.twist(Ps)
    world = np.einsum("nji,nj->ni", se3.Ad(se3.inv(Hs)), Ps)  # P^0 = Ad_{H_0^b}ᵀ P^b
    return BodyTrajectory(h * np.arange(steps + 1), Hs, Ts, Ps, body.kinetic_energy(Ts), world)


def intermediate_axis_period(moments: ArrayLike, omega: ArrayLike) -> float:
    """The closed-form period of torque-free motion (Landau & Lifshitz, Mechanics §37), for principal moments
    ``J1 < J2 < J3`` and body angular velocity ``omega`` in those axes: the time after which ``ω`` repeats,
    ``4 K(k²) / p`` with ``K`` the complete elliptic integral of the first kind. Near the intermediate axis
    ``ω_2`` flips sign every half period."""
    J1, J2, J3 = (float(x) for x in moments)
    if not J1 < J2 < J3:
        raise ValueError(f"need J1 < J2 < J3, got {moments}")
    w = np.asarray(omega, dtype=float)
    E2 = float(J1 * w[0] ** 2 + J2 * w[1] ** 2 + J3 * w[2] ** 2)  # 2E
    L2 = float((J1 * w[0]) ** 2 + (J2 * w[1]) ** 2 + (J3 * w[2]) ** 2)  # |L|²
    if L2 > E2 * J2:  # near the axis of largest moment's side
        p = np.sqrt((J3 - J2) * (L2 - E2 * J1) / (J1 * J2 * J3))
        m = (J2 - J1) * (E2 * J3 - L2) / ((J3 - J2) * (L2 - E2 * J1))
    else:  # the same with axes 1 and 3 exchanged
        p = np.sqrt((J2 - J1) * (E2 * J3 - L2) / (J1 * J2 * J3))
        m = (J3 - J2) * (L2 - E2 * J1) / ((J2 - J1) * (E2 * J3 - L2))
    return float(4.0 * scipy.special.ellipk(m) / p)
