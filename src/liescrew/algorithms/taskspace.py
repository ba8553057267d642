"""Task space: frame velocities and accelerations, ``J̇`` and its bias ``J̇ q̇``, ``M⁻¹`` and the operational-space
terms ``Λ``, ``J̄``, ``μ``, ``p`` (Khatib), for any URDF link (fixed-joint links included), fixed or floating base.

Shapes: the functions take flattened batches, ``q`` ``(B, nq)``, ``qd``/``qdd`` ``(B, nv)``; the public
:class:`Robot` methods (the mixin :class:`TaskSpaceMethods`) take leading batch axes. Twists ``(ω, v)``, angular
first, in one of the Jacobians' three frames (:mod:`liescrew.algorithms.jacobian`): ``"world"``, ``"local"``,
``"local_world_aligned"``.

The twist recursion (world coordinates, section 6.3): ``V_i = V_λ + T_i q̇_i`` and, since the world screw of joint
i moves with its body, ``Ṫ_i = ad_{V_i} T_i``, so ``V̇_i = V̇_λ + T_i q̈_i + ad_{V_i} T_i q̇_i``. A floating base's
six columns ``Ad_{H_b}`` have ``d/dt Ad_{H_b} e_k = ad_{V_b} Ad_{H_b} e_k`` likewise (and ``ad_{V_b} V_b = 0``).
In world coordinates nothing is transformed between a body and its parent, so the recursion is a sum over the
coordinates that move the link: ``V = Σ_c T_c q̇_c``, ``V̇ = Σ_c (T_c q̈_c + ad_{V_c} T_c q̇_c)``, ``V_c`` the twist of
the body coordinate c moves. ``V̇`` is the *spatial* acceleration (the rate of the space twist).

In the other frames (``H = H_link^0 = (R, p)``, ``ṗ`` the velocity of the link's origin):

- ``"local"``: ``T^b = Ad_{H⁻¹} V``; its rate ``Ṫ^b = Ad_{H⁻¹} V̇`` (the term ``−ad_{T^b} T^b`` vanishes);
- ``"local_world_aligned"``: ``(ω, ṗ) = X(p) V`` with ``X(p) = [[1, 0], [−p̃, 1]]``; the spatial acceleration is
  ``X(p) V̇`` (Pinocchio's convention), while the rate of ``(ω, ṗ)`` is the classical ``(ω̇, p̈)``.

The *classical* acceleration in any frame adds ``ω × v`` to the spatial one's linear part: the ordinary
acceleration of the body point at the frame's origin (for ``"world"``, the body point passing the world origin).

``J̇`` is the time derivative of the frame's Jacobian: world ``J̇_c = ad_{V_c} T_c``; local
``Ad_{H⁻¹} J̇_world − ad_{T^b} J_local``; aligned ``X(p) J̇_world`` with ``−ṗ × ω_c`` added to each column's linear
part. So ``J̇ q̇`` (:func:`frame_bias_acceleration`, from the recursion at ``q̈ = 0``, without ``J̇``) is the spatial
acceleration at ``q̈ = 0`` in ``"world"`` and ``"local"``, and the classical one in ``"local_world_aligned"``.

``M⁻¹`` comes from the tree-sparse factorisation ``M = Lᵀ D L`` (Featherstone, RBDA §6.5): ``L`` has the sparsity
of the tree (``L_kj ≠ 0`` only for ``j`` an ancestor of ``k``), so the factorisation costs ``O(n d²)`` (``d`` the
depth) and ``L⁻¹`` (same sparsity) ``O(n² d)``; ``M⁻¹ = L⁻¹ D⁻¹ L⁻ᵀ`` is then one product of the factors (done
dense: ``O(n³)`` multiply-adds, the zeros of the branches included). Never a dense inversion of ``M``. The
contact solves (:mod:`liescrew.algorithms.contacts`) do not form ``M⁻¹``: they solve with the factors
(:func:`ltdl_solve`). ``Λ = (J M⁻¹ Jᵀ)⁻¹`` is the unrolled ``L D Lᵀ`` inverse (:func:`spd_solve`) where that is
surely regular (:func:`regular`), else the eigen-decomposition's (:func:`psd_inverse`).

Everything up to those checks is straight-line in the values (no test on an entry), so the generated kernels of
the ``compiled`` and ``numba`` backends are traced from these very functions, once per robot and key
(:func:`link_kernel`, :func:`operational_kernel`; :mod:`liescrew.codegen.compiled`'s ``TASK_KINDS``), and
:func:`kernel_rows` runs them; the ``generic`` backend runs the functions on NumPy arrays.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from liescrew.algorithms import crba, rnea
from liescrew.algorithms.jacobian import FRAMES, link_frame
from liescrew.lie import se3, so3, soa
from liescrew.multibody import batch, checks, kinematics, space
from liescrew.multibody.batch import SingularConfiguration

Array = NDArray[np.float64]
KINDS = ("spatial", "classical")
# an eigenvalue of J M⁻¹ Jᵀ at or below this fraction of the largest is a direction the task cannot move
SINGULAR_RTOL = 1e-12
# an LᵀDL pivot D_k of M at or below this fraction of M_kk: a coordinate that moves no mass (check_pivots)
MASS_PIVOT_RTOL = 1e-12


def check_frame(frame: str) -> str:
    if frame not in FRAMES:
        import difflib

        near = difflib.get_close_matches(str(frame), FRAMES, n=1)
        raise ValueError(
            f"frame must be one of {', '.join(map(repr, FRAMES))}, got {frame!r}"
            + (f"; did you mean {near[0]!r}?" if near else "")
        )
    return frame


# ------------------------------------------------------------------------------------ the twist recursion
class Tree(NamedTuple):
    """The twist recursion at one batch, shared by every link asked about: body poses ``(R, p)`` (batch last,
    ``(n, 3, 3, B)``, ``(n, 3, B)``, :func:`liescrew.multibody.kinematics.world`) and
    the base's ``Hb`` (``None`` if fixed), the columns' world twists ``T`` ``(B, nv, 6)`` and their order ``anc``,
    the rates ``q̇`` ``(B, nv)``, ``Tv = T_c q̇_c`` and ``Td = Ṫ_c = ad_{V_c} T_c`` ``(B, nv, 6)``."""

    R: Array
    p: Array
    Hb: Array | None
    T: Array
    anc: Array
    qd: Array
    Tv: Array
    Td: Array
    links: dict  # at_link's answers, by link name


def tree(robot, q: Array, qd: Array) -> Tree:
    wk = kinematics.world(robot, np.ascontiguousarray(q.T), inertia=False)  # poses and joint twists, batch last
    S = np.moveaxis(wk.S, -1, 0)  # T_i = Ad_{H_i^0} s_i
    T, anc, Hb = kinematics.columns(robot, q, kinematics.Kinematics(None, S, None))
    Tv = T * qd[:, :, None]  # T_c q̇_c
    Vc = anc.T.astype(float) @ Tv  # V_c = Σ_{a ⪯ c} T_a q̇_a, the body c moves
    return Tree(wk.R, wk.p, Hb, T, anc, qd, Tv, se3.bracket(Vc, T), {})  # Ṫ_c = ad_{V_c} T_c


def at_link(robot, tr: Tree, link: str):
    """``(H, J_world, mask, V, bias)`` of ``link``: its pose ``(B, 4, 4)``, world Jacobian ``(B, 6, nv)``, which
    columns move it ``(nv,)``, its world twist ``V`` and ``V̇`` at ``q̈ = 0`` (``(B, 6)`` each)."""
    if link in tr.links:
        return tr.links[link]
    body, H_link_body = link_frame(robot, link)
    if body >= 0:
        H = se3.from_rp(np.moveaxis(tr.R[body], -1, 0), np.moveaxis(tr.p[body], -1, 0)) @ H_link_body
    elif tr.Hb is not None:  # welded to the free base
        H = tr.Hb @ H_link_body
    else:
        H = np.broadcast_to(H_link_body, (tr.T.shape[0], 4, 4)).copy()
    mask = kinematics.moving(robot, tr.anc, body).astype(float)
    V = np.tensordot(tr.Tv, mask, axes=([1], [0]))  # V = Σ_c T_c q̇_c
    bias = np.tensordot(tr.Td * tr.qd[:, :, None], mask, axes=([1], [0]))  # V̇|_{q̈=0} = Σ_c ad_{V_c} T_c q̇_c
    J = np.swapaxes(tr.T * mask[None, :, None], -1, -2)
    tr.links[link] = H, J, mask, V, bias
    return H, J, mask, V, bias


def express(H: Array, X: Array, frame: str) -> Array:
    """World-origin twists (or Jacobian columns) ``X`` ``(B, 6, ...)`` in ``frame`` at the pose ``H`` ``(B, 4, 4)``:
    ``Ad_{H⁻¹} X`` (local) or ``X(p) X`` (world axes at the link origin)."""
    if frame == "world":
        return X
    if frame == "local":
        A = se3.Ad(se3.inv(H))  # T^b = Ad_{H⁻¹} V
    else:
        A = np.broadcast_to(np.eye(6, dtype=H.dtype), H.shape[:1] + (6, 6)).copy()  # H's dtype: traceable
        A[:, 3:, :3] = -so3.hat(H[:, :3, 3])  # v + ω × p = v − p̃ ω
    return A @ X if X.ndim == 3 else (A @ X[:, :, None])[:, :, 0]


# the same quantities from one Tree (several links at one batch share the recursion)
def velocity_at(robot, tr: Tree, link: str, frame: str) -> Array:
    H, _, _, V, _ = at_link(robot, tr, link)
    return express(H, V, frame)


def jacobian_at(robot, tr: Tree, link: str, frame: str) -> Array:
    H, J, _, _, _ = at_link(robot, tr, link)
    return express(H, J, frame)


def acceleration_at(robot, tr: Tree, qdd: Array | None, link: str, frame: str, kind: str) -> Array:
    H, J, _, V, bias = at_link(robot, tr, link)
    A = bias if qdd is None else np.einsum("bxc,bc->bx", J, qdd) + bias  # V̇ = J q̈ + Σ ad_{V_c} T_c q̇_c
    A = np.array(express(H, A, frame))
    if kind == "classical":
        v = express(H, V, frame)
        A[:, 3:] += so3.cross(v[:, :3], v[:, 3:])  # + ω × v
    return A


def bias_at(robot, tr: Tree, link: str, frame: str) -> Array:
    H, _, _, V, bias = at_link(robot, tr, link)
    A = np.array(express(H, bias, frame))
    if frame == "local_world_aligned":
        A[:, 3:] += so3.cross(V[:, :3], express(H, V, frame)[:, 3:])  # d/dt ṗ adds ω × ṗ
    return A


def frame_velocity(robot, q: Array, qd: Array, link: str, frame: str = "world") -> Array:
    """``(B, 6)``: the link's twist ``J q̇`` in ``frame`` (module doc)."""
    return velocity_at(robot, tree(robot, q, qd), link, check_frame(frame))


