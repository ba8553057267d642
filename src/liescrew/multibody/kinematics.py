"""Forward kinematics by products of exponentials, and the quantities every algorithm starts from.

Shapes: ``q`` is ``(B, n)`` here (the public methods flatten leading batch axes to ``B``). Twists are
``(ω, v)``, angular first, in world (frame 0) coordinates unless said otherwise.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from liescrew.lie import inertia, se3, so3, soa
from liescrew.lie.so3 import quaternion_rotation  # also read from here by liescrew.multibody.floating

Array = NDArray[np.float64]


class Kinematics(NamedTuple):
    """World-frame quantities at one batch of configurations.

    ``H``: ``(B, n, 4, 4)`` body poses ``H_i^0``; ``S``: ``(B, n, 6)`` the joint twists ``T_i`` of eq. 6.8
    (unit screw of joint i in world coordinates, ``T_i = Ad_{H_i^0} s_i``); ``I``: ``(B, n, 6, 6)`` body
    inertias in world coordinates, ``I_i^0 = Ad_{H_0^i}ᵀ I_i Ad_{H_0^i}``.
    """

    H: Array
    S: Array
    I: Array


def base_pose(robot, q: Array) -> Array | None:
    """``(B, nq) -> (B, 4, 4)``: the free base's pose ``H_b^0`` from ``q = (p, quaternion wxyz, …)``; ``None`` for
    a fixed-base robot."""
    if not robot.floating:
        return None
    return se3.from_rp(np.moveaxis(quaternion_rotation(q[:, 3:7].T), -1, 0), q[:, :3])


def body_poses(robot, q: Array) -> Array:
    """``(B, nq) -> (B, n, 4, 4)``: ``H_i^0(q) = H_{λ(i)}^0(q) · H_i^{λ(i)}(0) · exp(ŝ_i q_i)``, where the root's
    ``H_λ^0`` is the free base's pose ``H_b^0`` for a floating robot (the identity for a fixed one): the
    batch-last recursion of :func:`world` (:func:`_compose`), batch first."""
    qb, qj = split(robot, np.ascontiguousarray(np.asarray(q, dtype=float).T))
    R, p, _ = _compose(robot, qj, None if qb is None else (quaternion_rotation(qb[3:7]), qb[:3]))
    return se3.from_rp(np.moveaxis(R, -1, 0), np.moveaxis(p, -1, 0))


def forward(robot, q: Array) -> Kinematics:
    """Poses, world joint twists and world inertias for ``q`` of shape ``(B, nq)`` (joints only: the free
    base's own columns are ``Ad_{H_b^0}``, see :func:`base_pose`)."""
    H = body_poses(robot, q)
    S = np.einsum("bnij,nj->bni", se3.Ad(H), robot.screw)  # T_i = Ad_{H_i^0} s_i
    I = inertia.transform(robot.inertia[None], se3.inv(H))  # I_i^0 = Ad_{H_0^i}ᵀ I_i Ad_{H_0^i}
    return Kinematics(H, S, I)


def columns(robot, q: Array, kin: Kinematics) -> tuple[Array, Array, Array | None]:
    """The velocity coordinates as screws, batch first: ``(T, anc, H_b)`` with ``T`` ``(B, nv, 6)`` the world twist
    of each coordinate's unit rate (a floating base's six first: the columns of ``Ad_{H_b^0}``), ``anc`` ``(nv, nv)``
    the order ``a ⪯ c`` (coordinate ``a`` moves all that ``c`` moves: the base's six are ancestors of every
    coordinate, each other included, so ``a ≺ c`` is ``anc & ~anc.T``) and the base's pose ``(B, 4, 4)`` (``None``
    for a fixed base), for ``q`` ``(B, nq)`` and its :func:`forward` kinematics."""
    if not robot.floating:
        return kin.S, robot.ancestor, None
    n = robot.dof
    Hb = base_pose(robot, q)
    T = np.concatenate([np.swapaxes(se3.Ad(Hb), -1, -2), kin.S], axis=1)  # rows: the columns of Ad_{H_b}
    anc = np.zeros((6 + n, 6 + n), dtype=bool)
    anc[:6] = True
    anc[6:, 6:] = robot.ancestor
    return T, anc, Hb


def moving(robot, anc: Array, body: int) -> Array:
    """``(nv,)``: the coordinates that move ``body`` (``-1``: the base itself, moved by a free base's six alone),
    from the order ``anc`` of :func:`columns`."""
    o = robot.nv - robot.dof
    return anc[:, o + body] if body >= 0 else np.arange(robot.nv) < o


# ---------------------------------------------------------------------------------------------------------
# The same kinematics with the batch axis last (see liescrew.lie.soa), for the recursive algorithms.


class JointConstants(NamedTuple):
    """What does not depend on ``q``, computed once per robot, shaped ``(n, ...)`` to broadcast against the
    kernels' ``(n, ..., B)`` arrays."""

    prismatic: Array  # (n, 1, 1) 1.0 for a prismatic joint, else 0.0
    R0: Array  # (n, 3, 3, 1) rotation of H_i^{λ(i)}(0)
    p0: Array  # (n, 3, 1) its translation
    R0a: Array  # (n, 3, 1) the joint axis in the parent body's axes, R0 a
    K1: Array  # (n, 3, 3, 1) R0 â   (Rodrigues: R0 exp(â q) = R0 + sin q R0 â + (1 − cos q) R0 â²); 0 if prismatic
    K2: Array  # (n, 3, 3, 1) R0 â²
    m: Array  # (n, 1, 1) body masses
    m_inv: Array  # (n, 1, 1) 1/m, 0 for a massless body
    m_sub: Array  # (n, 1, 1) mass of each joint's subtree
    h: Array  # (n, 3) first moments m c in the body frame
    lam: Array  # (n, 3) eigenvalues of the body's rotational inertia J_c about its centre of mass
    U: Array  # (n, 3, 3) its eigenvectors (columns), in the body's axes
    screw: Array  # (n, 6, 1) joint screws in their own frames
    roots: Array = np.zeros(0, dtype=np.int64)  # joints whose parent is the base (fixed or free)
    base: "BaseConstants | None" = None  # the free base's, for a floating robot
    J: "Array | None" = None  # (n, 3, 3) the bodies' rotational inertias about their own origins


class BaseConstants(NamedTuple):
    """The free base's inertia (what is welded to the root link, in its frame) as the kernels use it."""

    m: Array  # (1, 1) its mass
    m_inv: Array  # (1, 1) 1/m (0 if massless)
    h: Array  # (3,) first moment m c in the base frame
    lam: Array  # (3,) eigenvalues of its rotational inertia about its centre of mass
    U: Array  # (3, 3) their eigenvectors
    m_tot: Array  # (1, 1) the whole robot's mass (the composite mass at the base)
    inertia: Array  # (6, 6) the base's inertia in its own frame


def _mass_data(I: Array) -> tuple[Array, Array, Array, Array, Array]:
    """``(m, m_inv, h, lam, U)`` of 6x6 body inertias ``(..., 6, 6)``: mass, 1/m, first moment, and the eigen-
    decomposition of the rotational inertia about the centre of mass — ``None`` for an object array (a model whose
    parameters are symbols, :mod:`liescrew.tools.symbolic`): :func:`_world_inertia` then moves ``J`` by its parallel
    axes, which is polynomial in the parameters."""
    m, h, J = (x[..., 0] for x in soa.inertia_parts(I[..., None]))  # m (..., 1), h = m c in the body frame
    m = m[..., 0].copy()
    if I.dtype == object:  # symbols: no eigen-decomposition (the world inertia is moved by the parallel axes)
        m_inv = np.array([0.0 if _is_zero(x) else 1.0 / x for x in m.reshape(-1)], dtype=object).reshape(m.shape)
        return m, m_inv, h, None, None
    Jc = soa.inertia_at_com(m[..., None, None], h[..., None], J[..., None])[1][..., 0]  # J_c = J_o + m c̃ c̃
    if Jc.size:
        lam, U = np.linalg.eigh(0.5 * (Jc + np.swapaxes(Jc, -1, -2)))
        big = np.take_along_axis(U, np.argmax(np.abs(U), axis=-2)[..., None, :], axis=-2)  # each axis' largest entry
        U = U * np.where(big < 0.0, -1.0, 1.0)  # made positive: the axes' signs do not hang on rounding
    else:
        lam, U = np.zeros(Jc.shape[:-1]), np.zeros(Jc.shape)
    m_inv = np.where(m > 0.0, 1.0 / np.where(m > 0.0, m, 1.0), 0.0)
    return m, m_inv, h, lam, U


def _is_zero(x) -> bool:
    """Whether an entry of an object array is the number 0 (a symbol never is)."""
    return isinstance(x, (int, float, np.integer, np.floating)) and x == 0


def joint_constants(robot) -> JointConstants:
    n = robot.dof
    prismatic = np.array([t == "prismatic" for t in robot.joint_types], dtype=bool)
    R0 = robot.origin[:, :3, :3]
    p0 = robot.origin[:, :3, 3]
    a = np.where(prismatic[:, None], robot.screw[:, 3:], robot.screw[:, :3])
    A = so3.hat(a)
    K1 = np.where(prismatic[:, None, None], 0.0, R0 @ A)
    K2 = np.where(prismatic[:, None, None], 0.0, R0 @ A @ A)
    m, m_inv, h, lam, U = _mass_data(robot.inertia)
    m_sub = m.copy()
    for i in reversed(range(n)):
        if robot.parent[i] >= 0:
            m_sub[robot.parent[i]] += m_sub[i]
    col = lambda x: np.ascontiguousarray(x)[..., None]  # noqa: E731  (add the batch axis)
    roots = np.nonzero(np.asarray(robot.parent) < 0)[0]
    base = None
    if robot.floating:
        mb, mb_inv, hb, lamb, Ub = _mass_data(np.asarray(robot.base_inertia))
        mb, mb_inv = mb[()], mb_inv[()]  # the entries (a symbol is not a 0-d array)
        base = BaseConstants(
            m=np.full((1, 1), mb),
            m_inv=np.full((1, 1), mb_inv),
            h=hb,
            lam=lamb,
            U=Ub,
            m_tot=np.full((1, 1), mb + m_sub[roots].sum()),
            inertia=np.asarray(robot.base_inertia),
        )
    return JointConstants(
        prismatic=col(prismatic.astype(float)[:, None]),
        R0=col(R0),
        p0=col(p0),
        R0a=col(np.einsum("nij,nj->ni", R0, a)),
        K1=col(K1),
        K2=col(K2),
        m=col(m[:, None]),
        m_inv=col(m_inv[:, None]),
        m_sub=col(m_sub[:, None]),
        h=h,
        lam=lam,
        U=U,
        screw=col(robot.screw),
        roots=roots,
        base=base,
        J=robot.inertia[:, :3, :3],
    )


class WorldKinematics(NamedTuple):
    """Batch-last world quantities: ``R`` (n, 3, 3, B) and ``p`` (n, 3, B) body poses, ``S`` (n, 6, B) joint
    twists ``(ω, v)``, and body inertias ``(m (n, 1, 1), h (n, 3, B), J (n, 3, 3, B))`` about the world origin
    (``J`` is ``None`` when not asked for)."""

    R: Array
    p: Array
    S: Array
    m: Array
    h: Array
    J: Array | None
    base: "BaseKinematics | None" = None


class BaseKinematics(NamedTuple):
    """The free base, batch last: pose ``R`` (3, 3, B), ``p`` (3, B); ``S`` (6, 6, B) its six world screws, the
    columns of ``Ad_{H_b^0}`` (``S[k]`` is the world twist of the unit body twist ``e_k``); its inertia about the
    world origin ``(m (1, 1), h (3, B), J (3, 3, B))``."""

    R: Array
    p: Array
    S: Array
    m: Array
    h: Array
    J: Array | None


def split(robot, x: Array, velocity: bool = False) -> tuple[Array | None, Array]:
    """``(base part, joint part)`` of a batch-last ``(nq, B)`` configuration (base ``(7, B)``: ``p``, quaternion
    ``wxyz``) or, with ``velocity``, of an ``(nv, B)`` velocity-like array (base ``(6, B)``: ``(ω, v)`` or
    ``(m, f)``). ``(None, x)`` for a fixed-base robot: the structure decides, not the values."""
    if not robot.floating:
        return None, x
    k = 6 if velocity else 7
    return x[:k], x[k:]


def base_acceleration(robot, qb: Array, ab: Array) -> Array:
    """The free base's "acceleration" in its own axes with gravity as an inertial force, ``a_b = Ṫ_b + (0, −R_bᵀ g⃗)``,
    for ``qb`` ``(7, B)`` and ``ab`` ``(6, B)`` (batch last): RNEA's ``a_0`` for a floating robot."""
    Rb = quaternion_rotation(qb[3:7])
    return np.concatenate([ab[:3], ab[3:] - np.einsum("jib,j->ib", Rb, robot.gravity)])


def _world_inertia(
    R: Array, p: Array, m: Array, m_inv: Array, h_body: Array, lam: Array | None, U: Array | None, J_body: Array
):
    """A body's ``h = m c`` and ``J`` about the world origin from its pose ``(R, p)`` (``(..., 3, 3, B)``,
    ``(..., 3, B)``), by the parallel-axis move :func:`liescrew.lie.soa.inertia_to_parent`: ``h = R h_body + m p``
    and ``J = R J_c Rᵀ − m c̃ c̃`` with ``c = h / m`` the centre of mass in world axes, ``R J_c Rᵀ = (R U) Λ (R U)ᵀ``
    (``J_c = U Λ Uᵀ``) and ``m c̃ c̃ = s̃ s̃``, ``s = h / √m``: the move of the unit-mass ``(1, 0, Λ)`` by ``(R U, s)``,
    which costs fewer operations than the move of ``(m, h_body, J_body)`` itself. That one is taken without the
    eigen-decomposition (``lam`` ``None``: symbols), polynomial in them."""
    if lam is None:
        return soa.inertia_to_parent(R, p, m, np.asarray(h_body)[..., None], np.asarray(J_body)[..., None])
    h, _ = soa.inertia_to_parent(R, p, m, h_body[..., None], None)  # h = R h_body + m p
    L = np.zeros(lam.shape + (3, 1))
    L[..., [0, 1, 2], [0, 1, 2], 0] = lam  # Λ = diag λ
    s = h * np.sqrt(m_inv)  # m c̃ c̃ = s̃ s̃ with s = h / √m
    return h, soa.inertia_to_parent(soa.matmul(R, U[..., None]), s, 1, 0 * s, L)[1]


def base_kinematics(robot, qb: Array, inertia: bool = True) -> BaseKinematics:
    """The free base at ``qb = (p, quaternion wxyz)`` ``(7, B)`` (batch last)."""
    k = robot.constants.base
    R = quaternion_rotation(qb[3:7])
    p = qb[:3]
    S = np.swapaxes(soa.adjoint(R, p), 0, 1)  # S[k] = Ad_{H_b} e_k, the columns of Ad_{H_b}
    if not inertia:
        return BaseKinematics(R, p, S, k.m, soa.inertia_to_parent(R, p, k.m, k.h[:, None], None)[0], None)
    h, J = _world_inertia(R, p, k.m, k.m_inv, k.h, k.lam, k.U, np.asarray(k.inertia)[:3, :3])
    return BaseKinematics(R, p, S, k.m, h, J)


def local(robot, q: Array) -> tuple[Array, Array]:
    """Each joint's pose in its parent body, ``H_i^λ(q) = H_i^λ(0) exp(ŝ_i q_i) = (R, p)``, for ``q`` of shape
    ``(n, B)``: ``R`` (n, 3, 3, B) by Rodrigues (:func:`liescrew.lie.soa.rodrigues`) with the constant parts
    ``R0 â``, ``R0 â²`` precomputed, ``p`` (n, 3, B)."""
    k = robot.constants
    R = soa.rodrigues(k.R0, k.K1, k.K2, np.sin(q), 1.0 - np.cos(q))  # R0 exp(â q): A = sin q, B = 1 − cos q
    if not robot.has_prismatic:
        return R, np.broadcast_to(k.p0, k.p0.shape[:-1] + q.shape[-1:])
    p = k.p0 + k.R0a * (k.prismatic * q[:, None])  # a prismatic joint translates along its axis
    return R, p


def _compose(robot, q: Array, base: tuple[Array, Array] | None) -> tuple[Array, Array, Array]:
    """The one forward-kinematics recursion, batch last: ``H_i^0 = H_λ^0 H_i^λ(q)`` for the joints' ``q``
    ``(n, B)``, from the root's parent ``base = (R_b, p_b)`` (a free base's pose; ``None``: the fixed world).
    Returns ``R`` (n, 3, 3, B), ``p`` (n, 3, B) and each joint's axis in world axes (n, 3, B)."""
    k = robot.constants
    n, B = q.shape
    Rl, pl = local(robot, q)
    R = np.empty((n, 3, 3, B), dtype=q.dtype)
    p = np.empty((n, 3, B), dtype=q.dtype)
    axis = np.empty((n, 3, B), dtype=q.dtype)  # each joint's axis in world axes (exp(â q) leaves it where it is)
    for i in range(n):  # the only recursion: compose the poses down the tree
        lam = robot.parent[i]
        if lam < 0 and base is None:
            R[i], p[i], axis[i] = Rl[i], pl[i], k.R0a[i]
        else:
            Rp, pp = base if lam < 0 else (R[lam], p[lam])  # the free base is the root's parent
            R[i] = soa.matmul(Rp, Rl[i])
            p[i] = pp + np.einsum("ijb,jb->ib", Rp, pl[i])
            axis[i] = np.einsum("ijb,j->ib", Rp, k.R0a[i, :, 0])
    return R, p, axis


def world(robot, q: Array, inertia: bool = True) -> WorldKinematics:
    """Forward kinematics for ``q`` of shape ``(nq, B)`` (batch last): ``H_i^0 = H_λ^0 H_i^λ(q)``, the root's
    ``H_λ^0`` being the free base's pose for a floating robot (then ``base`` holds the base's quantities)."""
    k = robot.constants
    qb, q = split(robot, q)
    base = None if qb is None else base_kinematics(robot, qb, inertia)
    R, p, axis = _compose(robot, q, None if base is None else (base.R, base.p))
    # joint twists T_i: revolute (ω, p × ω), a line through the joint origin; prismatic (0, a)
    if robot.has_prismatic:
        rev = 1.0 - k.prismatic
        S = np.concatenate([axis * rev, soa.cross(p, axis) * rev + axis * k.prismatic], axis=1)
    else:
        S = np.concatenate([axis, soa.cross(p, axis)], axis=1)
    # the bodies' inertias about the world origin, from the rotational inertia J_c at the centre of mass c
    if inertia:
        h, J = _world_inertia(R, p, k.m, k.m_inv, k.h, k.lam, k.U, k.J)
    else:
        h, J = soa.inertia_to_parent(R, p, k.m, k.h[..., None], None)  # h = R h_body + m p
    return WorldKinematics(R, p, S, k.m, h, J, base)


def potential(robot, q: Array) -> Array:
    """``P(q) = −Σ_i m_i g⃗ · p_{c_i}^0 = −g⃗ · Σ_i h_i^0`` (eq. 6.10 for any gravity vector: the bodies' first
    moments about the world origin, a free base's included), ``(nq, B) -> (B,)`` (batch last).

    The one definition of ``P``: :meth:`liescrew.Robot.potential_energy` runs it on arrays, the JAX kernel and the
    symbolic forms trace it. The fixed base and what is welded to it do not move: their constant share is left out
    (as Pinocchio). Gravity's zero components add no terms (nor operations to a traced program)."""
    kin = world(robot, q, inertia=False)
    hT = kin.h.sum(axis=0) if kin.base is None else kin.h.sum(axis=0) + kin.base.h  # (3, B)
    g = np.asarray(robot.gravity)
    j = [i for i, gi in enumerate(g) if not (isinstance(gi, (int, float)) and gi == 0.0)]  # a symbol stays
    return -np.einsum("j,jb->b", g[j], hT[j])
