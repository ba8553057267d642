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

``M⁻¹`` is never formed: ``M⁻¹ (τ − C q̇ − N)`` and ``M⁻¹ Jᵀ`` come from the tree-sparse ``M = Lᵀ D L``
(:func:`liescrew.algorithms.taskspace.ltdl_solve`), and ``(J M⁻¹ Jᵀ) λ = …`` from its unrolled ``L D Lᵀ``
(:func:`liescrew.algorithms.taskspace.spd_solve`) where every pivot is above ``rtol`` times the largest diagonal
entry: straight-line code, which the generated kernels of the ``compiled`` and ``numba`` backends are traced
from (:func:`constrained_kernel`, one per robot and contact set). Redundant contacts (four feet of a table, two
point contacts on one line, more rows than the robot can move) make ``J M⁻¹ Jᵀ`` singular: those configurations
are solved by its eigen-decomposition, dropping the eigenvalues at or below
``rtol`` (default :data:`RTOL` ``= 1e-10``) times the largest, which gives the minimum-norm ``λ`` among those
that hold the contacts; ``q̈`` is then unique (the constraint forces that are dropped do no work on any motion
the contacts allow). A redundant set must be consistent (``J q̈ = −J̇ q̇ − s`` solvable), which holonomic
constraints of one rigid body are.

An impact (:func:`impulse_dynamics`) solves ``M (q̇⁺ − q̇⁻) = Jᵀ Π`` with ``J q̇⁺ = −e J q̇⁻`` (``e`` the
restitution), in the same way.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from liescrew.algorithms.jacobian import link_frame
from liescrew.algorithms.taskspace import (
    Shortcut,
    Tree,
    acceleration_at,
    at_link,
    bias_at,
    bias_forces,
    chain_parents,
    check_frame,
    check_pivots,
    flat_kernel,
    jacobian_at,
    kernel_rows,
    ldl_pivots_source,
    mass_matrix,
    mass_solve,
    psd_inverse,
    run,
    shortcut,
    spd_solve,
    tree,
    velocity_at,
)
from liescrew.lie import se3
from liescrew.multibody import checks

Array = NDArray[np.float64]
KINDS = ("point", "frame")
RTOL = 1e-10  # eigenvalues of J M⁻¹ Jᵀ at or below RTOL × the largest are redundant directions


class Contact(NamedTuple):
    """One rigid contact (module doc)."""

    link: str
    kind: str = "point"
    frame: str = "local_world_aligned"
    reference: np.ndarray | None = None


FORMS = "(link, 'point' | 'frame', frame[, reference]) or a Contact"


def parse(robot, contacts) -> tuple[Contact, ...]:
    """Checks ``contacts`` and names what is wrong. The forms (docs/contacts.md): one contact or a sequence of
    them, each a tuple (or list) ``(link[, kind[, frame[, reference]]])`` (:class:`Contact`'s fields, in order,
    with its defaults), a :class:`Contact`, or a link's name alone (a point contact in world axes). A mapping is
    refused (``TypeError``): iterating it gives its keys only, so ``{link: kind}`` would lose the kind, and
    ``λ``'s rows follow the contacts' order; a set has no order either."""
    if isinstance(contacts, (str, Contact)) or (
        isinstance(contacts, tuple) and contacts and isinstance(contacts[0], str)
    ):
        contacts = [contacts]
    if isinstance(contacts, (Mapping, set, frozenset)):
        why = (
            "a mapping gives its keys only (its values, the kinds, would be lost): write [(link, kind, frame), ...]"
            if isinstance(contacts, Mapping)
            else "a set has no order, and λ's rows follow the contacts' order: give a list"
        )
        raise TypeError(
            f"contacts must be a sequence of contacts, each {FORMS}; got a {type(contacts).__name__}: {why}"
        )
    try:
        items = list(contacts)
    except TypeError:
        raise TypeError(
            f"contacts must be a sequence of contacts, each {FORMS}, got {type(contacts).__name__}"
        ) from None
    out = []
    for k, c in enumerate(items):
        if isinstance(c, str):
            c = (c,)
        if isinstance(c, Mapping):
            raise TypeError(
                f"contacts[{k}] must be {FORMS}, got a {type(c).__name__} {c!r}: write Contact(**contact) "
                "or a tuple (link, kind, frame)"
            )
        if not isinstance(c, (tuple, list)) or not 1 <= len(c) <= 4:
            raise TypeError(f"contacts[{k}] must be {FORMS}, got {c!r}")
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
                raise ValueError(
                    f"contacts[{k}] ({c.link!r}): the reference of a {c.kind} contact must be finite "
                    f"of shape {shape}, got {ref.shape}"
                )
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
                raise ValueError(
                    f"baumgarte kp > 0 needs each contact's reference (where it is held): the "
                    f"contact on {c.link!r} has none; give (link, kind, frame, reference)"
                )
    return kp, kd


