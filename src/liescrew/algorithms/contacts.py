"""Rigid contacts: forward dynamics under holonomic constraints, and impacts.

A contact is ``(link, kind, frame[, reference])`` (or a :class:`Contact`):

- ``kind="point"``: the link frame's origin is held at a point, 3 rows: the point's velocity (and force) in world
  axes (``frame`` ``"local_world_aligned"``, or ``"world"``, which means the same for a point: world axes at the
  point) or in the link's axes (``"local"``);
- ``kind="frame"``: the link frame is welded, 6 rows ``(ω, v)`` of :meth:`Robot.jacobian` in ``frame``; the
  constraint wrench ``(m, f)`` is the dual of those rows (``"world"``: moment about the world origin).

``reference`` (a point ``(3,)`` in world coordinates, or a pose ``(4, 4)``) is where the contact is held; it is
needed only for the position term of the Baumgarte stabilisation (``kp ≠ 0``).

Constrained forward dynamics solves the KKT system ``[M Jᵀ; J 0][q̈; −λ] = [τ − C q̇ − N; −J̇ q̇ − s]`` with
``s = kd J q̇ + kp e(q)`` (Baumgarte: the constraint's error obeys ``ë + kd ė + kp e = 0``), by its Schur
complement: ``q̈₀ = M⁻¹(τ − C q̇ − N)``, ``(J M⁻¹ Jᵀ) λ = −J̇ q̇ − s − J q̈₀``, ``q̈ = q̈₀ + M⁻¹ Jᵀ λ``. ``λ`` is the
force the contacts apply to the robot (``M q̈ + C q̇ + N = τ + Jᵀ λ``), in each contact's frame, stacked.

Redundant contacts (four feet of a table, two point contacts on one line, more rows than the robot can move) make
``J M⁻¹ Jᵀ`` singular: it is solved by its eigen-decomposition, dropping the eigenvalues at or below
``rtol`` (default :data:`RTOL` ``= 1e-10``) times the largest, which gives the minimum-norm ``λ`` among those
that hold the contacts; ``q̈`` is then unique (the constraint forces that are dropped do no work on any motion
the contacts allow). A redundant set must be consistent (``J q̈ = −J̇ q̇ − s`` solvable), which holonomic
constraints of one rigid body are.

An impact (:func:`impulse_dynamics`) solves ``M (q̇⁺ − q̇⁻) = Jᵀ Π`` with ``J q̇⁺ = −e J q̇⁻`` (``e`` the
restitution), in the same way.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from liescrew.algorithms.jacobian import link_frame
from liescrew.algorithms.taskspace import (
    Tree,
    acceleration_at,
    at_link,
    bias_at,
    check_frame,
    jacobian_at,
    one,
    psd_solve,
    tree,
    velocity_at,
)
from liescrew.lie import se3
from liescrew.multibody import batch

Array = NDArray[np.float64]
KINDS = ("point", "frame")
RTOL = 1e-10  # eigenvalues of J M⁻¹ Jᵀ at or below RTOL × the largest are redundant directions


class Contact(NamedTuple):
    """One rigid contact (module doc)."""

    link: str
    kind: str = "point"
    frame: str = "local_world_aligned"
    reference: np.ndarray | None = None


def parse(robot, contacts) -> tuple[Contact, ...]:
    """Checks ``contacts`` (a sequence of tuples or :class:`Contact`) and names what is wrong."""
    if isinstance(contacts, (str, Contact)) or (isinstance(contacts, tuple) and contacts
                                                and isinstance(contacts[0], str)):
        contacts = [contacts]
    try:
        items = list(contacts)
    except TypeError:
        raise TypeError(f"contacts must be a sequence of (link, 'point' | 'frame', frame) tuples, got "
                        f"{type(contacts).__name__}") from None
    out = []
    for k, c in enumerate(items):
        if isinstance(c, str):
            c = (c,)
        if not isinstance(c, (tuple, list)) or not 1 <= len(c) <= 4:
            raise TypeError(f"contacts[{k}] must be (link, 'point' | 'frame', frame[, reference]), got {c!r}")
        c = Contact(*c)
        link_frame(robot, c.link)
        if c.kind not in KINDS:
            raise ValueError(f"contacts[{k}] ({c.link!r}): kind must be 'point' or 'frame', got {c.kind!r}")
        check_frame(c.frame)
        ref = c.reference
        if ref is not None:
            ref = np.asarray(ref, dtype=float)
            shape = (3,) if c.kind == "point" else (4, 4)
            if ref.shape != shape or not np.all(np.isfinite(ref)):
                raise ValueError(f"contacts[{k}] ({c.link!r}): the reference of a {c.kind} contact must be finite "
                                 f"of shape {shape}, got {ref.shape}")
        out.append(c._replace(reference=ref))
    if not out:
        raise ValueError("contacts is empty: give at least one (link, 'point' | 'frame', frame)")
    return tuple(out)


def rows(contacts: Sequence[Contact]) -> int:
    return sum(3 if c.kind == "point" else 6 for c in contacts)


def check_baumgarte(baumgarte, contacts: Sequence[Contact]) -> tuple[float, float]:
    try:
        kp, kd = (float(x) for x in baumgarte)
    except (TypeError, ValueError):
        raise TypeError(f"baumgarte must be two numbers (kp, kd), got {baumgarte!r}") from None
    if not (np.isfinite(kp) and np.isfinite(kd) and kp >= 0 and kd >= 0):
        raise ValueError(f"baumgarte gains must be finite and ≥ 0, got kp={kp}, kd={kd}")
    if kp > 0:
        for c in contacts:
            if c.reference is None:
                raise ValueError(f"baumgarte kp > 0 needs each contact's reference (where it is held): the "
                                 f"contact on {c.link!r} has none; give (link, kind, frame, reference)")
    return kp, kd


def check_rtol(rtol) -> float:
    if rtol is None:
        return RTOL
    r = float(rtol)
    if not (np.isfinite(r) and 0.0 < r < 1.0):
        raise ValueError(f"rtol must be in (0, 1), got {rtol!r}")
    return r


def check_restitution(e) -> float:
    e = float(e)
    if not (np.isfinite(e) and 0.0 <= e <= 1.0):
        raise ValueError(f"restitution must be in [0, 1], got {e!r}")
    return e


def _point_frame(c: Contact) -> str:
    return "local" if c.frame == "local" else "local_world_aligned"


def constraint_jacobian(robot, tr: Tree, contacts: Sequence[Contact]) -> Array:
    """``(B, m, nv)``: the contacts' rows stacked (point: the linear rows of its frame's Jacobian)."""
    return np.concatenate([jacobian_at(robot, tr, c.link, _point_frame(c))[:, 3:] if c.kind == "point"
                           else jacobian_at(robot, tr, c.link, c.frame) for c in contacts], axis=1)


def constraint_bias(robot, tr: Tree, contacts: Sequence[Contact]) -> Array:
    """``(B, m)``: ``J̇ q̇`` of the stacked rows (a point: its classical acceleration at ``q̈ = 0``)."""
    return np.concatenate([acceleration_at(robot, tr, None, c.link, _point_frame(c), "classical")[:, 3:]
                           if c.kind == "point" else bias_at(robot, tr, c.link, c.frame) for c in contacts], axis=1)


def constraint_velocity(robot, tr: Tree, contacts: Sequence[Contact]) -> Array:
    """``(B, m)``: ``J q̇`` of the stacked rows."""
    return np.concatenate([velocity_at(robot, tr, c.link, _point_frame(c))[:, 3:] if c.kind == "point"
                           else velocity_at(robot, tr, c.link, c.frame) for c in contacts], axis=1)


def constraint_error(robot, tr: Tree, contacts: Sequence[Contact]) -> Array:
    """``(B, m)``: each contact's position error ``e(q)`` in its rows' coordinates: a point ``p − p_ref`` (world
    axes, or the link's), a frame ``log(H_ref⁻¹ H)`` (a body twist) carried into ``frame`` as a velocity is.
    ``reference`` may carry the batch axis (``(B, 3)``, ``(B, 4, 4)``)."""
    out = []
    for c in contacts:
        H = at_link(robot, tr, c.link)[0]
        if c.kind == "point":
            d = H[:, :3, 3] - c.reference
            out.append(np.einsum("bji,bj->bi", H[:, :3, :3], d) if c.frame == "local" else d)
            continue
        e = se3.log(se3.inv(c.reference) @ H)  # body-twist coordinates of the error
        if c.frame == "world":
            e = np.einsum("bij,bj->bi", se3.Ad(H), e)
        elif c.frame == "local_world_aligned":
            R = H[:, :3, :3]
            e = np.concatenate([np.einsum("bij,bj->bi", R, e[:, :3]), np.einsum("bij,bj->bi", R, e[:, 3:])], axis=1)
        out.append(e)
    return np.concatenate(out, axis=1)


def references(robot, q: Array, contacts: Sequence[Contact]) -> tuple[Contact, ...]:
    """The contacts held where they are at ``q`` ``(B, nq)`` (references ``(B, 3)`` or ``(B, 4, 4)``), except
    those given a reference already."""
    tr = tree(robot, q, np.zeros((q.shape[0], robot.nv)))
    out = []
    for c in contacts:
        if c.reference is None:
            H = at_link(robot, tr, c.link)[0]
            c = c._replace(reference=H[:, :3, 3].copy() if c.kind == "point" else H.copy())
        out.append(c)
    return tuple(out)


def _mass_solve(robot, q: Array, *rhs: Array) -> list[Array]:
    """``M⁻¹ x`` for each ``x`` ``(B, nv, ·)``, one factorisation of ``M`` (armature included)."""
    M = one(robot.mass_matrix, q)
    X = np.linalg.solve(M, np.concatenate(rhs, axis=2))
    return np.split(X, np.cumsum([x.shape[2] for x in rhs])[:-1], axis=2)


def constrained_forward_dynamics(robot, q: Array, qd: Array, tau: Array, contacts: Sequence[Contact],
                                 baumgarte: tuple[float, float] = (0.0, 0.0), rtol: float = RTOL,
                                 tr: Tree | None = None) -> tuple[Array, Array]:
    """``(q̈ (B, nv), λ (B, m))`` under the contacts (module doc), for ``q`` ``(B, nq)``, ``qd``, ``tau`` ``(B, nv)``."""
    kp, kd = baumgarte
    tr = tree(robot, q, qd) if tr is None else tr
    h = one(robot.inverse_dynamics, q, qd, np.zeros_like(qd))  # C q̇ + N
    J = constraint_jacobian(robot, tr, contacts)
    a0, MJ = _mass_solve(robot, q, (tau - h)[:, :, None], np.swapaxes(J, 1, 2))  # M⁻¹ (τ − C q̇ − N), M⁻¹ Jᵀ
    a0 = a0[:, :, 0]
    rhs = -constraint_bias(robot, tr, contacts) - np.einsum("bij,bj->bi", J, a0)  # −J̇ q̇ − J q̈₀
    if kd:
        rhs -= kd * constraint_velocity(robot, tr, contacts)  # − kd J q̇
    if kp:
        rhs -= kp * constraint_error(robot, tr, contacts)  # − kp e(q)
    lam = psd_solve(J @ MJ, rhs, rtol)  # (J M⁻¹ Jᵀ) λ = rhs
    return a0 + np.einsum("bij,bj->bi", MJ, lam), lam  # q̈ = q̈₀ + M⁻¹ Jᵀ λ


def impulse_dynamics(robot, q: Array, qd: Array, contacts: Sequence[Contact], restitution: float = 0.0,
                     rtol: float = RTOL) -> tuple[Array, Array]:
    """``(q̇⁺ (B, nv), Π (B, m))``: ``M (q̇⁺ − q̇⁻) = Jᵀ Π``, ``J q̇⁺ = −e J q̇⁻``."""
    J = constraint_jacobian(robot, tree(robot, q, qd), contacts)
    (MJ,) = _mass_solve(robot, q, np.swapaxes(J, 1, 2))
    imp = psd_solve(J @ MJ, -(1.0 + restitution) * np.einsum("bij,bj->bi", J, qd), rtol)  # (J M⁻¹ Jᵀ) Π = −(1+e) J q̇⁻
    return qd + np.einsum("bij,bj->bi", MJ, imp), imp


class ContactMethods:
    """The contact methods of :class:`liescrew.Robot` (a mixin, as :class:`liescrew.algorithms.taskspace.TaskSpaceMethods`):
    each checks its arguments here and runs the functions above over the batch."""

    def constrained_forward_dynamics(self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike, contacts,
                                     baumgarte: tuple[float, float] = (0.0, 0.0),
                                     rtol: float | None = None) -> tuple[Array, Array]:
        """``(q̈, λ)`` under rigid contacts, ``(..., nv)`` and ``(..., m)``: see
        :func:`liescrew.algorithms.contacts.constrained_forward_dynamics` (``contacts``: ``(link, "point" | "frame", frame[,
        reference])``, ``λ`` the contact forces in each contact's frame, stacked)."""
        cs = parse(self, contacts)
        kp, kd = check_baumgarte(baumgarte, cs)
        rtol = check_rtol(rtol)
        m = rows(cs)
        lead, flat = self._states(q=q, qd=qd, tau=tau)

        def kernel(q, qd, tau):
            a, lam = constrained_forward_dynamics(self, q, qd, tau, cs, (kp, kd), rtol)
            return np.concatenate([a, lam], axis=1)
        out = batch.run(kernel, lead, flat, (self.nv + m,), chunk=self._task_chunk())
        return out[..., : self.nv], out[..., self.nv :]

    def impulse_dynamics(self, q: ArrayLike, qd: ArrayLike, contacts, restitution: float = 0.0,
                         rtol: float | None = None) -> tuple[Array, Array]:
        """``(q̇⁺, Π)`` after an impact on ``contacts``, ``(..., nv)`` and ``(..., m)``: see
        :func:`liescrew.algorithms.contacts.impulse_dynamics`."""
        cs = parse(self, contacts)
        e = check_restitution(restitution)
        rtol = check_rtol(rtol)
        m = rows(cs)
        lead, flat = self._states(q=q, qd=qd)

        def kernel(q, qd):
            v, imp = impulse_dynamics(self, q, qd, cs, e, rtol)
            return np.concatenate([v, imp], axis=1)
        out = batch.run(kernel, lead, flat, (self.nv + m,), chunk=self._task_chunk())
        return out[..., : self.nv], out[..., self.nv :]