def frame_acceleration(
    robot, q: Array, qd: Array, qdd: Array, link: str, frame: str = "world", kind: str = "spatial"
) -> Array:
    """``(B, 6)``: the link's spatial acceleration ``J q̈ + J̇_world q̇`` (expressed in ``frame``), or with
    ``kind="classical"`` the ordinary acceleration of the frame's origin point (``ω × v`` added)."""
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {', '.join(map(repr, KINDS))}, got {kind!r}")
    return acceleration_at(robot, tree(robot, q, qd), qdd, link, check_frame(frame), kind)


def jacobian_derivative(robot, q: Array, qd: Array, link: str, frame: str = "world") -> Array:
    """``(B, 6, nv)``: ``J̇``, the time derivative of the link's Jacobian in ``frame`` (module doc)."""
    check_frame(frame)
    tr = tree(robot, q, qd)
    H, J, mask, V, _ = at_link(robot, tr, link)
    dJ = np.swapaxes(tr.Td * mask[None, :, None], -1, -2)  # J̇_world: columns ad_{V_c} T_c
    if frame == "world":
        return dJ
    if frame == "local":
        Tb = express(H, V, "local")
        # d/dt (Ad_{H⁻¹} J) = Ad_{H⁻¹} J̇ − ad_{T^b} Ad_{H⁻¹} J
        return express(H, dJ, "local") - se3.ad(Tb) @ express(H, J, "local")
    pd = express(H, V, "local_world_aligned")[:, 3:]  # ṗ, the origin's velocity
    out = express(H, dJ, "local_world_aligned")
    # d/dt (−p̃ ω_c) = −ṗ × ω_c
    out[:, 3:] -= np.swapaxes(so3.cross(pd[:, None, :], np.swapaxes(J[:, :3], 1, 2)), 1, 2)
    return out