def check_rtol(rtol) -> float:
    """``rtol``: ``None`` (:data:`RTOL`) or a number in ``(0, 1)`` (:func:`liescrew.multibody.checks.number`)."""
    if rtol is None:
        return RTOL
    r = checks.number(rtol, "rtol", positive=True)
    if not r < 1.0:
        raise ValueError(f"rtol must be in (0, 1), got {r:g}")
    return r


def check_restitution(e) -> float:
    """``restitution``: a number in ``[0, 1]`` (:func:`liescrew.multibody.checks.number`)."""
    return checks.number(e, "restitution", low=0.0, high=1.0)


def _point_frame(c: Contact) -> str:
    return "local" if c.frame == "local" else "local_world_aligned"


def constraint_jacobian(robot, tr: Tree, contacts: Sequence[Contact]) -> Array:
    """``(B, m, nv)``: the contacts' rows stacked (point: the linear rows of its frame's Jacobian)."""
    return np.concatenate(
        [
            jacobian_at(robot, tr, c.link, _point_frame(c))[:, 3:]
            if c.kind == "point"
            else jacobian_at(robot, tr, c.link, c.frame)
            for c in contacts
        ],
        axis=1,
    )


def constraint_bias(robot, tr: Tree, contacts: Sequence[Contact]) -> Array:
    """``(B, m)``: ``J̇ q̇`` of the stacked rows (a point: its classical acceleration at ``q̈ = 0``)."""
    return np.concatenate(
        [
            acceleration_at(robot, tr, None, c.link, _point_frame(c), "classical")[:, 3:]
            if c.kind == "point"
            else bias_at(robot, tr, c.link, c.frame)
            for c in contacts
        ],
        axis=1,
    )


def constraint_velocity(robot, tr: Tree, contacts: Sequence[Contact]) -> Array:
    """``(B, m)``: ``J q̇`` of the stacked rows."""
    return np.concatenate(
        [
            velocity_at(robot, tr, c.link, _point_frame(c))[:, 3:]
            if c.kind == "point"
            else velocity_at(robot, tr, c.link, c.frame)
            for c in contacts
        ],
        axis=1,
    )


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


def _solve_m(robot, M: Array, X: Array, G: Array | None) -> tuple[Array, Array]:
    """``(M⁻¹ X, pivots)``: by the tree-sparse ``M = Lᵀ D L`` (:func:`liescrew.algorithms.taskspace.ltdl`), or,
    in a mimic robot's coordinates (``G`` given, ``M`` that of the coordinates, not tree-sparse), by the same
    factorisation, dense (:func:`liescrew.algorithms.taskspace.chain_parents`)."""
    return mass_solve(robot, M, X, None if G is None else chain_parents(M.shape[-1]))


