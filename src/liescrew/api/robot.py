"""The robot: an immutable model built once from a URDF, and the terms of its equation of motion
``M(q) q̈ + C(q, q̇) q̇ + N(q) = τ``.

Every method takes leading batch axes: ``q`` of shape ``(..., n)`` gives ``M`` of shape ``(..., n, n)``.
``q`` has one coordinate per moving joint, in the order of :attr:`Robot.joint_names` (depth-first over
the URDF tree, as Pinocchio orders them); a continuous joint's coordinate is its angle.

A floating robot (``Robot.from_urdf(path, floating=True)``, see :mod:`liescrew.multibody.floating`) has ``q`` of size
``nq = 7 + n`` — base position, base quaternion ``(w, x, y, z)``, joints — and velocities, accelerations and
generalized forces of size ``nv = 6 + n`` — the base's body twist ``(ω, v)`` (its wrench ``(m, f)``) first.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, ClassVar, Literal, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from liescrew.algorithms import jacobian as _jacobian
from liescrew.algorithms.contacts import ContactMethods
from liescrew.algorithms.taskspace import TaskSpaceMethods
from liescrew.api import _build, _kernels, _lagrangian, _parameters, _parts, _solve
from liescrew.api.policy import governed
from liescrew.codegen import compiled as _compiled
from liescrew.multibody import batch, checks, kinematics
from liescrew.multibody.checks import per_joint as _per_joint
from liescrew.multibody.checks import vector as _finite_vector
from liescrew.multibody.space import PIVOT_RTOL, FixedSpace, FloatingSpace  # noqa: F401 (PIVOT_RTOL: liescrew.api.robot's name for it)
from liescrew.multibody.space import check_pivots as _check_pivots

if TYPE_CHECKING:
    from liescrew.codegen.compiled import Kernel

Array = NDArray[np.float64]
Method = Literal["recursive", "lagrange"]

# where each job of the Robot is done (this module is the list of its methods, each handing its states to the
# state policy, liescrew.api.policy, and to a kernel):
#   _build        construction from a parsed URDF, the derived fields, pickling's arguments
#   _kernels      the recursive kernels on every backend, the one-configuration shortcut, batching
#   _lagrangian   the method="lagrange" path (eq. 6.9) and forward dynamics by M = Lᵀ D L
#   _solve        forward dynamics' derivatives (M⁻¹ ∂τ/∂x)
#   _parts        friction, external wrenches, torque_other, and their derivatives
#   _parameters   the inertial parameters, the copies with other ones, the regressor


@governed
@dataclass(frozen=True, eq=False)
class Robot(TaskSpaceMethods, ContactMethods):
    """A kinematic tree of 1-DoF joints (revolute, continuous, prismatic), fixed to the world at its root link,
    or, with ``floating=True``, hanging from a free root body (``base_inertia``, see :mod:`liescrew.multibody.floating`).

    Arrays (read-only), ``n = dof``:
        parent ``(n,)``: parent joint of each joint, ``-1`` for the fixed base;
        screw ``(n, 6)``: unit screw ``s_i = (ω, v)`` of each joint in its own frame;
        origin ``(n, 4, 4)``: ``H_i^{λ(i)}(0)``, joint frame seen from the parent body's frame;
        inertia ``(n, 6, 6)``: each body's inertia in its own frame (fixed children merged);
        gravity ``(3,)``: the gravity vector ``g⃗``.
    """

    name: str
    joint_names: tuple[str, ...]
    joint_types: tuple[str, ...]
    body_names: tuple[str, ...]
    parent: np.ndarray
    screw: np.ndarray
    origin: np.ndarray
    inertia: np.ndarray
    gravity: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    velocity_limit: np.ndarray
    effort_limit: np.ndarray
    damping: np.ndarray
    friction: np.ndarray
    root: str = "base"
    urdf_path: str | None = None
    mimic_joints: tuple[str, ...] = ()
    frames: dict = field(default_factory=dict, repr=False)
    link_inertias: dict = field(default_factory=dict, repr=False)
    urdf_joints: tuple = field(default=(), repr=False)  # every URDF joint, fixed ones too (see `liescrew info`)
    backend: str = ""  # "generic", "compiled" or "numba" ("" = compiled.default_backend())
    floating: bool = False  # the root link is a free body (q: 7 + n, v: 6 + n), see liescrew.multibody.floating
    base_inertia: np.ndarray | None = field(default=None, repr=False)  # (6, 6) the free base's, in its frame
    base_joint: str | None = None  # the URDF's own root `floating` joint, when it had one
    armature: np.ndarray | None = field(default=None, repr=False)  # (n,) rotor inertia on M's diagonal, 0 if None
    # derived topology
    ancestor: np.ndarray = field(init=False, repr=False)  # (n, n) bool, ancestor[j, i] = j ⪯ i
    ancestors: tuple = field(init=False, repr=False)  # ancestors[i] = indices j ⪯ i (root first)
    deeper: np.ndarray = field(init=False, repr=False)  # (n, n) the deeper of (a, b), -1 off a branch
    constants: object = field(init=False, repr=False)  # kinematics.JointConstants, what q does not change
    space: FixedSpace = field(init=False, repr=False)  # the coordinates: sizes, names, neutral, integrate, checks
    _compiled: _compiled.Compiled = field(init=False, repr=False)  # generated kernels, built lazily
    _has_armature: bool = field(init=False, repr=False)  # any(armature), for the paths that add it themselves

    def __post_init__(self) -> None:
        _build.derive(self)

    def __reduce__(self):
        """Pickles as the constructor's arguments (read-only mappings as plain ones); the derived arrays and the
        generated kernels are rebuilt on the other side (the kernels from the cache), e.g. on Dask workers."""
        return (_rebuild, (type(self), _build.arguments(self)))

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_urdf(
        cls,
        path: str | os.PathLike,
        gravity: ArrayLike = (0.0, 0.0, -9.81),
        *,
        strict: bool = False,
        mimic: bool = False,
        floating: bool = False,
        backend: str = "",
    ) -> "Robot":
        """Loads a URDF (meshes are never read; a ``.xacro`` file is expanded if the ``xacro`` package is installed).

        Raises ``FileNotFoundError`` or :class:`liescrew.URDFError`. A physically impossible inertia gives a
        :class:`liescrew.URDFWarning` naming the link and its numbers (the values are used as written);
        ``strict=True`` raises :class:`liescrew.URDFError` instead. ``mimic=True``: a joint with ``<mimic>``
        follows its joint (``q_j = multiplier · q_i + offset``) and ``q`` holds the independent coordinates only
        (a :class:`liescrew.api.mimic.MimicRobot`, same methods); by default every joint is independent, as Pinocchio.

        ``floating=True``: the URDF's root link (with what is welded to it) becomes a free body, the robot's
        base; a root ``floating`` joint from a ``world`` link is that free base (the joint and ``world`` are
        dropped, :attr:`base_joint` keeps its name). See :mod:`liescrew.multibody.floating` for the coordinates.

        ``backend``: ``"generic"`` (the kernels on NumPy arrays), ``"compiled"`` (straight-line code generated for
        this robot, on Python floats or NumPy rows) or ``"numba"`` (the same code compiled); default
        ``$LIESCREW_BACKEND``, else ``"numba"`` where numba is installed, else ``"compiled"``.
        """
        from liescrew.multibody import urdf

        _build.refuse_mimic_floating(mimic, floating)
        return _build.from_parsed(
            cls, urdf.load(path, strict=strict, floating=floating), gravity, floating, backend, mimic
        )

    @classmethod
    def from_urdf_string(
        cls,
        xml: str | bytes,
        name: str | None = None,
        gravity: ArrayLike = (0.0, 0.0, -9.81),
        *,
        strict: bool = False,
        mimic: bool = False,
        floating: bool = False,
        backend: str = "",
    ) -> "Robot":
        """:meth:`from_urdf` for URDF text; ``name`` overrides the ``<robot name>`` (``urdf_path`` is ``None``)."""
        from liescrew.multibody import urdf

        _build.refuse_mimic_floating(mimic, floating)
        return _build.from_parsed(
            cls, urdf.load_string(xml, name=name, strict=strict, floating=floating), gravity, floating, backend, mimic
        )

    # how a tree with <mimic> joints becomes a robot in its independent coordinates: MimicRobot.of, which
    # liescrew.api.mimic registers here (it builds on Robot, so Robot does not import it; see _build.mimicking)
    _mimic_robot: ClassVar[Callable[["Robot"], object] | None] = None

    def with_backend(self, backend: str) -> "Robot":
        """The same robot on another backend (``"generic"``, ``"compiled"``, ``"numba"``)."""
        return replace(self, backend=_compiled.check_backend(backend))

    def backend_status(self) -> dict:
        """Which tier serves each term now and what is being built, as a plain dict: ``backend``; ``terms``
        ``{"M", "C", "N", "ID", "FD", "dID": "numba" | "compiled" | "generic" | "unused"}``; ``building`` (the
        terms made in the background now); ``cache`` (this robot's folder), ``cache_writable``; ``cached``
        ``{term: "numba" | "compiled" | "failed" | "none"}`` (what the folder holds); ``failed`` ``{term: why}``
        (a numba build that failed, not tried again); ``build_running`` (a detached numba build holds the
        folder now). See :func:`liescrew.codegen.compiled.backend_status` and ``liescrew cache``."""
        return _compiled.backend_status(self)

    def functions(self, backend: str = "jax"):
        """Pure functions of this robot's dynamics, for composition in a user's program (``backend="jax"``:
        :func:`liescrew.codegen.jax.functions` — ``mass_matrix(q)``, ``inverse_dynamics(q, qd, qdd)``, … under
        ``jax.jit``, ``vmap``, ``grad`` and ``lax.scan``). They do no checks: the state policy is the methods'."""
        if backend != "jax":
            raise ValueError(f"backend must be 'jax' (the one backend with pure functions), got {backend!r}")
        from liescrew.codegen import jax as _jax

        return _jax.functions(self)

    def with_gravity(self, gravity: ArrayLike) -> "Robot":
        """The same robot under another gravity vector ``(3,)`` (finite)."""
        return replace(self, gravity=_finite_vector(gravity, (3,), "gravity"))

    def with_friction(
        self,
        damping: Mapping[str, float] | Sequence[float] | None = None,
        friction: Mapping[str, float] | Sequence[float] | None = None,
    ) -> "Robot":
        """The same robot with other viscous (``damping``, N·m·s/rad) or Coulomb (``friction``, N·m) coefficients:
        a ``{joint name: value}`` mapping (the other joints keep theirs) or one value per joint."""
        b, f_c = _parts.friction_coefficients(self, damping, friction)
        return replace(self, damping=b, friction=f_c)

    def with_armature(self, armature: Mapping[str, float] | Sequence[float]) -> "Robot":
        """The same robot with rotor inertias (armature, kg·m² or kg for a prismatic joint) added to the diagonal of
        ``M``: a ``{joint name: value}`` mapping (the other joints keep theirs) or one value per joint, each ≥ 0.
        Part of the kernels themselves (Pinocchio's ``model.armature``): CRBA's diagonal, RNEA's
        ``+ armature · q̈``, ABA's pivots ``D_i = S_iᵀ IA_i S_i + armature_i`` (so :meth:`forward_dynamics` stays
        ABA, with its one-configuration shortcut, on every backend); ``C`` and ``N`` do not change."""
        current = cast(np.ndarray, self.armature)  # an array once constructed (zeros for None)
        return replace(self, armature=_per_joint(self, current, armature, "armature", nonnegative=True))

    @property
    def _armature_v(self) -> Array:
        """The armature over the velocity coordinates ``(nv,)`` (none on a free base)."""
        arm = cast(Array, self.armature)  # an array once constructed
        return np.concatenate([np.zeros(6), arm]) if self.floating else arm

    @property
    def has_armature(self) -> bool:
        """Whether any joint has a non-zero armature (see :meth:`with_armature`)."""
        return self._has_armature

    @property
    def has_prismatic(self) -> bool:
        """Whether any joint is prismatic (the kernels skip the prismatic terms otherwise)."""
        return "prismatic" in self.joint_types

    @property
    def dof(self) -> int:
        """Number of moving joints ``n`` (the independent ones of a mimic robot)."""
        return self.space.dof

    @property
    def nq(self) -> int:
        """Size of ``q``: ``n``, or ``7 + n`` for a floating robot."""
        return self.space.nq

    @property
    def nv(self) -> int:
        """Size of ``q̇``, ``q̈`` and ``τ``: ``n``, or ``6 + n`` for a floating robot."""
        return self.space.nv

    @property
    def configuration_names(self) -> tuple[str, ...]:
        """Labels of ``q``'s ``nq`` entries (a floating base's ``base.x`` … ``base.qz`` first, then the joints)."""
        return self.space.configuration_names

    @property
    def velocity_names(self) -> tuple[str, ...]:
        """Labels of the ``nv`` entries of ``q̇``, ``q̈``, ``τ`` (a floating base's ``base.ωx`` … first)."""
        return self.space.velocity_names

    def coordinate_name(self, k: int) -> str:
        """What velocity coordinate ``k`` is, for messages: ``"joint 'name'"`` or ``"the floating base (ω_x)"``."""
        return self.space.coordinate_name(k)

    # ------------------------------------------------------------------ the configuration group (liescrew.multibody.space)
    def neutral(self) -> Array:
        """``(nq,)``: joints at 0 and, for a floating robot, the base at the origin, unrotated ``(1, 0, 0, 0)``."""
        return self.space.neutral()

    def random_configuration(
        self, rng: np.random.Generator | int | None = None, shape: tuple[int, ...] = (), position_range: float = 1.0
    ) -> Array:
        """``shape + (nq,)`` random configurations: joints uniform within finite limits (else ±π); a floating
        base uniform in ``[−position_range, position_range]³`` with a uniformly random orientation."""
        return self.space.random_configuration(rng, shape, position_range)

    def integrate(self, q: ArrayLike, v: ArrayLike, dt: ArrayLike = 1.0) -> Array:
        """``q ⊕ v dt``, ``(..., nq), (..., nv) -> (..., nq)``: joints ``q + q̇ dt``; a floating base moves on SE(3),
        ``H_b exp(T̂_b dt)`` (quaternions are never added)."""
        q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
        lead = np.broadcast_shapes(q.shape[:-1], v.shape[:-1])
        dt = checks.broadcast(dt, lead, "dt", "the leading axes of q and v")
        if not np.all(np.isfinite(dt)):
            raise ValueError(f"dt must be finite, got {dt.tolist()}")
        return self.space.integrate(
            np.broadcast_to(q, lead + q.shape[-1:]), np.broadcast_to(v, lead + v.shape[-1:]), dt
        )

    def difference(self, q0: ArrayLike, q1: ArrayLike) -> Array:
        """``v`` with ``integrate(q0, v, 1) = q1``, ``(..., nq), (..., nq) -> (..., nv)``: the base's
        ``log(H_0⁻¹ H_1)`` (rotation angle ≤ π), the joints' ``q1 − q0``."""
        q0, q1 = np.asarray(q0, dtype=float), np.asarray(q1, dtype=float)
        lead = np.broadcast_shapes(q0.shape[:-1], q1.shape[:-1])
        return self.space.difference(
            np.broadcast_to(q0, lead + q0.shape[-1:]), np.broadcast_to(q1, lead + q1.shape[-1:])
        )

    @property
    def total_mass(self) -> float:
        """Mass of the moving bodies (what is welded to a fixed base is not counted; a free base is)."""
        base = float(cast(np.ndarray, self.base_inertia)[5, 5]) if self.floating else 0.0  # (6, 6) when floating
        return float(self.inertia[:, 5, 5].sum()) + base

    def __repr__(self) -> str:
        base = ", floating=True" if self.floating else ""
        return f"Robot({self.name!r}, dof={self.dof}{base}, joints={list(self.joint_names)})"

    # ------------------------------------------------------------------ the terms of the equation of motion
    def _states(self, **arrays: ArrayLike):
        """Checks and flattens states by name (:data:`liescrew.multibody.space.STATES`: ``q``-like of size ``nq``, the rest of
        size ``nv``) to ``(B, size)``; a floating robot's base quaternions must have norm 1."""
        sizes = {name: self.space.size(name) for name in arrays}
        lead, flat = batch.as_states(sizes, describe=lambda name, size: self.space.describe(name), **arrays)
        for name, x in zip(arrays, flat):
            self.space.check(name, x)
        return lead, flat

    def _describe(self, name: str, size: int) -> str:
        return self.space.describe(name)

    def mass_matrix(self, q: ArrayLike, method: Method = "recursive") -> Array:
        """``M(q)``, ``(..., n) -> (..., n, n)``: CRBA, or eq. 6.9 with ``method="lagrange"``; a joint's armature
        (:meth:`with_armature`) is on its diagonal."""
        if _kernels.recursive(method):
            return _kernels.run(self, "crba", (self.nv, self.nv), True, q=q)  # the armature is CRBA's own
        return _lagrangian.mass_matrix(self, q)

    def christoffel_symbols(self, q: ArrayLike) -> Array:
        """``Γ_ijk = ½(∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i)``, ``(..., n) -> (..., n, n, n)``."""
        return _lagrangian.christoffel_symbols(self, q)

    def mass_matrix_derivative(self, q: ArrayLike) -> Array:
        """``dM[..., a, b, k] = ∂M_ab/∂q_k`` from Lie brackets, ``(..., n) -> (..., n, n, n)``."""
        return _lagrangian.mass_matrix_derivative(self, q)

    def coriolis_matrix(self, q: ArrayLike, qd: ArrayLike, method: Method = "recursive") -> Array:
        """``C(q, q̇)`` with ``C_ij = Σ_k Γ_ijk q̇_k`` (so ``Ṁ − 2C`` is skew), ``(..., n) -> (..., n, n)``."""
        if _kernels.recursive(method):
            return _kernels.run(self, "coriolis", (self.nv, self.nv), True, q=q, qd=qd)
        return _lagrangian.coriolis_matrix(self, q, qd)

    def gravity_vector(self, q: ArrayLike, method: Method = "recursive") -> Array:
        """``N(q) = ∂P/∂q``, ``(..., n) -> (..., n)``: RNEA at rest, or the analytic gradient of ``P``."""
        if _kernels.recursive(method):
            return _kernels.run(self, "gravity", (self.nv,), False, q=q)
        return _lagrangian.gravity_vector(self, q)

    def kinetic_energy(self, q: ArrayLike, qd: ArrayLike, method: Method = "recursive") -> Array:
        """``K = ½ q̇ᵀ M(q) q̇``, ``(..., n) -> (...)``."""
        M = self.mass_matrix(q, method=method)
        qd = np.asarray(qd, dtype=float)
        return 0.5 * np.einsum("...i,...ij,...j->...", qd, M, qd)

    def potential_energy(self, q: ArrayLike) -> Array:
        """``P(q) = −Σ_i m_i g⃗ · p_{c_i}^0(q)`` (the fixed base's constant share left out), ``(..., n) -> (...)``."""
        return _kernels.batched(self, lambda q: kinematics.potential(self, q.T), (), q=q)

    # ------------------------------------------------------------------ Jacobians and the parts of τ
    def link_pose(self, q: ArrayLike, link: str) -> Array:
        """``H_link^0(q)`` of any URDF link, ``(..., n) -> (..., 4, 4)``."""
        return _kernels.batched(self, lambda q: _jacobian.link_pose(self, q, link), (4, 4), q=q)

    def jacobian(self, q: ArrayLike, link: str, frame: str = "world") -> Array:
        """The geometric Jacobian of any URDF link, ``(..., n) -> (..., 6, n)``, rows ``(ω, v)``:

        - ``frame="world"``: space twist (eq. 6.8), ``v`` is the velocity of the body point at the world origin;
        - ``"local"``: body twist in the link's frame;
        - ``"local_world_aligned"``: ``ω`` and the velocity of the link's origin, in world axes.
        """
        return _kernels.batched(self, lambda q: _jacobian.jacobian(self, q, link, frame), (6, self.nv), q=q)

    # ------------------------------------------------------------------ momentum and the centre of mass
    def center_of_mass(self, q: ArrayLike) -> Array:
        """The moving bodies' centre of mass (a free base included), world coordinates, ``(..., nq) -> (..., 3)``."""
        from liescrew.algorithms import centroidal

        return _kernels.batched(self, lambda q: centroidal.center_of_mass(self, q), (3,), 256, q=q)

    def com_jacobian(self, q: ArrayLike) -> Array:
        """``J_c`` with ``ċ = J_c q̇``, ``(..., nq) -> (..., 3, nv)``."""
        from liescrew.algorithms import centroidal

        return _kernels.batched(self, lambda q: centroidal.com_jacobian(self, q), (3, self.nv), 256, q=q)

    def spatial_momentum(self, q: ArrayLike, qd: ArrayLike) -> Array:
        """``h_0 = Σ_i I_i^0 V_i``, the robot's momentum about the world origin in world coordinates, moment first
        ``(..., 6)``; conserved in free flight without gravity (section 6.1's ``Ṗ = ad_Tᵀ P`` for the whole robot)."""
        from liescrew.algorithms import centroidal

        kernel = lambda q, v: np.einsum("bij,bj->bi", centroidal.momentum_matrix(self, q), v)  # noqa: E731
        return _kernels.batched(self, kernel, (6,), 256, q=q, qd=qd)

    def centroidal_momentum_matrix(self, q: ArrayLike) -> Array:
        """``A_G``, ``(..., nq) -> (..., 6, nv)``: ``h_G = A_G q̇`` with rows (angular momentum about the centre of
        mass, linear momentum), world axes (Pinocchio's ``ccrba`` with its two row blocks swapped)."""
        from liescrew.algorithms import centroidal

        kernel = lambda q: centroidal.centroidal_momentum_matrix(self, q)  # noqa: E731
        return _kernels.batched(self, kernel, (6, self.nv), 256, q=q)

    def centroidal_momentum_bias(self, q: ArrayLike, qd: ArrayLike) -> Array:
        """``Ȧ_G q̇``, ``(..., 6)``: ``ḣ_G = A_G q̈ + Ȧ_G q̇``."""
        from liescrew.algorithms import centroidal

        kernel = lambda q, v: centroidal.centroidal_momentum_bias(self, q, v)  # noqa: E731
        return _kernels.batched(self, kernel, (6,), 256, q=q, qd=qd)

    # ------------------------------------------------------------------ the parts of τ and the dynamics
    def friction_torque(self, qd: ArrayLike, smoothing: float | None = None) -> Array:
        """``τ_f = −b q̇ − f_c sign(q̇)`` from the URDF's ``<dynamics damping friction>`` (see :meth:`with_friction`);
        with ``smoothing = ε``, the Coulomb part is ``−f_c tanh(q̇/ε)`` (smooth, for integrators)."""
        return _parts.friction_torque(self, qd, smoothing)

    def external_torque(
        self,
        q: ArrayLike,
        qd: ArrayLike,
        t: float = 0.0,
        *,
        wrenches: Mapping[str, ArrayLike] | None = None,
        wrench_frame: str = "local",
        friction: bool = False,
        friction_smoothing: float | None = None,
        torque_other: Callable | None = None,
    ) -> Array:
        """``τ_f + τ_i + τ_o``, ``(..., n)``: friction (if asked), the generalised force ``Σ J_linkᵀ W_link`` of
        external wrenches (``{link: W}``, ``W = (m, f)`` of shape ``(..., 6)`` in ``wrench_frame``, see
        :meth:`jacobian`), and ``torque_other(t, q, qd)``."""
        return _parts.external_torque(
            self, q, qd, t, wrenches, wrench_frame, friction, friction_smoothing, torque_other
        )

    def inverse_dynamics(
        self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, method: Method = "recursive", **parts
    ) -> Array:
        """The actuation ``τ_q`` that gives ``q̈``: ``M q̈ + C q̇ + N − (τ_f + τ_i + τ_o)``, ``(..., n) -> (..., n)``,
        by RNEA or the Lagrangian terms. Keyword ``parts`` as :meth:`external_torque` (``wrenches``,
        ``wrench_frame``, ``friction``, ``friction_smoothing``, ``torque_other``, ``t``); without them, τ."""
        if _kernels.recursive(method):
            tau = _kernels.run(self, "rnea", (self.nv,), False, q=q, qd=qd, qdd=qdd)  # the armature is RNEA's own
        else:
            tau = _lagrangian.inverse_dynamics(self, q, qd, qdd)
        return tau - self.external_torque(q, qd, **parts) if parts else tau

    def forward_dynamics(
        self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike, method: Method = "recursive", **parts
    ) -> Array:
        """``q̈ = M⁻¹(τ_q + τ_f + τ_i + τ_o − C q̇ − N)``, ``(..., n) -> (..., n)``: ABA, or an ``Lᵀ D L`` solve of the
        Lagrangian terms. ``tau`` is the actuation; keyword ``parts`` as :meth:`external_torque` add the rest.

        Raises ``numpy.linalg.LinAlgError`` naming the joint and the configuration's batch index when ``M`` is
        singular there: a pivot (ABA's ``D_i = S_iᵀ IA_i S_i``, or ``M = Lᵀ D L``'s) at or below ``PIVOT_RTOL`` of its
        own scale (``trace IA_i``, or ``M_jj``), so the decision does not depend on the robot's units or size.
        """
        if parts:
            tau = np.asarray(tau, dtype=float) + self.external_torque(q, qd, **parts)
        if not _kernels.recursive(method):
            return _lagrangian.forward_dynamics(self, q, qd, tau)
        out = _kernels.run(self, "aba", (3, self.nv), False, q=q, qd=qd, tau=tau)  # (q̈, D, scale); armature in D
        _check_pivots(self, out[..., 1, :], out[..., 2, :], "articulated inertia")
        return out[..., 0, :]

    # ------------------------------------------------------------------ the recursive kernels, on every backend
    def _kernel(self, name: str) -> Kernel | None:
        """The generated kernel for this robot's backend, or ``None`` for the generic path (also where the robot
        is too large to generate: :data:`liescrew.codegen.compiled.FALLBACK`)."""
        return _compiled.kernel(self, name)

    def _fast(self, name: str) -> Callable:
        """The one-configuration shortcut of kernel ``name`` (:attr:`liescrew.codegen.compiled.Kernel.fast`: the generated
        code straight on one finite float64 configuration), or one that always declines: the generic backend, a
        robot too large to generate."""
        return _kernels.fast(self, name)

    # ------------------------------------------------------------------ inertial parameters and the regressor
    def inertial_parameters(self, friction: bool = False) -> Array:
        """``π``, ``(10 b + a,)``: ten numbers per body ``(m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz)``
        (Pinocchio's order), the rotational inertia about the body frame's origin in body axes; the bodies are a
        floating robot's free base first (:attr:`root` with every link welded to it), then each moving joint's
        child link with every link welded to it (see :attr:`body_names`), so ``b = n`` or ``1 + n``; then the
        armature of each joint that has one (:meth:`with_armature`), in joint order: ``(10 b + a,)``. With
        ``friction=True`` the joints' viscous and Coulomb coefficients follow, ``(b_1 … b_n, f_1 … f_n)``."""
        return _parameters.inertial_parameters(self, friction)

    @property
    def parameter_bodies(self) -> tuple[str, ...]:
        """The link naming each body of :meth:`inertial_parameters`: ``(root,) + body_names`` for a floating robot."""
        return _parameters.bodies(self)

    def with_inertial_parameters(self, pi: ArrayLike) -> "Robot":
        """A new robot with the inertial parameters ``π`` (``(10 b,)``, or ``(10 b + 2 n,)`` with friction, as
        :meth:`inertial_parameters`). Raises ``ValueError`` naming the body whose numbers are not physical
        (negative or non-finite mass, a rotational inertia about the centre of mass that is not positive
        semidefinite, a first moment on a massless body), as the URDF loader does."""
        return _parameters.with_inertial_parameters(self, pi)

    def with_inertia(self, inertia: ArrayLike, base_inertia: ArrayLike | None = None) -> "Robot":
        """The same robot with the bodies' 6x6 inertias ``(n, 6, 6)`` (body frames) replaced, and a floating
        robot's ``base_inertia`` ``(6, 6)`` (base frame) if given. Each body's inertia is put on its own link
        (the base's on :attr:`root`); links welded to it (merged at loading) get none, so that
        :attr:`link_inertias` describes the same robot (for writing it back as URDF)."""
        return _parameters.with_inertia(self, inertia, base_inertia)

    def inertia_with(self, inertia: ArrayLike, base_inertia: ArrayLike | None = None) -> "Robot":
        """Deprecated (a ``DeprecationWarning``; removed in the next release): :meth:`with_inertia`."""
        _parameters.warn_inertia_with("Robot")
        return self.with_inertia(inertia, base_inertia)

    def regressor(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, friction: bool = False) -> Array:
        """``Y(q, q̇, q̈)`` with ``inverse_dynamics(q, qd, qdd) = Y @ inertial_parameters()``: ``(..., nv) ->
        (..., nv, 10 b + a)``, body ``k``'s columns ``10 k … 10 k + 9`` (bodies as :meth:`inertial_parameters`: a
        floating robot's base first), then one column per joint with an armature, ``q̈_j`` on its row. With
        ``friction=True`` ``2 n`` columns follow, ``diag(q̇)`` and
        ``diag(sign q̇)`` on the joints' rows, so that ``Y @ inertial_parameters(friction=True)`` is
        ``inverse_dynamics(q, qd, qdd, friction=True)``."""
        return _parameters.regressor(self, q, qd, qdd, friction)

    # ------------------------------------------------------------------ derivatives of the dynamics
    def inverse_dynamics_derivatives(
        self,
        q: ArrayLike,
        qd: ArrayLike,
        qdd: ArrayLike,
        *,
        friction: bool = False,
        friction_smoothing: float | None = None,
        wrenches: Mapping[str, ArrayLike] | None = None,
        wrench_frame: str = "local",
    ) -> tuple[Array, Array]:
        """``(∂τ/∂q, ∂τ/∂q̇)`` of :meth:`inverse_dynamics`, each ``(..., nq), (..., nv), (..., nv) -> (..., nv, nv)``
        (``∂τ/∂q̈ = M``), by analytic recursions (:mod:`liescrew.algorithms.derivatives`). ``∂/∂q`` is along the tangent of the
        configuration group (``q ⊕ δ`` as :meth:`integrate`): for a floating robot the base's body twist first, its
        six rows and columns first, as Pinocchio's ``computeRNEADerivatives``. With ``friction=True`` the derivative of
        ``−τ_f = b q̇ + f_c sign(q̇)`` is added to ``∂τ/∂q̇``: ``diag(b)``, and with ``friction_smoothing = ε`` the
        Coulomb part's ``f_c / (ε cosh²(q̇/ε))`` (the sign's derivative is zero wherever it is defined). With
        ``wrenches`` (as :meth:`external_torque`, held constant in ``wrench_frame``) ``−∂(Σ Jᵀ W)/∂q`` is added
        to ``∂τ/∂q``."""
        both = _kernels.run(self, "rnea_derivatives", (2, self.nv, self.nv), True, q=q, qd=qd, qdd=qdd)
        return _parts.with_part_derivatives(self, both, q, qd, friction, friction_smoothing, wrenches, wrench_frame)

    def forward_dynamics_derivatives(
        self,
        q: ArrayLike,
        qd: ArrayLike,
        tau: ArrayLike,
        *,
        friction: bool = False,
        friction_smoothing: float | None = None,
        wrenches: Mapping[str, ArrayLike] | None = None,
        wrench_frame: str = "local",
    ) -> tuple[Array, Array, Array]:
        """``(∂q̈/∂q, ∂q̈/∂q̇, M⁻¹)`` of :meth:`forward_dynamics`, each ``(..., nv, nv)`` (``∂/∂q`` on the tangent, as
        :meth:`inverse_dynamics_derivatives`)
        (``∂q̈/∂τ = M⁻¹``). From ``M(q) q̈ + b(q, q̇) = τ`` at ``q̈ = FD(q, q̇, τ)``: ``∂q̈/∂x = −M⁻¹ ∂τ/∂x`` with
        :meth:`inverse_dynamics_derivatives` (same ``friction`` and ``wrenches`` options). Raises ``LinAlgError``
        naming the joint when ``M`` is singular."""
        return _solve.forward_dynamics_derivatives(
            self, q, qd, tau, friction, friction_smoothing, wrenches, wrench_frame
        )


def _rebuild(cls, kw: dict):
    """A pickled Robot (:meth:`Robot.__reduce__`); 0.1.0's pickles name it ``liescrew.model._rebuild`` (a
    deprecated alias of this module, :data:`liescrew.MOVED`)."""
    return cls(**kw)