def frame_bias_acceleration(robot, q: Array, qd: Array, link: str, frame: str = "world") -> Array:
    """``(B, 6)``: ``J̇ q̇`` in ``frame`` from the recursion at ``q̈ = 0`` (without forming ``J̇``): the spatial
    acceleration at ``q̈ = 0`` in ``"world"`` / ``"local"``, the classical one in ``"local_world_aligned"``."""
    return bias_at(robot, tree(robot, q, qd), link, check_frame(frame))


# ------------------------------------------------------------------------------------ M⁻¹ and operational space
def coordinate_parents(robot) -> np.ndarray:
    """``(nv,)``: each velocity coordinate's parent in the tree of coordinates (``-1`` at the root): a floating
    base's six form a chain (each an ancestor of the next), the root joints hang from its last."""
    o = robot.nv - robot.dof
    par = [k - 1 for k in range(o)]
    par += [o + int(p) if p >= 0 else o - 1 for p in robot.parent]
    return np.asarray(par, dtype=np.int64)


def chain_parents(n: int) -> np.ndarray:
    """``(n,)``: the coordinates as a chain (each an ancestor of the next), for a dense ``M`` with no tree's
    sparsity (a mimic robot's ``Gᵀ M G``): :func:`ltdl` on it is the dense ``Lᵀ D L``."""
    return np.arange(-1, n - 1, dtype=np.int64)


def ltdl(robot, M: Array, lam: np.ndarray | None = None) -> tuple[Array, Array]:
    """``M = Lᵀ D L`` exploiting the tree's sparsity (RBDA Table 6.3): ``(L, D)``, ``L`` ``(B, nv, nv)`` unit lower
    triangular with ``L_kj ≠ 0`` only for ``j`` an ancestor of ``k``, ``D`` ``(B, nv)``. ``M`` ``(B, nv, nv)``;
    ``lam`` the coordinates' parents, default the robot's tree (:func:`coordinate_parents`; :func:`chain_parents`
    for a dense ``M``)."""
    lam = coordinate_parents(robot) if lam is None else lam
    H = M.copy()
    with np.errstate(divide="ignore", invalid="ignore"):  # a zero pivot is named by check_pivots
        for k in reversed(range(H.shape[-1])):
            i = lam[k]
            while i >= 0:
                a = H[:, k, i] / H[:, k, k]  # L_ki = H_ki / D_k
                j = i
                while j >= 0:  # H_ij −= L_ki H_kj over the ancestors j ⪯ i
                    H[:, i, j] -= a * H[:, k, j]
                    j = lam[j]
                H[:, k, i] = a
                i = lam[i]
    D = np.einsum("bkk->bk", H).copy()
    L = np.tril(H, -1)
    idx = np.arange(H.shape[-1])
    L[:, idx, idx] = 1.0
    return L, D


def mass_matrix(robot, q: Array) -> Array:
    """``(B, nv, nv)``: ``M(q)`` by CRBA (:func:`liescrew.algorithms.crba.crba`, armature included), the kernel
    ``Robot.mass_matrix`` runs, called directly so that it traces (``q`` ``(B, nq)``)."""
    return np.moveaxis(crba.crba(robot, np.ascontiguousarray(q.T)), -1, 0)


def bias_forces(robot, q: Array, qd: Array | None) -> tuple[Array, Array | None]:
    """``(N, C q̇ + N)`` ``(B, nv)`` each (the second ``None`` without ``qd``), by RNEA (armature included)."""
    qT = np.ascontiguousarray(q.T)
    N = rnea.gravity(robot, qT).T
    if qd is None:
        return N, None
    return N, rnea.rnea(robot, qT, np.ascontiguousarray(qd.T), np.zeros_like(qd.T)).T  # RNEA(q, q̇, 0) = C q̇ + N


def run(kernel: Callable[..., Array], lead: tuple[int, ...], flat: Sequence[Array], tail: tuple[int, ...], chunk: int):
    """:func:`liescrew.multibody.batch.run`, except that a :class:`SingularConfiguration` raised on a chunk names
    its configuration in the whole batch (``lead``): the rows' flat indices ride along as one more state."""
    rows = np.arange(flat[0].shape[0], dtype=float)[:, None]

    def indexed(at: Array, *xs: Array) -> Array:
        try:
            return kernel(*xs)
        except SingularConfiguration as e:
            raise e.moved(at[:, 0].astype(np.int64), lead) from None

    return batch.run(indexed, lead, [rows, *flat], tail, chunk=chunk)


def check_pivots(robot, D: Array, M_diag: Array, count: bool = False) -> None:
    """Raises :class:`SingularConfiguration` (a ``LinAlgError``) naming the configuration and the coordinate where
    an ``LᵀDL`` pivot ``D_k`` is not above ``MASS_PIVOT_RTOL · M_kk`` (``D``, ``M_diag`` ``(B, nv)``). The
    factorisation runs from the leaves (:func:`ltdl`), so the first pivot that fails is the deepest one; those of
    its ancestors follow from it (a zero pivot makes theirs NaN) and are not named: the one check of every
    factorisation of ``M``, :func:`liescrew.multibody.space.check_pivots` (on a chunk: :func:`run` names the
    configuration in the whole batch; ``count``: say how many others fail, where the arrays are the whole batch)."""
    space.check_pivots(robot, D, M_diag, "LᵀDL pivot", MASS_PIVOT_RTOL, count=count)


def ltdl_solve(robot, L: Array, D: Array, X: Array, lam: np.ndarray | None = None) -> Array:
    """``M⁻¹ X`` ``(B, nv, k)`` from the factors of :func:`ltdl` (``M = Lᵀ D L``, parents ``lam`` as there) by the
    tree-sparse back- and forward substitutions of RBDA §6.5, ``O(n d)`` per column: ``Lᵀ y = X`` from the leaves,
    ``z = D⁻¹ y``, then ``L x = z`` from the root. Straight-line (traceable)."""
    lam = coordinate_parents(robot) if lam is None else lam
    Y = np.array(X)
    for k in reversed(range(Y.shape[1])):  # Lᵀ y = x: y_k is final once its descendants are subtracted
        i = lam[k]
        while i >= 0:
            Y[:, i] -= L[:, k, i, None] * Y[:, k]  # x_i −= L_ki y_k
            i = lam[i]
    with np.errstate(divide="ignore", invalid="ignore"):  # a zero pivot is named by check_pivots
        Y = Y / D[:, :, None]  # z = D⁻¹ y
    for k in range(Y.shape[1]):  # L x = z: x_k = z_k − Σ_{j ≺ k} L_kj x_j
        j = lam[k]
        while j >= 0:
            Y[:, k] -= L[:, k, j, None] * Y[:, j]
            j = lam[j]
    return Y