def constrained_rows(
    robot,
    q: Array,
    qd: Array,
    tau: Array,
    contacts: Sequence[Contact],
    kp: float,
    kd: float,
    rtol: float | None = None,
    G: Array | None = None,
) -> tuple[Array, ...]:
    """The KKT solve of the module doc by its Schur complement, with what decides whether it holds:
    ``(q̈ (B, nv), λ (B, m), D, diag M (B, nv), d, diag G (B, m))``, ``D`` the pivots of ``M = Lᵀ D L``
    (:func:`liescrew.algorithms.taskspace.ltdl`: ``M⁻¹`` is never formed) and ``d`` those of the ``LDLᵀ`` solve
    with ``G = J M⁻¹ Jᵀ`` (:func:`liescrew.algorithms.taskspace.spd_solve`). Straight-line: the generated kernels
    are traced from this function. With ``rtol``: ``G`` is solved by its eigen-decomposition instead,
    rank-revealing (eigenvalues at or below ``rtol`` times the largest dropped: the minimum-norm ``λ``). With
    ``G`` (a mimic robot's map, ``(nv, n)``): ``q``, ``qd`` are the tree's (``G q + b``, ``G q̇``), ``tau`` and
    ``q̈`` the ``n`` coordinates', solved with ``Gᵀ M G``, ``Gᵀ (C q̇ + N)`` and the rows ``J G``."""
    tr = tree(robot, q, qd)
    M = mass_matrix(robot, q)
    _, h = bias_forces(robot, q, qd)  # C q̇ + N
    J = constraint_jacobian(robot, tr, contacts)
    if G is not None:  # the mimic robot's coordinates (J̇ q̇, J q̇ and e(q) are the tree's as they are)
        M, h, J = np.swapaxes(G, 0, 1) @ M @ G, h @ G, J @ G
    # M⁻¹ (τ − C q̇ − N) and M⁻¹ Jᵀ, by one factorisation
    X, D = _solve_m(robot, M, np.concatenate([(tau - h)[:, :, None], np.swapaxes(J, 1, 2)], axis=2), G)
    a0, MJ = X[:, :, 0], X[:, :, 1:]
    rhs = -constraint_bias(robot, tr, contacts) - np.einsum("bij,bj->bi", J, a0)  # −J̇ q̇ − J q̈₀
    if kd:
        rhs = rhs - kd * constraint_velocity(robot, tr, contacts)  # − kd J q̇
    if kp:
        rhs = rhs - kp * constraint_error(robot, tr, contacts)  # − kp e(q)
    Gs = J @ MJ  # J M⁻¹ Jᵀ
    if rtol is None:
        lam, d = spd_solve(Gs, rhs[:, :, None])  # (J M⁻¹ Jᵀ) λ = rhs
        lam = lam[:, :, 0]
    else:
        lam, d = (psd_inverse(Gs, rtol=rtol) @ rhs[:, :, None])[:, :, 0], np.ones(rhs.shape)
    qdd = a0 + np.einsum("bij,bj->bi", MJ, lam)  # q̈ = q̈₀ + M⁻¹ Jᵀ λ
    return qdd, lam, D, np.einsum("bkk->bk", M), d, np.einsum("bkk->bk", Gs)


def impulse_rows(
    robot,
    q: Array,
    qd: Array,
    contacts: Sequence[Contact],
    restitution: float,
    rtol: float | None = None,
    G: Array | None = None,
    qd_r: Array | None = None,
) -> tuple[Array, ...]:
    """``(q̇⁺, Π, D, diag M, d, diag G)`` of an impact, as :func:`constrained_rows`: ``M (q̇⁺ − q̇⁻) = Jᵀ Π``,
    ``(J M⁻¹ Jᵀ) Π = −(1 + e) J q̇⁻``. With ``G`` (a mimic robot's map): ``q``, ``qd`` the tree's, ``qd_r`` the
    coordinates' ``q̇⁻`` (``qd = G qd_r``) and ``q̇⁺`` theirs."""
    M = mass_matrix(robot, q)
    J = constraint_jacobian(robot, tree(robot, q, qd), contacts)
    rhs = -(1.0 + restitution) * np.einsum("bij,bj->bi", J, qd)  # J q̇ = (J G) q̇_r
    if G is not None:
        M, J, qd = np.swapaxes(G, 0, 1) @ M @ G, J @ G, qd_r
    MJ, D = _solve_m(robot, M, np.swapaxes(J, 1, 2), G)  # M⁻¹ Jᵀ
    Gs = J @ MJ
    if rtol is None:
        imp, d = spd_solve(Gs, rhs[:, :, None])
        imp = imp[:, :, 0]
    else:
        imp, d = (psd_inverse(Gs, rtol=rtol) @ rhs[:, :, None])[:, :, 0], np.ones(rhs.shape)
    return qd + np.einsum("bij,bj->bi", MJ, imp), imp, D, np.einsum("bkk->bk", M), d, np.einsum("bkk->bk", Gs)


def checked(robot, out: tuple[Array, ...], rtol: float, again, pivots=None) -> tuple[Array, Array]:
    """``(x, λ)`` of :func:`constrained_rows` or :func:`impulse_rows` once ``M``'s pivots are checked
    (``LinAlgError`` naming the coordinate; ``pivots(D, diag M)`` where the caller checks them, else
    :func:`liescrew.algorithms.taskspace.check_pivots`); the configurations whose pivots of ``G`` are not all above
    ``rtol · max_j G_jj`` (redundant or near-redundant contacts) are solved again by ``again(bad)``, the
    rank-revealing eigen-decomposition."""
    x, lam, D, Md, d, Gd = out
    if pivots is None:
        check_pivots(robot, D, Md)
    else:
        pivots(D, Md)
    with np.errstate(invalid="ignore"):
        ok = (d > rtol * Gd.max(axis=-1, keepdims=True)).all(axis=-1)
    if not ok.all():
        bad = ~ok
        x, lam = np.array(x), np.array(lam)
        x[bad], lam[bad] = again(bad)[:2]
    return x, lam


