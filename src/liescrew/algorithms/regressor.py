"""The inertial-parameter regressor ``Y(q, q̇, q̈)``, with ``τ = Y π`` (batch last, as :mod:`liescrew.algorithms.rnea`).

Each moving body ``i`` has ten numbers ``π_i = (m, h_x, h_y, h_z, J_xx, J_xy, J_yy, J_xz, J_yz, J_zz)`` in its own
frame: the mass, the first moment ``h = m c`` and the rotational inertia ``J`` about the body frame's origin
(Pinocchio's ``Inertia.toDynamicParameters`` order). The body's 6x6 inertia ``I = [[J, h̃], [h̃ᵀ, m 1]]`` is linear
in them, and so is the wrench RNEA asks of it (eq. 6.3 with the base accelerating upwards against gravity):

    f_i = I_i a_i − ad_{v_i}ᵀ (I_i v_i) = A(v_i, a_i) π_i,    v = (ω, u),  a = (ω̇, u̇)  (body coordinates)

Term by term, with ``ā = u̇ + ω × u``: the mass column ``(0, ā)``; the first moment ``(−ā × h, ω̇ × h + ω × (ω × h))``,
i.e. the 6x3 block ``[−ã ; ω̇̃ + ω̃ ω̃]`` (from ``ω̃ ũ − ũ ω̃ = (ω × u)~``); the rotational inertia
``(J ω̇ + ω × J ω, 0)``, i.e. ``[L(ω̇) + ω̃ L(ω) ; 0]`` where ``J x = L(x) (J_xx, J_xy, J_yy, J_xz, J_yz, J_zz)``.

Joint ``j`` carries the wrenches of its subtree, so ``τ_j = Σ_{i ⪰ j} S_jᵀ Ad_{H_j^i}ᵀ f_i``. In world coordinates
(``A_i⁰ = Ad_{H_0^i}ᵀ A_i``, ``S_j⁰`` the joint twists of eq. 6.8) this is ``Y[j, block i] = S_j⁰ᵀ A_i⁰`` for every
ancestor ``j ⪯ i`` and zero across branches — the regressor's block structure is the one of ``M`` in crba.py.

A joint's armature (its rotor's inertia, :meth:`liescrew.Robot.with_armature`) adds ``armature_j q̈_j`` to ``τ_j``
(rnea.py): one more parameter per joint that has one (the rotor parameter ``Ia_j`` of the identification literature,
Pinocchio's ``model.armature``), whose column is ``q̈_j`` on joint ``j``'s row and zero elsewhere — never on a floating
base's rows, which have no rotor. These columns follow the bodies', in joint order (:func:`armature_joints`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from liescrew.lie.consistency import parameter_defects
from liescrew.lie.inertia import at_com, inertia_of, parameters_of  # noqa: F401  (parameters_of: read from here)
from liescrew.lie.soa import bracket, cross, hat, twist_to_child, wrench_to_parent
from liescrew.multibody import kinematics

Array = NDArray[np.float64]

PARAMETER_NAMES = ("m", "mc_x", "mc_y", "mc_z", "I_xx", "I_xy", "I_yy", "I_xz", "I_yz", "I_zz")


def _sym_apply(w: Array) -> Array:
    """``L(w)``, ``(..., 3, B) -> (..., 3, 6, B)``: ``J w = L(w) (J_xx, J_xy, J_yy, J_xz, J_yz, J_zz)``."""
    x, y, z = w[..., 0, :], w[..., 1, :], w[..., 2, :]
    o = 0 * x
    return np.stack(
        [
            np.stack([x, y, o, z, o, o], axis=-2),
            np.stack([o, x, y, o, z, o], axis=-2),
            np.stack([o, o, o, x, y, z], axis=-2),
        ],
        axis=-3,
    )


def armature_joints(robot) -> tuple[int, ...]:
    """The joints (indices into ``robot.joint_names``) whose armature is non-zero, in order: one regressor column
    and one entry of ``π`` each (a joint without a rotor has neither)."""
    return tuple(int(j) for j in np.flatnonzero(robot.armature))


def regressor(robot, q: Array, qd: Array, qdd: Array) -> Array:
    """``Y`` with ``τ = Y π``: ``q`` ``(nq, B)``, ``qd``, ``qdd`` ``(nv, B)`` → ``(nv, 10 b + a, B)``, ``b`` bodies of
    ten columns each in the order of :data:`PARAMETER_NAMES`: a floating robot's base first, then body ``i`` of
    joint ``i``; then one column per joint with armature (:func:`armature_joints`, ``a`` of them): ``q̈_j`` on its
    row. The base's rows are ``S_bᵀ A⁰`` with its six world screws, as any joint's."""
    qb, qj = kinematics.split(robot, q)
    (vb, qd), (ab, qdd) = kinematics.split(robot, qd, True), kinematics.split(robot, qdd, True)
    n, B = qd.shape
    k = robot.constants
    R, p = kinematics.local(robot, qj)  # Xup_i = H_i^λ(q)
    S = k.screw
    if qb is None:  # a fixed base at rest "accelerates" upwards, a_0 = (0, −g⃗)
        a0 = np.concatenate([0 * robot.gravity, -robot.gravity])[:, None] + 0 * q[0]
        v0 = 0 * a0
    else:  # a free base moves with its own body twist; a_b = Ṫ_b + (0, −R_bᵀ g⃗) as in rnea.py
        v0, a0 = vb, kinematics.base_acceleration(robot, qb, ab)
    v = np.zeros((n, 6, B), dtype=q.dtype)
    a = np.zeros((n, 6, B), dtype=q.dtype)
    for i in range(n):  # forward: v_i = Xup_i v_λ + S_i q̇_i,  a_i = Xup_i a_λ + S_i q̈_i + ad_{v_i} S_i q̇_i
        lam = robot.parent[i]
        v[i] = twist_to_child(R[i], p[i], v[lam] if lam >= 0 else v0) + S[i] * qd[i]
        a[i] = twist_to_child(R[i], p[i], a[lam] if lam >= 0 else a0) + S[i] * qdd[i] + bracket(v[i], S[i]) * qd[i]
    # to world coordinates, A⁰ = Ad_{H_0^i}ᵀ A with H_i^0 = (R, p), and each joint's world screw S_j
    kin = kinematics.world(robot, q, inertia=False)
    A0 = _to_world(kin.R, kin.p, _wrench_columns(v, a))  # (n, 10, 6, B)
    o, ob = (0, 0) if qb is None else (6, 10)  # the base's rows and its ten columns
    rotors = armature_joints(robot)
    Y = np.zeros((o + n, ob + 10 * n + len(rotors), B), dtype=q.dtype)
    if o:
        Ab0 = _to_world(kin.base.R[None], kin.base.p[None], _wrench_columns(v0[None], a0[None]))[0]
        Y[:6, :10] = np.einsum("lxb,cxb->lcb", kin.base.S, Ab0)  # = A_b itself (base coordinates)
        # the base's rows for every body: S_blᵀ A_i⁰ (it carries the whole robot)
        Y[:6, 10 : 10 + 10 * n] = np.einsum("lxb,icxb->licb", kin.base.S, A0).reshape(6, 10 * n, B)
    for i in range(n):  # Y[j, block i] = S_jᵀ A_i⁰ for j ⪯ i
        j = robot.ancestors[i]
        Y[o + j, ob + 10 * i : ob + 10 * i + 10] = np.einsum("jxb,cxb->jcb", kin.S[j], A0[i])
    for c, j in enumerate(rotors):  # τ_j += armature_j q̈_j: the joint's own row (a free base's rows have no rotor)
        Y[o + j, ob + 10 * n + c] = qdd[j]
    return Y


def _wrench_columns(v: Array, a: Array) -> Array:
    """``A(v, a)`` with ``f = I a − ad_vᵀ (I v) = A π`` for body twists and accelerations ``(m, 6, B)`` (body
    coordinates): ``(m, 10, 6, B)``, the parameter axis in front of the wrench components ``(m, f)``."""
    w, u, wd, ud = v[:, :3], v[:, 3:], a[:, :3], a[:, 3:]
    abar = ud + cross(w, u)  # ā = u̇ + ω × u
    W = hat(w)
    zero3 = 0 * hat(abar)
    top = np.concatenate(
        [
            0 * abar[:, :, None],
            -hat(abar),  # m column: no moment;  h: −ā × h
            _sym_apply(wd) + np.einsum("nijb,njcb->nicb", W, _sym_apply(w)),
        ],
        axis=2,
    )
    bottom = np.concatenate(
        [abar[:, :, None], hat(wd) + np.einsum("nijb,njcb->nicb", W, W), np.concatenate([zero3, zero3], axis=2)], axis=2
    )
    return np.swapaxes(np.concatenate([top, bottom], axis=1), 1, 2)


def _to_world(R: Array, p: Array, A: Array) -> Array:
    """``Ad_{H_0^i}ᵀ A = (R m + p × R f, R f)`` for the columns ``A`` ``(m, 10, 6, B)`` of bodies at ``H_i^0 = (R, p)``
    (``(m, 3, 3, B)``, ``(m, 3, B)``)."""
    return wrench_to_parent(R[:, None], p[:, None], A)


# --------------------------------------------------------------------------- the ten numbers and the 6x6 inertia
# parameters_of, inertia_of: liescrew.lie.inertia's (imported above), read from here too (liescrew.tools.symbolic)


def rotational_inertia_at_com(pi: Array) -> Array:
    """``(10,) -> (3, 3)``: ``J_c = J_o + h̃ h̃ / m`` (``J_o`` for a massless body; :func:`liescrew.lie.inertia.at_com`)."""
    return at_com(inertia_of(pi))[2]


def physical_problem(pi: Array) -> str | None:
    """What makes one body's ten numbers unphysical, or ``None``: a negative mass, a first moment without mass,
    or a rotational inertia about the centre of mass that is not positive semidefinite — the one test of
    :mod:`liescrew.lie.consistency` (the URDF loader's). The triangle inequality is :func:`triangle_problem`'s."""
    return next((msg for kind, msg in parameter_defects(pi) if kind in ("mass", "first moment", "psd")), None)


def triangle_problem(pi: Array) -> str | None:
    """The triangle inequality of the principal moments ``I₁ + I₂ ≥ I₃`` (a real body's density is
    non-negative), or ``None`` (:mod:`liescrew.lie.consistency`)."""
    return next((msg for kind, msg in parameter_defects(pi) if kind == "triangle"), None)