def mass_solve(robot, M: Array, X: Array, lam: np.ndarray | None = None) -> tuple[Array, Array]:
    """``(M⁻¹ X (B, nv, k), D (B, nv))``: ``M x = X`` by :func:`ltdl` and :func:`ltdl_solve` (``M⁻¹`` never formed;
    parents ``lam`` as there), its pivots ``D`` checked by the caller (:func:`check_pivots`): the one solve with
    ``M``. Straight-line (traceable)."""
    lam = coordinate_parents(robot) if lam is None else lam
    L, D = ltdl(robot, M, lam)
    return ltdl_solve(robot, L, D, X, lam), D


def minv_factors(robot, M: Array, lam: np.ndarray | None = None) -> tuple[Array, Array]:
    """``(M⁻¹ (B, nv, nv), D (B, nv))``: ``M⁻¹ = L⁻¹ D⁻¹ L⁻ᵀ`` from :func:`ltdl` (parents ``lam`` as there) and its
    pivots (checked by the caller, :func:`check_pivots`): the one way ``M⁻¹`` is formed. Straight-line (traceable)."""
    lam = coordinate_parents(robot) if lam is None else lam
    L, D = ltdl(robot, M, lam)
    n = M.shape[-1]
    X = np.zeros_like(M)  # X = L⁻¹, same sparsity: X_k = e_k − Σ_{j ≺ k} L_kj X_j
    for k in range(n):
        X[:, k, k] = 1.0
        j = lam[k]
        while j >= 0:
            X[:, k] -= L[:, k, j, None] * X[:, j]
            j = lam[j]
    with np.errstate(divide="ignore", invalid="ignore"):  # a zero pivot is named by check_pivots
        Minv = np.einsum("bik,bk,bjk->bij", X, 1.0 / D, X)  # M⁻¹ = L⁻¹ D⁻¹ L⁻ᵀ
    return 0.5 * (Minv + np.swapaxes(Minv, -1, -2)), D


def inverse_mass_matrix(robot, q: Array) -> Array:
    """``(B, nv, nv)``: ``M⁻¹ = L⁻¹ D⁻¹ L⁻ᵀ`` from :func:`ltdl` (armature included, as in ``Robot.mass_matrix``).
    Raises ``LinAlgError`` naming the coordinate when a pivot ``D_k`` is not positive."""
    M = mass_matrix(robot, q)
    Minv, D = minv_factors(robot, M)
    check_pivots(robot, D, np.einsum("bkk->bk", M))
    return Minv


def as_links(links: str | Sequence[str]) -> list[str]:
    if isinstance(links, str):
        return [links]
    try:
        out = list(links)
    except TypeError:
        raise TypeError(f"links must be a link name or a sequence of link names, got {type(links).__name__}") from None
    if not out or not all(isinstance(x, str) for x in out):
        raise TypeError(f"links must be a link name or a non-empty sequence of link names, got {links!r}")
    return out


def task_jacobian(robot, tr: Tree, links: Sequence[str], frame: str) -> Array:
    """``(B, 6k, nv)``: the Jacobians of ``k`` links stacked, rows ``(ω, v)`` per link."""
    return np.concatenate([jacobian_at(robot, tr, link, frame) for link in links], axis=1)


def task_bias(robot, tr: Tree, links: Sequence[str], frame: str) -> Array:
    """``(B, 6k)``: ``J̇ q̇`` of the stacked task."""
    return np.concatenate([bias_at(robot, tr, link, frame) for link in links], axis=1)


def psd_inverse(G: Array, damping: float = 0.0, rtol: float | None = None, what: str = "J M⁻¹ Jᵀ") -> Array:
    """``(G + ε 1)⁻¹`` of symmetric PSD matrices ``(B, m, m)`` by eigen-decomposition ``G = U diag(w) Uᵀ``. With
    ``rtol``: the pseudo-inverse (eigenvalues at or below ``rtol·max`` dropped). With ``ε > 0``: the damped inverse
    ``U diag(1 / (max(w, 0) + ε)) Uᵀ``, for any ``ε`` however small (no eigenvalue is dropped: a direction the task
    cannot move gets ``1/ε``; ``w < 0`` is rounding of a PSD matrix). With neither, a singular ``G`` (an
    eigenvalue at or below ``SINGULAR_RTOL·max``) raises :class:`SingularConfiguration` naming the configuration
    (use ``damping``)."""
    w, U = np.linalg.eigh(0.5 * (G + np.swapaxes(G, -1, -2)))
    if damping > 0.0 and rtol is None:
        inv = 1.0 / (np.maximum(w, 0.0) + damping)
        return (U * inv[:, None, :]) @ np.swapaxes(U, 1, 2)
    top = np.max(np.abs(w), axis=-1, keepdims=True)
    small = w <= SINGULAR_RTOL * top if rtol is None else w <= rtol * top
    if rtol is None and small.any():
        b = int(np.argwhere(small.any(axis=-1))[0, 0])
        raise SingularConfiguration(
            f"{what} is singular at configuration {{at}} of the batch (smallest eigenvalue {w[b, 0]:.3g}, largest "
            f"{top[b, 0]:.3g}): the task's Jacobian has dependent rows there; pass damping=ε (> 0) for the damped "
            "inverse (J M⁻¹ Jᵀ + ε 1)⁻¹",
            b,
        )
    inv = np.where(small, 0.0, 1.0 / np.where(small, 1.0, w))
    return (U * inv[:, None, :]) @ np.swapaxes(U, 1, 2)


def spd_solve(G: Array, R: Array) -> tuple[Array, Array]:
    """``(X, d)``: ``G X = R`` for symmetric positive-definite ``G`` ``(B, m, m)``, ``R`` ``(B, m, k)``, by the
    unrolled ``L D Lᵀ`` of :func:`liescrew.lie.soa.solve_spd` (one factorisation for the ``k`` columns; no
    square root, no pivoting, no test on a value: straight-line, so traceable); ``d`` ``(B, m)`` its pivots,
    checked by the caller (:func:`regular`)."""
    Gt = np.moveaxis(G, 0, -1)  # (m, m, B)
    with np.errstate(divide="ignore", invalid="ignore"):  # a zero pivot: the caller decides (regular, checked)
        X, d = soa.solve_spd(Gt, np.moveaxis(R, 0, -1))  # the columns ride along: (m, k, B)
    return np.moveaxis(X, -1, 0), np.moveaxis(d, -1, 0)