def split_rows(rows: Array, nv: int, m: int) -> tuple[Array, ...]:
    """A generated kernel's flat output ``(B, 2 nv + 2 m + nv + m)`` as :func:`constrained_rows`' tuple."""
    return tuple(np.split(rows, np.cumsum([nv, m, nv, nv, m]), axis=1))


def kernel_spec(contacts: Sequence[Contact], kp: float, kd: float) -> tuple | None:
    """The generated kernel's key for these contacts and gains (``None``: no kernel; the position term of a
    frame contact, ``log(H_ref⁻¹ H)``, is not straight-line). A point contact's reference is an input."""
    if kp and any(c.kind == "frame" for c in contacts):
        return None
    return tuple((c.link, c.kind, c.frame) for c in contacts), float(kp), float(kd)


def constrained_kernel(robot, q: Array, qd: Array, tau: Array, ref: Array | None = None, *, spec) -> Array:
    """:func:`constrained_rows` batch last, flattened, ``(n_out, B)``: what the generated kernels are traced from
    (``spec`` from :func:`kernel_spec`; ``ref`` ``(3 k, B)`` the point references where ``kp > 0``)."""
    cs, kp, kd = spec
    contacts = [Contact(*c) for c in cs]
    if ref is not None:
        contacts = [c._replace(reference=ref[3 * k : 3 * k + 3].T) for k, c in enumerate(contacts)]
    out = constrained_rows(robot, q.T, qd.T, tau.T, contacts, kp, kd)
    return flat_kernel(out)


def kernel_inputs(contacts: Sequence[Contact], kp: float, q: Array) -> list[Array]:
    """The reference input of :func:`constrained_kernel` ``(B, 3 k)`` where ``kp > 0``, else nothing."""
    if not kp:
        return []
    return [np.concatenate([np.broadcast_to(c.reference, (q.shape[0], 3)) for c in contacts], axis=1)]


def constrained_checks_source(nv: int, spec: tuple, o: str = "o", indent: str = "    ") -> list[str]:
    """Source lines that ``return False`` unless :func:`checked` takes the flat output ``o`` of
    :func:`constrained_kernel` (``q̈``, ``λ``, ``D``, diag ``M``, ``d``, diag ``G``) as it is: ``M``'s pivots
    regular (:func:`liescrew.algorithms.taskspace.check_pivots`) and every pivot ``d_j`` of ``G = J M⁻¹ Jᵀ`` above
    ``rtol · max_k G_kk`` (the tolerance read from a variable ``rtol``; written ``d_j > rtol · G_kk`` for every
    ``k``, which is the same test, a NaN failing it as NumPy's ``max`` does). Where it fails (redundant contacts,
    a singular ``M``) the full path solves or raises."""
    m = sum(3 if kind == "point" else 6 for _, kind, _ in spec[0])
    d, g = 3 * nv + m, 3 * nv + 2 * m
    return ldl_pivots_source(nv, nv + m, o, indent) + [
        f"{indent}for j in range({m}):",
        f"{indent}    for k in range({m}):",
        f"{indent}        if not {o}[{d} + j] > rtol * {o}[{g} + k]:",
        f"{indent}            return False",
    ]


def _constrained_single(robot, contacts, baumgarte=(0.0, 0.0), rtol=None) -> Shortcut | None:
    """The shortcut of :meth:`ContactMethods.constrained_forward_dynamics`: the generated kernel of the contact set,
    its checks at ``rtol``; none with a position term (``kp > 0``: the references are an input of the kernel)."""
    cs = parse(robot, contacts)
    kp, kd = check_baumgarte(baumgarte, cs)
    r = check_rtol(rtol)
    spec = kernel_spec(cs, kp, kd)
    if spec is None or kp:
        return None
    nv, m = robot.nv, rows(cs)
    return Shortcut("constrained", spec, r, lambda o: (o[:nv], o[nv : nv + m]))


