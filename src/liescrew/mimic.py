"""Mimic joints as constraints: ``Robot.from_urdf(path, mimic=True)``.

A ``<mimic joint="i" multiplier="k" offset="c"/>`` on joint ``j`` makes ``q_j = k q_i + c``. The robot's ``q``
then holds the independent coordinates only, ``q_full = G q + b`` with the constant ``(n_full, n)`` matrix ``G``
(one ``1`` per independent joint, ``k`` for each mimic) and ``b`` (the offsets); so ``q̇_full = G q̇`` and
``q̈_full = G q̈``, and every term is the full tree's, projected by the principle of virtual work:

    M_r = Gᵀ M G,   C_r = Gᵀ C G,   N_r = Gᵀ N,   τ_r = Gᵀ τ_full,   J_r = J G.

``C_r`` keeps ``Ṁ_r − 2 C_r`` skew-symmetric (``G`` is constant). Forward dynamics solves ``M_r q̈ = τ − Gᵀ b``
by Cholesky (``b = C q̇ + N`` of the full tree, from RNEA at ``q̈ = 0``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import URDFError

Array = NDArray[np.float64]


def reduction(full, where: str) -> tuple[np.ndarray, np.ndarray, tuple[int, ...], dict]:
    """``(G, b, independent joint indices, {mimic joint: (joint it follows, multiplier, offset)})`` from the
    URDF's ``<mimic>`` tags. A mimic of a joint that does not move (or does not exist) or of another mimic joint
    (a chain) is a :class:`URDFError`."""
    names = full.joint_names
    rules = {}
    for j in full.urdf_joints:
        if not j.get("mimic") or j["type"] == "fixed":
            continue
        rules[j["name"]] = (j["mimic_joint"], j["mimic_multiplier"], j["mimic_offset"])
    for name, (of, _, _) in rules.items():
        if of not in names:
            kind = next((j["type"] for j in full.urdf_joints if j["name"] == of), None)
            raise URDFError(f"{where}: joint '{name}' mimics '{of}', which "
                            + ("does not exist" if kind is None else f"is a {kind} joint (it does not move)"))
        if of in rules:
            raise URDFError(f"{where}: joint '{name}' mimics '{of}', which itself mimics '{rules[of][0]}' (a mimic "
                            f"chain): make '{name}' mimic '{rules[of][0]}' directly")
    independent = tuple(i for i, n in enumerate(names) if n not in rules)
    col = {names[i]: k for k, i in enumerate(independent)}
    G = np.zeros((len(names), len(independent)))
    b = np.zeros(len(names))
    for i, n in enumerate(names):
        if n in rules:
            of, k, c = rules[n]
            G[i, col[of]], b[i] = k, c
        else:
            G[i, col[n]] = 1.0
    for a in (G, b):
        a.setflags(write=False)
    return G, b, independent, rules


@dataclass(frozen=True, eq=False)
class MimicRobot:
    """A :class:`~liescrew.model.Robot` whose mimic joints follow their joint: ``q`` holds the independent
    coordinates (in :attr:`joint_names` order). Same methods and shapes as ``Robot``; ``full`` is the tree with
    every joint independent."""

    full: object
    G: np.ndarray
    offset: np.ndarray
    independent: tuple[int, ...]
    mimics: dict

    @classmethod
    def of(cls, full) -> "MimicRobot":
        G, b, ind, rules = reduction(full, full.urdf_path or full.name)
        return cls(full, G, b, ind, rules)

    # ------------------------------------------------------------------ what a Robot has
    def __getattr__(self, name: str):
        if name in ("joint_names", "joint_types", "body_names", "lower", "upper", "velocity_limit", "effort_limit"):
            x = getattr(self.full, name)
            if isinstance(x, tuple):
                return tuple(x[i] for i in self.independent)
            y = np.asarray(x)[list(self.independent)]
            y.setflags(write=False)
            return y
        if name.startswith("__") or name in ("full", "G", "offset", "independent", "mimics"):
            raise AttributeError(name)
        return getattr(self.full, name)  # name, gravity, frames, urdf_path, root, link_inertias, …

    @property
    def nq(self) -> int:  # mimic robots have a fixed base (from_urdf refuses mimic with floating)
        return self.dof

    @property
    def nv(self) -> int:
        return self.dof

    @property
    def dof(self) -> int:
        return len(self.independent)

    @property
    def mimic_joints(self) -> tuple[str, ...]:
        return tuple(self.mimics)

    def __repr__(self) -> str:
        return f"MimicRobot({self.full.name!r}, dof={self.dof}, mimic={list(self.mimics)})"

    def with_gravity(self, gravity: ArrayLike) -> "MimicRobot":
        return replace(self, full=self.full.with_gravity(gravity))

    def with_friction(self, damping=None, friction=None) -> "MimicRobot":
        """As :meth:`Robot.with_friction`, by any joint's name (mimic ones too) or one value per URDF moving joint."""
        return replace(self, full=self.full.with_friction(damping, friction))

    def with_armature(self, armature) -> "MimicRobot":
        """As :meth:`Robot.with_armature`, by any joint's name or one value per URDF moving joint: ``Gᵀ A G``."""
        return replace(self, full=self.full.with_armature(armature))

    # ------------------------------------------------------------------ coordinates
    def _check(self, what: str, x: ArrayLike) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if x.ndim == 0 or x.shape[-1] != self.dof:
            raise ValueError(f"{what} must have shape (..., {self.dof}) (one value per independent joint: "
                             f"{', '.join(self.joint_names)}), got {x.shape}")
        return x

    def full_q(self, q: ArrayLike) -> Array:
        """``q_full = G q + b``, ``(..., n) -> (..., n_full)``."""
        return self._check("q", q) @ self.G.T + self.offset

    def full_rate(self, qd: ArrayLike, what: str = "qd") -> Array:
        """``q̇_full = G q̇`` (or ``q̈``), ``(..., n) -> (..., n_full)``."""
        return self._check(what, qd) @ self.G.T

    def _project(self, tau_full: Array) -> Array:
        return tau_full @ self.G  # Gᵀ τ

    def _sandwich(self, A: Array) -> Array:
        return np.einsum("ia,...ij,jb->...ab", self.G, A, self.G)  # Gᵀ A G

    # ------------------------------------------------------------------ the terms
    def mass_matrix(self, q: ArrayLike, method: str = "recursive") -> Array:
        return self._sandwich(self.full.mass_matrix(self.full_q(q), method=method))

    def coriolis_matrix(self, q: ArrayLike, qd: ArrayLike, method: str = "recursive") -> Array:
        return self._sandwich(self.full.coriolis_matrix(self.full_q(q), self.full_rate(qd), method=method))

    def gravity_vector(self, q: ArrayLike, method: str = "recursive") -> Array:
        return self._project(self.full.gravity_vector(self.full_q(q), method=method))

    def kinetic_energy(self, q: ArrayLike, qd: ArrayLike, method: str = "recursive"):
        return self.full.kinetic_energy(self.full_q(q), self.full_rate(qd), method=method)

    def potential_energy(self, q: ArrayLike):
        return self.full.potential_energy(self.full_q(q))

    def link_pose(self, q: ArrayLike, link: str) -> Array:
        return self.full.link_pose(self.full_q(q), link)

    def jacobian(self, q: ArrayLike, link: str, frame: str = "world") -> Array:
        return self.full.jacobian(self.full_q(q), link, frame) @ self.G

    def friction_torque(self, qd: ArrayLike, smoothing: float | None = None) -> Array:
        return self._project(self.full.friction_torque(self.full_rate(qd), smoothing))

    def external_torque(self, q: ArrayLike, qd: ArrayLike, t: float = 0.0, *, torque_other: Callable | None = None,
                        **parts) -> Array:
        """As :meth:`Robot.external_torque`; ``torque_other(t, q, q̇)`` takes and returns independent coordinates."""
        tau = self._project(self.full.external_torque(self.full_q(q), self.full_rate(qd), t, **parts))
        if torque_other is not None:
            if not callable(torque_other):
                raise TypeError(f"torque_other must be a function (t, q, qd) -> (..., n), got "
                                f"{type(torque_other).__name__}")
            raw = torque_other(t, np.asarray(q, dtype=float), np.asarray(qd, dtype=float))
            if raw is None:
                raise TypeError(f"torque_other returned None; it must return an array of shape {tau.shape}")
            try:
                extra = np.broadcast_to(np.asarray(raw, dtype=float), tau.shape)
            except (TypeError, ValueError):
                raise ValueError(f"torque_other must return shape {tau.shape}, got {np.shape(raw)}") from None
            if not np.all(np.isfinite(extra)):
                raise ValueError("torque_other returned a non-finite value")
            tau = tau + extra
        return tau

    def inverse_dynamics(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, method: str = "recursive",
                         **parts) -> Array:
        tau = self._project(self.full.inverse_dynamics(self.full_q(q), self.full_rate(qd),
                                                       self.full_rate(qdd, "qdd"), method=method))
        return tau - self.external_torque(q, qd, **parts) if parts else tau

    def forward_dynamics(self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike, method: str = "recursive",
                         **parts) -> Array:
        """``q̈ = M_r⁻¹(τ + τ_f + τ_i + τ_o − Gᵀ (C q̇ + N))``; a singular ``M_r`` raises ``LinAlgError`` naming
        the independent joint and the configuration's batch index."""
        from . import batch
        from .model import _check_pivots, _cholesky_solve

        tau = self._check("tau", tau)
        if parts:
            tau = tau + self.external_torque(q, qd, **parts)
        lead, (qf, qdf, tf) = batch.as_states(self.dof, q=q, qd=qd, tau=tau)
        M = self.mass_matrix(qf, method=method)
        bias = self.inverse_dynamics(qf, qdf, np.zeros_like(qf), method=method)  # Gᵀ (C q̇ + N)
        bad = ~(np.isfinite(qf).all(-1) & np.isfinite(qdf).all(-1) & np.isfinite(tf).all(-1))
        if bad.any():  # the states policy: NaN in that configuration's row only
            M, bias, tf = M.copy(), bias.copy(), tf.copy()
            M[bad], bias[bad], tf[bad] = np.eye(self.dof), 0.0, 0.0
        with np.errstate(divide="ignore", invalid="ignore"):
            x, piv, diag = _cholesky_solve(M, tf - bias)
        _check_pivots(self, piv.reshape(lead + (self.dof,)), diag.reshape(lead + (self.dof,)), "Cholesky pivot",
                      False)
        x[bad] = np.nan
        return x.reshape(lead + (self.dof,))