def trace(A: Array) -> Array:
    """``(B,)``: the trace of ``(B, m, m)`` matrices (written out: traceable)."""
    return sum((A[:, i, i] for i in range(A.shape[-1])), 0.0)


def regular(d: Array, tr_G: Array, tr_inv: Array) -> Array:
    """``(B,)``: where the ``LDLᵀ`` inverse of :func:`spd_solve` is surely that of a regular ``G``: every pivot
    ``d_j > 0`` and ``tr G · tr G⁻¹ < 1 / SINGULAR_RTOL``. Since ``λ_max ≤ tr G`` and ``1/λ_min ≤ tr G⁻¹``, the
    condition number is then below ``1 / SINGULAR_RTOL``; the others (near singular, or merely ill-conditioned up
    to a factor ``m²``) are decided by the eigen-decomposition (:func:`psd_inverse`)."""
    with np.errstate(invalid="ignore", over="ignore"):
        return (d > 0).all(axis=-1) & (np.abs(tr_G * tr_inv) < 1.0 / SINGULAR_RTOL)


class TaskInputs(NamedTuple):
    """What the operational-space terms are made of, per configuration: the stacked task Jacobian ``J``
    ``(B, m, nv)``, ``M⁻¹`` ``(B, nv, nv)`` and the pivots ``D`` of its factorisation with ``diag M`` they are judged
    against ``(B, nv)``; for ``μ`` and ``p`` also ``N`` and ``h = C q̇ + N`` ``(B, nv)`` and ``J̇ q̇`` ``(B, m)``
    (``None`` where the term does not need them). A robot's own (:func:`task_inputs`) or a mimic robot's, in its
    coordinates (:mod:`liescrew.api.mimic`)."""

    J: Array
    Minv: Array
    D: Array
    Md: Array
    N: Array | None = None
    h: Array | None = None
    bias: Array | None = None

    def rows(self, bad: Array) -> "TaskInputs":
        """The configurations ``bad`` (a mask or indices) only."""
        return TaskInputs(*(None if x is None else x[bad] for x in self))


def task_inputs(robot, q: Array, qd: Array | None, links: Sequence[str], frame: str, what: str) -> TaskInputs:
    """:class:`TaskInputs` of a tree (fixed or floating base): ``M⁻¹`` from the tree-sparse ``M = Lᵀ D L``
    (:func:`minv_factors`), ``N`` and ``C q̇ + N`` by RNEA, ``J`` and ``J̇ q̇`` from one twist recursion."""
    tr = tree(robot, q, np.zeros((q.shape[0], robot.nv), dtype=q.dtype) if qd is None else qd)
    J = task_jacobian(robot, tr, links, frame)
    M = mass_matrix(robot, q)
    Minv, D = minv_factors(robot, M)
    if what in ("inertia", "inverse"):
        return TaskInputs(J, Minv, D, np.einsum("bkk->bk", M))
    N, h = bias_forces(robot, q, qd)
    return TaskInputs(
        J, Minv, D, np.einsum("bkk->bk", M), N, h, None if h is None else task_bias(robot, tr, links, frame)
    )


def operational_terms(x: TaskInputs, damping: float, what: str, eigen: bool = False) -> tuple[Array, ...]:
    """The operational-space term ``what`` of a stacked task (``"inertia"`` ``Λ`` ``(B, m, m)``, ``"inverse"``
    ``J̄`` ``(B, nv, m)``, ``"bias"`` ``μ`` ``(B, m)``, ``"gravity"`` ``p`` ``(B, m)``), from
    ``Λ = (J M⁻¹ Jᵀ + ε 1)⁻¹``, ``J̄ = M⁻¹ Jᵀ Λ``, ``μ = J̄ᵀ C q̇ − Λ J̇ q̇``, ``p = J̄ᵀ N`` (the task's equation
    ``Λ ẍ + μ + p = F`` with ``τ = Jᵀ F``), with what decides whether it holds: ``(term, D, diag M, d, tr G,
    tr Λ)``, ``D`` the pivots of ``M``'s factorisation and ``d`` those of ``G = J M⁻¹ Jᵀ + ε 1``
    (:func:`check_pivots`, :func:`regular`). ``Λ`` is the ``LDLᵀ`` inverse (:func:`spd_solve`; straight-line,
    so this function is also what the generated kernels are traced from), or with ``eigen`` the
    eigen-decomposition's (:func:`psd_inverse`, which raises for a singular ``G`` without damping)."""
    J, Minv = x.J, x.Minv
    G0 = J @ Minv @ np.swapaxes(J, 1, 2)
    G = G0 + damping * np.eye(J.shape[1])  # J M⁻¹ Jᵀ + ε 1
    if eigen:
        Lam, d = psd_inverse(G0, damping), np.ones(G.shape[:2])
    else:
        Lam, d = spd_solve(G, np.broadcast_to(np.eye(G.shape[-1]), G.shape))  # Λ = G⁻¹
    checks = (x.D, x.Md, d, trace(G), trace(Lam))
    if what == "inertia":
        return (Lam,) + checks
    Jbar = Minv @ np.swapaxes(J, 1, 2) @ Lam  # J̄ = M⁻¹ Jᵀ Λ
    if what == "inverse":
        return (Jbar,) + checks
    if what == "gravity":
        return (np.einsum("bnm,bn->bm", Jbar, x.N),) + checks  # p = J̄ᵀ N
    # μ = J̄ᵀ C q̇ − Λ J̇ q̇,  C q̇ = RNEA(q, q̇, 0) − N
    mu = np.einsum("bnm,bn->bm", Jbar, x.h - x.N) - np.einsum("bij,bj->bi", Lam, x.bias)
    return (mu,) + checks


def operational_rows(
    robot, q: Array, qd: Array | None, links: Sequence[str], frame: str, damping: float, what: str, eigen: bool = False
) -> tuple[Array, ...]:
    """:func:`operational_terms` of the robot's task (:func:`task_inputs`): the term and its checks."""
    return operational_terms(task_inputs(robot, q, qd, links, frame, what), damping, what, eigen)


def decided(out: tuple[Array, ...], again: Callable[[Array], Array], pivots: Callable[[Array, Array], None]) -> Array:
    """The term of :func:`operational_terms`' ``out``, checked: ``pivots(D, diag M)`` raises for a singular ``M``;
    where ``G`` is not surely regular (:func:`regular`), the term is ``again(bad)``, the eigen-decomposition's
    answer for those configurations (or its :class:`SingularConfiguration`, named among all of ``out``'s)."""
    term, D, Md, d, trG, trL = out
    pivots(D, Md)
    ok = regular(d, trG, trL)
    if not ok.all():
        bad = ~ok
        term = np.array(term)
        try:
            term[bad] = again(bad)
        except SingularConfiguration as e:  # named among the configurations given, not among the bad ones
            raise e.moved(np.flatnonzero(bad)) from None
    return term