def constrained_forward_dynamics(
    robot,
    q: Array,
    qd: Array,
    tau: Array,
    contacts: Sequence[Contact],
    baumgarte: tuple[float, float] = (0.0, 0.0),
    rtol: float = RTOL,
    G: Array | None = None,
    pivots: Callable[[Array, Array], None] | None = None,
) -> tuple[Array, Array]:
    """``(q̈ (B, nv), λ (B, m))`` under the contacts (module doc), for ``q`` ``(B, nq)``, ``qd``, ``tau`` ``(B, nv)``:
    on the robot's generated kernel where it has one (:func:`liescrew.algorithms.taskspace.kernel_rows`), else
    :func:`constrained_rows` on NumPy arrays; then :func:`checked`. With ``G`` (a mimic robot's map, whose tree
    ``robot`` is): ``tau`` and ``q̈`` in its coordinates (:func:`constrained_rows`), on NumPy arrays, ``M``'s pivots
    checked by ``pivots``."""
    kp, kd = baumgarte
    spec = kernel_spec(contacts, kp, kd) if G is None else None
    flat = (
        None if spec is None else kernel_rows(robot, "constrained", spec, [q, qd, tau] + kernel_inputs(contacts, kp, q))
    )
    if flat is not None:
        out = split_rows(flat, robot.nv, rows(contacts))
    else:
        out = constrained_rows(robot, q, qd, tau, contacts, kp, kd, G=G)

    def again(bad):
        cs = [
            c
            if c.reference is None or np.ndim(c.reference) == (1 if c.kind == "point" else 2)
            else c._replace(reference=c.reference[bad])
            for c in contacts
        ]
        return constrained_rows(robot, q[bad], qd[bad], tau[bad], cs, kp, kd, rtol, G=G)

    return checked(robot, out, rtol, again, pivots)


def impulse_dynamics(
    robot,
    q: Array,
    qd: Array,
    contacts: Sequence[Contact],
    restitution: float = 0.0,
    rtol: float = RTOL,
    G: Array | None = None,
    pivots: Callable[[Array, Array], None] | None = None,
    qd_r: Array | None = None,
) -> tuple[Array, Array]:
    """``(q̇⁺ (B, nv), Π (B, m))``: ``M (q̇⁺ − q̇⁻) = Jᵀ Π``, ``J q̇⁺ = −e J q̇⁻`` (:func:`impulse_rows`, checked);
    ``G``, ``qd_r``: a mimic robot's map and its ``q̇⁻`` (:func:`impulse_rows`), ``pivots`` as in
    :func:`constrained_forward_dynamics`."""
    out = impulse_rows(robot, q, qd, contacts, restitution, G=G, qd_r=qd_r)

    def again(bad):
        return impulse_rows(
            robot, q[bad], qd[bad], contacts, restitution, rtol, G=G, qd_r=None if qd_r is None else qd_r[bad]
        )

    return checked(robot, out, rtol, again, pivots)


class ContactMethods:
    """The contact methods of :class:`liescrew.Robot` (a mixin, as :class:`liescrew.algorithms.taskspace.TaskSpaceMethods`):
    each checks its arguments here and runs the functions above over the batch."""

    @shortcut(_constrained_single)
    def constrained_forward_dynamics(
        self,
        q: ArrayLike,
        qd: ArrayLike,
        tau: ArrayLike,
        contacts,
        baumgarte: tuple[float, float] = (0.0, 0.0),
        rtol: float | None = None,
    ) -> tuple[Array, Array]:
        """``(q̈, λ)`` under rigid contacts, ``(..., nv)`` and ``(..., m)``: see
        :func:`liescrew.algorithms.contacts.constrained_forward_dynamics` (``contacts``: ``(link, "point" | "frame", frame[,
        reference])``, ``λ`` the contact forces in each contact's frame, stacked)."""
        cs = parse(self, contacts)
        kp, kd = check_baumgarte(baumgarte, cs)
        rtol = check_rtol(rtol)
        m = rows(cs)

        def kernel(q, qd, tau):
            a, lam = constrained_forward_dynamics(self, q, qd, tau, cs, (kp, kd), rtol)
            return np.concatenate([a, lam], axis=1)

        spec = kernel_spec(cs, kp, kd)
        out = self._over(kernel, (self.nv + m,), None if spec is None else "constrained", spec, q=q, qd=qd, tau=tau)
        return out[..., : self.nv], out[..., self.nv :]

    def impulse_dynamics(
        self, q: ArrayLike, qd: ArrayLike, contacts, restitution: float = 0.0, rtol: float | None = None
    ) -> tuple[Array, Array]:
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

        out = run(kernel, lead, flat, (self.nv + m,), chunk=self._task_chunk())
        return out[..., : self.nv], out[..., self.nv :]