def operational_space(
    robot,
    q: Array,
    qd: Array | None,
    links: Sequence[str],
    frame: str,
    damping: float,
    what: str,
    rows: Array | None = None,
) -> Array:
    """:func:`operational_rows`' term ``(B, ...)``, checked (:func:`decided`): ``LinAlgError`` for a singular
    ``M``; where ``G`` is not surely regular (:func:`regular`), the eigen-decomposition's answer (or its
    ``LinAlgError``). ``rows``: the flattened output ``(B, n_out)`` of a generated kernel of
    :func:`operational_rows`, else it runs here."""
    B, nv, m = q.shape[0], robot.nv, 6 * len(links)
    if rows is None:
        out = operational_rows(robot, q, qd, links, frame, damping, what)
    else:
        sizes = np.cumsum([rows.shape[1] - 2 * nv - m - 2, nv, nv, m, 1])  # term, D, diag M, d, tr G | tr Λ
        term, D, Md, d, trG, trL = np.split(rows, sizes, axis=1)
        out = (term.reshape((B,) + TAIL[what](nv, m)), D, Md, d, trG[:, 0], trL[:, 0])

    def again(bad: Array) -> Array:
        return operational_rows(
            robot, q[bad], None if qd is None else qd[bad], links, frame, damping, what, eigen=True
        )[0]

    return decided(out, again, lambda D, Md: check_pivots(robot, D, Md))


# the shape of one configuration's operational-space term, from (nv, m)
TAIL = {
    "inertia": lambda nv, m: (m, m),
    "inverse": lambda nv, m: (nv, m),
    "bias": lambda nv, m: (m,),
    "gravity": lambda nv, m: (m,),
}


# ------------------------------------------------------------------------------------ the generated kernels
# The functions above, batch last and flattened, ``(n_out, B)``, for liescrew.codegen.compiled to trace once per
# robot and per key (``spec``): the same code, on tracer scalars. ``kernel_rows`` runs the robot's kernel.
LINK_TERMS = ("velocity", "acceleration", "jacobian_derivative", "bias")


def link_kernel(robot, q: Array, qd: Array, qdd: Array | None = None, *, spec) -> Array:
    """The frame term ``spec = (term, link, frame, kind)`` (:data:`LINK_TERMS`) batch last, ``(n_out, B)``."""
    term, link, frame, kind = spec
    q, qd = q.T, qd.T
    if term == "velocity":
        out = frame_velocity(robot, q, qd, link, frame)
    elif term == "acceleration":
        out = frame_acceleration(robot, q, qd, qdd.T, link, frame, kind)
    elif term == "jacobian_derivative":
        out = jacobian_derivative(robot, q, qd, link, frame)
    else:
        out = frame_bias_acceleration(robot, q, qd, link, frame)
    return flat_rows(out).T


def flat_rows(out: Array) -> Array:
    """``(B, …)`` as ``(B, prod …)`` (not ``reshape(B, -1)``: an empty batch has ``B = 0``)."""
    return out.reshape(out.shape[0], math.prod(out.shape[1:]))


def flat_kernel(outs) -> Array:
    """The outputs ``(B, …)`` each of a task kernel, flattened and stacked batch last: ``(n_out, B)``."""
    return np.concatenate([flat_rows(o) for o in outs], axis=1).T


def operational_kernel(robot, q: Array, qd: Array | None = None, *, spec) -> Array:
    """:func:`operational_rows` of ``spec = (what, links, frame, damping)`` batch last, flattened: the term and
    its checks, ``(n_out, B)``."""
    what, links, frame, damping = spec
    out = operational_rows(robot, q.T, None if qd is None else qd.T, list(links), frame, damping, what)
    return flat_kernel(out)


# ------------------------------------------------------------------------------------ one configuration
# A task method's one-configuration shortcut (tried first by liescrew.api.policy): the generated kernel's single
# call (liescrew.codegen.compiled's ``{name}_single``) with the checks that decide whether its answer stands written
# into the same compiled function: where the inputs are an ordinary configuration and every check passes, that one
# call is the answer; anything else declines and takes the method's full path (its NaN rows, errors and robust
# solves). The checks are those of the full path, from these source lines (``checks_source`` of each kind).


def ldl_pivots_source(nv: int, at: int, o: str = "o", indent: str = "    ") -> list[str]:
    """Source lines that ``return False`` unless every pivot ``D_k = o[at + k]`` of ``M = Lᵀ D L`` is above
    ``MASS_PIVOT_RTOL · M_kk`` (``M_kk = o[at + nv + k]``): :func:`check_pivots` on one configuration's flat output."""
    return [
        f"{indent}for k in range({nv}):",
        f"{indent}    if not {o}[{at} + k] > {MASS_PIVOT_RTOL!r} * {o}[{at + nv} + k]:",
        f"{indent}        return False",
    ]


def link_checks_source(nv: int, spec: tuple, o: str = "o", indent: str = "    ") -> list[str]:
    """A frame term (:func:`link_kernel`) has nothing to check."""
    return []


def operational_checks_source(nv: int, spec: tuple, o: str = "o", indent: str = "    ") -> list[str]:
    """Source lines that ``return False`` unless :func:`operational_space` takes the flat output ``o`` of
    :func:`operational_kernel` (term, ``D``, diag ``M``, ``d``, tr ``G``, tr ``Λ``) as it is: ``M``'s pivots regular
    (:func:`check_pivots`) and ``G`` surely regular (:func:`regular`: every ``d_j > 0``, ``|tr G · tr Λ| <
    1 / SINGULAR_RTOL``)."""
    what, links, _, _ = spec
    m = 6 * len(links)
    at = math.prod(TAIL[what](nv, m))
    d, trg = at + 2 * nv, at + 2 * nv + m
    return ldl_pivots_source(nv, at, o, indent) + [
        f"{indent}for j in range({m}):",
        f"{indent}    if not {o}[{d} + j] > 0.0:",
        f"{indent}        return False",
        f"{indent}if not abs({o}[{trg}] * {o}[{trg + 1}]) < {1.0 / SINGULAR_RTOL!r}:",
        f"{indent}    return False",
    ]


class Shortcut(NamedTuple):
    """A task method's one-configuration shortcut for its non-state arguments: the generated kernel ``kind`` of key
    ``spec``, the tolerance ``rtol`` its checks read (a contact set's redundancy test; else unused), and ``unpack``,
    which makes the method's result from the kernel's flat output ``(n_out,)``."""

    kind: str
    spec: tuple
    rtol: float
    unpack: Callable[[Array], Any]


def shortcut(recipe: Callable[..., Shortcut | None]) -> Callable:
    """Decorator: the method has a one-configuration shortcut (:mod:`liescrew.api.policy` tries it first), made by
    ``recipe(robot, *args, **kwargs)`` from the method's arguments after its states — the same parameters, names and
    defaults (checked here, when the class is made) — checking them as the method does (raising what it raises):
    a :class:`Shortcut`, or ``None`` where these arguments have none."""
    P = inspect.Parameter

    def params(f: Callable, skip: int) -> list[tuple]:
        return [(p.name, p.default, p.kind) for p in list(inspect.signature(f).parameters.values())[skip:]]

    def mark(fn: Callable) -> Callable:
        from liescrew.multibody.space import STATES

        mine = [p for p in params(fn, 1) if p[0] not in STATES]
        if params(recipe, 1) != mine or any(p[2] is not P.POSITIONAL_OR_KEYWORD for p in mine):
            raise TypeError(f"the shortcut of {fn.__name__} must take its arguments after the states, {mine}")
        fn.__shortcut__ = recipe  # type: ignore[attr-defined]
        return fn

    return mark


def _same(o: Array) -> Array:
    return o


def unpacker(tail: tuple[int, ...], whole: bool = True) -> Callable[[Array], Array]:
    """The method's result of shape ``tail`` from a kernel's flat output: all of it (``whole``), else its first
    entries (the term before the checks' numbers)."""
    if whole and len(tail) == 1:
        return _same
    n = math.prod(tail)
    return (lambda o: o.reshape(tail)) if whole else (lambda o: o[:n].reshape(tail))


def link_spec(robot, term: str, link: str, frame: str, kind: str) -> tuple:
    """The key of :func:`link_kernel` for the frame term ``term``, once ``link`` and ``frame`` are checked."""
    check_frame(frame)
    link_frame(robot, link)
    return (term, link, frame, kind)


def check_kind(kind: str) -> str:
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {', '.join(map(repr, KINDS))}, got {kind!r}")
    return kind


def _velocity_single(robot, link: str, frame: str = "world") -> Shortcut:
    return Shortcut("link", link_spec(robot, "velocity", link, frame, "spatial"), 0.0, _same)


def _acceleration_single(robot, link: str, frame: str = "world", kind: str = "spatial") -> Shortcut:
    return Shortcut("link", link_spec(robot, "acceleration", link, frame, check_kind(kind)), 0.0, _same)


def _derivative_single(robot, link: str, frame: str = "world") -> Shortcut:
    spec = link_spec(robot, "jacobian_derivative", link, frame, "spatial")
    return Shortcut("link", spec, 0.0, unpacker((6, robot.nv)))


def _bias_single(robot, link: str, frame: str = "world") -> Shortcut:
    return Shortcut("link", link_spec(robot, "bias", link, frame, "spatial"), 0.0, _same)


def operational_spec(robot, what: str, links, frame: str, damping) -> tuple:
    """The key of :func:`operational_kernel` for the term ``what``, once its arguments are checked."""
    links = as_links(links)
    check_frame(frame)
    for link in links:
        link_frame(robot, link)
    return (what, tuple(links), frame, _damping(damping))


def _operational_single(what: str) -> Callable[..., Shortcut]:
    def recipe(robot, links, frame: str = "world", damping: float = 0.0) -> Shortcut:
        spec = operational_spec(robot, what, links, frame, damping)
        m = 6 * len(spec[1])
        return Shortcut("operational", spec, 0.0, unpacker(TAIL[what](robot.nv, m), whole=False))

    return recipe


def task_kernel(robot, kind: str, spec: tuple):
    """The robot's generated kernel ``kind`` (``"link"``, ``"operational"``, ``"constrained"``) of key ``spec``
    (a :class:`liescrew.codegen.compiled.Kernel`), or ``None``: the generic backend, or a program too large. The
    kernels live on the robot (``robot._compiled``, :mod:`liescrew.codegen.compiled`)."""
    comp = getattr(robot, "_compiled", None)
    if comp is None or getattr(robot, "backend", "generic") == "generic" or not hasattr(comp, "task"):
        return None
    return comp.task(robot, kind, spec)


def kernel_rows(robot, kind: str, spec: tuple, xs: Sequence[Array]) -> Array | None:
    """The robot's generated kernel ``kind`` (``"link"``, ``"operational"``, ``"constrained"``) of key ``spec`` on
    the flat states ``xs`` (``(B, ·)`` each): its output ``(B, n_out)``, or ``None`` where the robot has none (the
    generic backend, a program too large, a batch the NumPy functions run faster) and the caller runs the
    functions above (:func:`task_kernel`)."""
    k = task_kernel(robot, kind, spec)
    if k is None:
        return None
    B = xs[0].shape[0]
    with np.errstate(divide="ignore", invalid="ignore"):  # a zero pivot: named by the caller's checks
        if B == 1:
            return k.single(*(np.ascontiguousarray(x[0], dtype=float) for x in xs))[None]
        if not k.runs_batch(B):
            return None
        return k.batch(*(np.ascontiguousarray(x, dtype=float) for x in xs))


def _damping(damping) -> float:
    return checks.number(damping, "damping", nonnegative=True)


# ------------------------------------------------------------------------------------ the Robot methods
class TaskSpaceMethods:
    """The task-space and contact methods of :class:`liescrew.Robot` (leading batch axes; see the module docs of
    :mod:`liescrew.algorithms.taskspace` and :mod:`liescrew.algorithms.contacts`)."""

    def _task_chunk(self, kind: str | None = None, spec: tuple | None = None) -> int:
        """Configurations per chunk: 4096 where the robot has the generated kernel ``kind`` of key ``spec``
        (rows or numba loops, whose memory is the outputs'), else the NumPy functions' chunk, which bounds their
        ``(B, nv, nv)`` arrays."""
        if kind is not None and task_kernel(self, kind, spec) is not None:
            return 4096
        return max(64, batch.chunk_for(self.nv, matrix=True))

    def _over(
        self, f, tail: tuple[int, ...], kind: str | None = None, spec: tuple | None = None, **states: ArrayLike
    ) -> Array:
        """``f(*flat states (B, ·)) -> (B, *tail)`` over leading batch axes, in chunks of :meth:`_task_chunk`
        (``kind``, ``spec``: the generated kernel ``f`` runs where there is one). One configuration (the policy
        has made it an ordinary float array already) goes straight to ``f``, to the generated kernel's single
        call."""
        xs = list(states.values())
        if all(isinstance(x, np.ndarray) and x.ndim == 1 for x in xs):
            return f(*(np.asarray(x, dtype=float)[None] for x in xs))[0]
        lead, flat = self._states(**states)
        return run(f, lead, flat, tail, chunk=self._task_chunk(kind, spec))

    def _link_term(
        self, term: str, link: str, frame: str, kind: str, tail: tuple[int, ...], **states: ArrayLike
    ) -> Array:
        """The frame term ``term`` of :func:`link_kernel` over leading batch axes, after checking ``link`` and
        ``frame``: on the robot's generated kernel of ``(term, link, frame, kind)`` where it has one."""
        spec = link_spec(self, term, link, frame, kind)

        def f(*xs):
            rows = kernel_rows(self, "link", spec, xs)
            if rows is None:
                rows = link_kernel(self, *(x.T for x in xs), spec=spec).T
            return rows.reshape((xs[0].shape[0],) + tail)

        return self._over(f, tail, "link", spec, **states)

    @shortcut(_velocity_single)
    def frame_velocity(self, q: ArrayLike, qd: ArrayLike, link: str, frame: str = "world") -> Array:
        """The twist ``(ω, v)`` of any URDF link in ``frame``, ``(..., 6)``: ``J q̇`` (see :meth:`jacobian`)."""
        return self._link_term("velocity", link, frame, "spatial", (6,), q=q, qd=qd)

    @shortcut(_acceleration_single)
    def frame_acceleration(
        self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, link: str, frame: str = "world", kind: str = "spatial"
    ) -> Array:
        """The link's acceleration in ``frame``, ``(..., 6)``, ``(ω̇, ·)``: ``kind="spatial"`` the rate of the space
        twist expressed in ``frame`` (Pinocchio's ``getFrameAcceleration``), ``"classical"`` the ordinary
        acceleration of the frame's origin point, ``ω × v`` included (``getFrameClassicalAcceleration``)."""
        return self._link_term("acceleration", link, frame, check_kind(kind), (6,), q=q, qd=qd, qdd=qdd)

    @shortcut(_derivative_single)
    def jacobian_derivative(self, q: ArrayLike, qd: ArrayLike, link: str, frame: str = "world") -> Array:
        """``J̇``, the time derivative of :meth:`jacobian` in ``frame``, ``(..., 6, nv)``, from Lie brackets."""
        return self._link_term("jacobian_derivative", link, frame, "spatial", (6, self.nv), q=q, qd=qd)

    @shortcut(_bias_single)
    def frame_bias_acceleration(self, q: ArrayLike, qd: ArrayLike, link: str, frame: str = "world") -> Array:
        """``J̇ q̇`` in ``frame``, ``(..., 6)``, by the twist recursion at ``q̈ = 0`` (``J̇`` is never formed)."""
        return self._link_term("bias", link, frame, "spatial", (6,), q=q, qd=qd)

    def inverse_mass_matrix(self, q: ArrayLike) -> Array:
        """``M(q)⁻¹``, ``(..., nv, nv)``, from the tree-sparse factorisation ``M = Lᵀ D L`` (no dense inversion)."""
        lead, flat = self._states(q=q)
        return run(
            lambda q: inverse_mass_matrix(self, q),
            lead,
            flat,
            (self.nv, self.nv),
            chunk=max(64, batch.chunk_for(self.nv, matrix=True)),
        )

    def _operational(self, what, q, qd, links, frame, damping, tail):
        spec = operational_spec(self, what, links, frame, damping)
        links, damping = list(spec[1]), spec[3]
        tail = tail(6 * len(links))

        def f(q, qd=None):
            xs = [q] if qd is None else [q, qd]
            rows = kernel_rows(self, "operational", spec, xs)
            return operational_space(self, q, qd, links, frame, damping, what, rows=rows)

        if qd is None:
            return self._over(f, tail, "operational", spec, q=q)
        return self._over(f, tail, "operational", spec, q=q, qd=qd)

    @shortcut(_operational_single("inertia"))
    def operational_space_inertia(
        self, q: ArrayLike, links: str | Sequence[str], frame: str = "world", damping: float = 0.0
    ) -> Array:
        """``Λ = (J M⁻¹ Jᵀ)⁻¹``, ``(..., 6k, 6k)``, for one link or ``k`` links' Jacobians stacked (rows ``(ω, v)``
        per link, in ``frame``). Near a singular ``J`` (dependent rows: ``J M⁻¹ Jᵀ`` has an eigenvalue at or below
        ``SINGULAR_RTOL = 1e-12`` of its largest) it raises ``LinAlgError``; ``damping = ε > 0`` gives the damped
        ``(J M⁻¹ Jᵀ + ε 1)⁻¹`` instead (finite everywhere, off by ``O(ε)`` relative to the smallest eigenvalue)."""
        return self._operational("inertia", q, None, links, frame, damping, lambda m: (m, m))

    @shortcut(_operational_single("inverse"))
    def dynamically_consistent_inverse(
        self, q: ArrayLike, links: str | Sequence[str], frame: str = "world", damping: float = 0.0
    ) -> Array:
        """``J̄ = M⁻¹ Jᵀ Λ``, ``(..., nv, 6k)`` (``damping`` as :meth:`operational_space_inertia`)."""
        return self._operational("inverse", q, None, links, frame, damping, lambda m: (self.nv, m))

    @shortcut(_operational_single("bias"))
    def operational_space_bias(
        self, q: ArrayLike, qd: ArrayLike, links: str | Sequence[str], frame: str = "world", damping: float = 0.0
    ) -> Array:
        """``μ = J̄ᵀ C q̇ − Λ J̇ q̇``, ``(..., 6k)``: the task's velocity-product force in ``Λ ẍ + μ + p = F``."""
        return self._operational("bias", q, qd, links, frame, damping, lambda m: (m,))

    @shortcut(_operational_single("gravity"))
    def operational_space_gravity(
        self, q: ArrayLike, links: str | Sequence[str], frame: str = "world", damping: float = 0.0
    ) -> Array:
        """``p = J̄ᵀ N``, ``(..., 6k)``: the task's gravity force in ``Λ ẍ + μ + p = F``."""
        return self._operational("gravity", q, None, links, frame, damping, lambda m: (m,))
