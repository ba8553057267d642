"""Mimic joints as constraints: ``Robot.from_urdf(path, mimic=True)``.

A ``<mimic joint="i" multiplier="k" offset="c"/>`` on joint ``j`` makes ``q_j = k q_i + c``. The robot's ``q``
then holds the independent coordinates only, ``q_full = G q + b`` with the constant ``(n_full, n)`` matrix ``G``
(one ``1`` per independent joint, ``k`` for each mimic) and ``b`` (the offsets); so ``q̇_full = G q̇`` and
``q̈_full = G q̈``, and every term is the full tree's, projected by the principle of virtual work:

    M_r = Gᵀ M G,   C_r = Gᵀ C G,   N_r = Gᵀ N,   τ_r = Gᵀ τ_full,   J_r = J G.

``C_r`` keeps ``Ṁ_r − 2 C_r`` skew-symmetric (``G`` is constant). Forward dynamics solves ``M_r q̈ = τ − Gᵀ b``
by ``M_r = Lᵀ D L`` (``b = C q̇ + N`` of the full tree, from RNEA at ``q̈ = 0``).

Task space: a frame's twist, acceleration and ``J̇ q̇`` are the tree's at the mapped states, ``J̇_r = J̇ G``;
``M_r⁻¹`` is the inverse of ``M_r`` (by a dense ``Lᵀ D L``: ``M_r`` couples a mimic joint's branch to its joint's, so it
has not the tree's sparsity), and the operational-space terms are those of the task in these coordinates,
``Λ = (J_r M_r⁻¹ J_rᵀ + ε 1)⁻¹``, ``J̄ = M_r⁻¹ J_rᵀ Λ``, ``μ = J̄ᵀ C_r q̇ − Λ J̇_r q̇``, ``p = J̄ᵀ N_r``, by the same
function and checks as a tree's (:func:`liescrew.algorithms.taskspace.operational_terms`).

A :class:`MimicRobot` has every public method of :class:`~liescrew.api.robot.Robot`, in its own coordinates: each
either maps its states to the full tree and its outputs back by the rule of :data:`RULES` (a force by ``Gᵀ``, a
matrix by ``Gᵀ · G``, Jacobian columns by ``· G``), is written here in the reduced coordinates (forward dynamics,
the configuration group, the ``with_*`` copies, which keep the mimic map), or refuses with a ``ValueError`` that
names mimic — a method added to ``Robot`` later refuses until it is given a rule. Every one goes through the state
policy (:mod:`liescrew.api.policy`) in the reduced coordinates.
"""

from __future__ import annotations

import functools
import inspect
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from liescrew.algorithms import contacts as contact
from liescrew.algorithms import taskspace
from liescrew.api import _parameters
from liescrew.api._parts import check_torque_other, other_torque
from liescrew.api.policy import governed
from liescrew.api.robot import Robot
from liescrew.errors import URDFError
from liescrew.multibody import batch
from liescrew.multibody.space import CONFIGURATIONS, MimicSpace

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
            raise URDFError(
                f"{where}: joint '{name}' mimics '{of}', which "
                + ("does not exist" if kind is None else f"is a {kind} joint (it does not move)")
            )
        if of in rules:
            raise URDFError(
                f"{where}: joint '{name}' mimics '{of}', which itself mimics '{rules[of][0]}' (a mimic "
                f"chain): make '{name}' mimic '{rules[of][0]}' directly"
            )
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


# How each public Robot method's outputs come back from the full tree (``q_full = G q + b``, ``q̇_full = G q̇``):
# "same" (poses, energies, momenta: they do not depend on the coordinates), "force" (``Gᵀ τ``), "matrix"
# (``Gᵀ A G``), "columns" (``J G``), "rows" (``Gᵀ Y``: a regressor's rows are forces), "cube" (each of three indices
# by ``G``: Christoffel symbols, ∂M/∂q). A tuple: one rule per output.
RULES: dict[str, object] = {
    "mass_matrix": "matrix",
    "coriolis_matrix": "matrix",
    "gravity_vector": "force",
    "kinetic_energy": "same",
    "potential_energy": "same",
    "link_pose": "same",
    "jacobian": "columns",
    "center_of_mass": "same",
    "com_jacobian": "columns",
    "spatial_momentum": "same",
    "centroidal_momentum_matrix": "columns",
    "centroidal_momentum_bias": "same",
    "friction_torque": "force",
    "christoffel_symbols": "cube",
    "mass_matrix_derivative": "cube",
    "regressor": "rows",
    "inverse_dynamics_derivatives": ("matrix", "matrix"),
    # task space: q̇_full = G q̇ and q̈_full = G q̈ (G constant), so a frame's twist, acceleration and J̇ q̇ are the
    # tree's at the mapped states, and J̇_r = J̇ G
    "frame_velocity": "same",
    "frame_acceleration": "same",
    "frame_bias_acceleration": "same",
    "jacobian_derivative": "columns",
}
# Robot methods whose own definition holds in the reduced coordinates as written (they call other public methods)
SAME_DEFINITION = (
    "forward_dynamics_derivatives",
    "inertial_parameters",
    "coordinate_name",
    "neutral",
    "random_configuration",
    "integrate",
    "difference",
)
# the Robot attributes that describe the joints: the independent ones' (the rest of a Robot's data is the tree's)
PER_JOINT = ("joint_names", "joint_types", "body_names", "lower", "upper", "velocity_limit", "effort_limit")


def _mapped(G: np.ndarray, rule, out):
    if isinstance(rule, tuple):
        return tuple(_mapped(G, r, o) for r, o in zip(rule, out))
    if rule == "same":
        return out
    if rule in ("force", "columns"):
        return out @ G
    if rule == "matrix":
        return G.T @ out @ G
    if rule == "rows":
        return G.T @ out
    if rule == "cube":  # one index at a time (an einsum of all four at once is O(n⁶))
        out = np.einsum("...ijk,ia->...ajk", out, G)
        return np.einsum("...ajk,jb,kc->...abc", out, G, G, optimize=True)
    raise AssertionError(rule)


def _through_full(name: str, fn: Callable, rule) -> Callable:
    """The mimic robot's ``name``: the states to the full tree, ``full.name``, the outputs back by ``rule``."""
    sig = inspect.signature(fn)

    @functools.wraps(fn, updated=())
    def method(self, *args, **kwargs):
        bound = sig.bind(self, *args, **kwargs)
        sp = self.space
        for arg, x in bound.arguments.items():
            if arg in CONFIGURATIONS:
                bound.arguments[arg] = sp.to_full(x)
            elif arg in ("qd", "v", "qdd"):
                bound.arguments[arg] = sp.rate_to_full(x)
        out = getattr(self.full, name)(*bound.args[1:], **bound.kwargs)
        return _mapped(self.G, rule, out)

    return method


def _refused(name: str, fn: Callable) -> Callable:
    @functools.wraps(fn, updated=())
    def method(self, *args, **kwargs):
        raise ValueError(
            f"Robot.{name} is not available for a robot with mimic joints (mimic=True: "
            f"{', '.join(self.mimic_joints)} follow their joints); robot.full is the same tree with every "
            "joint independent"
        )

    return method


def _with_robot_methods(cls: type) -> type:
    """Gives ``cls`` every public method of Robot that it does not define itself, by :data:`RULES`,
    :data:`SAME_DEFINITION`, or refusing (naming mimic)."""
    for name in dir(Robot):
        if name.startswith("_") or name in cls.__dict__:
            continue
        fn = inspect.getattr_static(Robot, name)
        if isinstance(fn, (classmethod, staticmethod, property)) or not callable(fn):
            continue
        fn = inspect.unwrap(fn)
        if name in RULES:
            setattr(cls, name, _through_full(name, fn, RULES[name]))
        elif name in SAME_DEFINITION:
            setattr(cls, name, fn)
        else:
            setattr(cls, name, _refused(name, fn))
    return cls


@governed
@_with_robot_methods
@dataclass(frozen=True, eq=False)
class MimicRobot:
    """A :class:`~liescrew.api.robot.Robot` whose mimic joints follow their joint: ``q`` holds the independent
    coordinates (in :attr:`joint_names` order). Every public method of ``Robot``, in these coordinates (see the
    module docstring); ``full`` is the tree with every joint independent, :attr:`space` the coordinates
    (:class:`liescrew.multibody.space.MimicSpace`: ``G``, ``offset``, the map and its transpose)."""

    full: Robot
    space: MimicSpace = field(init=False, repr=False)
    mimics: dict = field(init=False, repr=False)  # {mimic joint: (joint it follows, multiplier, offset)}

    def __post_init__(self) -> None:
        G, b, ind, rules = reduction(self.full, self.full.urdf_path or self.full.name)
        object.__setattr__(self, "space", MimicSpace(self.full.space, G, b, ind))
        object.__setattr__(self, "mimics", rules)

    @classmethod
    def of(cls, full: Robot) -> "MimicRobot":
        return cls(full)

    def __getattr__(self, name: str):
        """The tree's data (``name``, ``gravity``, ``frames``, ``backend`` …); per-joint arrays of the independent
        joints. Methods are never handed to the full tree here: each is defined on the class."""
        if name.startswith("_") or name in ("full", "space", "mimics"):
            raise AttributeError(name)
        x = getattr(self.full, name)
        if callable(x):
            raise AttributeError(name)
        if name in PER_JOINT:
            if isinstance(x, tuple):
                return tuple(x[i] for i in self.independent)
            y = np.asarray(x)[list(self.independent)]
            y.setflags(write=False)
            return y
        return x

    # ------------------------------------------------------------------ the coordinates
    G = property(lambda self: self.space.G, doc="``(n_full, n)``: ``q_full = G q + b``.")
    offset = property(lambda self: self.space.offset, doc="``b`` ``(n_full,)``.")
    independent = property(
        lambda self: tuple(self.full.joint_names.index(n) for n in self.space.joint_names),
        doc="The full tree's indices of the independent joints.",
    )
    dof = property(lambda self: self.space.dof, doc="Number of independent joints.")
    nq = property(lambda self: self.space.nq, doc="Size of ``q``: the independent joints.")
    nv = property(lambda self: self.space.nv, doc="Size of ``q̇``, ``q̈``, ``τ``.")
    configuration_names = property(lambda self: self.space.configuration_names, doc="Labels of ``q``.")
    velocity_names = property(lambda self: self.space.velocity_names, doc="Labels of ``q̇``, ``τ``.")
    floating = False  # mimic robots have a fixed base (from_urdf refuses mimic with floating)

    @property
    def mimic_joints(self) -> tuple[str, ...]:
        return tuple(self.mimics)

    def __repr__(self) -> str:
        return f"MimicRobot({self.full.name!r}, dof={self.dof}, mimic={list(self.mimics)})"

    def full_q(self, q: ArrayLike) -> Array:
        """``q_full = G q + b``, ``(..., n) -> (..., n_full)``."""
        from liescrew.api.policy import as_state

        return self.space.to_full(as_state(q, "q", self.space))

    def full_rate(self, qd: ArrayLike, what: str = "qd") -> Array:
        """``q̇_full = G q̇`` (or ``q̈``), ``(..., n) -> (..., n_full)``."""
        from liescrew.api.policy import as_state

        return self.space.rate_to_full(as_state(qd, "qd", self.space))

    # ------------------------------------------------------------------ copies keep the mimic map
    def _again(self, full: Robot) -> "MimicRobot":
        return MimicRobot(full)

    def with_backend(self, backend: str) -> "MimicRobot":
        """As :meth:`Robot.with_backend`."""
        return self._again(self.full.with_backend(backend))

    def with_gravity(self, gravity: ArrayLike) -> "MimicRobot":
        """As :meth:`Robot.with_gravity`."""
        return self._again(self.full.with_gravity(gravity))

    def with_friction(self, damping=None, friction=None) -> "MimicRobot":
        """As :meth:`Robot.with_friction`, by any joint's name (mimic ones too) or one value per URDF moving joint."""
        return self._again(self.full.with_friction(damping, friction))

    def with_armature(self, armature) -> "MimicRobot":
        """As :meth:`Robot.with_armature`, by any joint's name or one value per URDF moving joint: ``Gᵀ A G``."""
        return self._again(self.full.with_armature(armature))

    def with_inertial_parameters(self, pi: ArrayLike) -> "MimicRobot":
        """As :meth:`Robot.with_inertial_parameters` (the bodies are the tree's: :meth:`inertial_parameters`)."""
        return self._again(self.full.with_inertial_parameters(pi))

    def with_inertia(self, inertia: ArrayLike, base_inertia: ArrayLike | None = None) -> "MimicRobot":
        """As :meth:`Robot.with_inertia`."""
        return self._again(self.full.with_inertia(inertia, base_inertia))

    def inertia_with(self, inertia: ArrayLike, base_inertia: ArrayLike | None = None) -> "MimicRobot":
        """Deprecated (a ``DeprecationWarning``; removed in the next release): :meth:`with_inertia`."""
        _parameters.warn_inertia_with("MimicRobot")
        return self.with_inertia(inertia, base_inertia)

    # ------------------------------------------------------------------ task space in the reduced coordinates
    def _inverse_mass(self, q: Array) -> tuple[Array, Array, Array]:
        """``(M_r⁻¹ (B, n, n), its Lᵀ D L pivots (B, n), diag M_r (B, n))`` at flat ``q`` ``(B, n)``: the robot's
        one way of forming ``M⁻¹`` (:func:`liescrew.algorithms.taskspace.minv_factors`), dense (``M_r`` has no
        tree's sparsity: :func:`liescrew.algorithms.taskspace.chain_parents`)."""
        M = self.mass_matrix(q)
        Minv, D = taskspace.minv_factors(self.full, M, taskspace.chain_parents(self.dof))
        return Minv, D, np.einsum("bkk->bk", M)

    def _pivots(self, lead: tuple[int, ...]) -> Callable[[Array, Array], None]:
        """The check of ``M_r``'s ``Lᵀ D L`` pivots, the robot's (:func:`liescrew.algorithms.taskspace.check_pivots`),
        on the whole batch ``lead``."""
        n = self.dof
        return lambda D, Md: taskspace.check_pivots(self, D.reshape(lead + (n,)), Md.reshape(lead + (n,)), count=True)

    def inverse_mass_matrix(self, q: ArrayLike) -> Array:
        """``M_r(q)⁻¹ = (Gᵀ M G)⁻¹``, ``(..., n, n)``; a singular ``M_r`` raises ``LinAlgError`` naming the
        independent joint and the configuration's batch index."""
        lead, (qf,) = batch.as_states(self.dof, q=q)
        Minv, D, Md = self._inverse_mass(qf)
        self._pivots(lead)(D, Md)
        return Minv.reshape(lead + (self.dof, self.dof))

    def _operational(self, what: str, q, qd, links, frame: str, damping) -> Array:
        """The operational-space term ``what`` of :func:`liescrew.algorithms.taskspace.operational_terms` from
        the task's :class:`~liescrew.algorithms.taskspace.TaskInputs` in the reduced coordinates."""
        spec = taskspace.operational_spec(self.full, what, links, frame, damping)
        links, damping = list(spec[1]), spec[3]
        states = {"q": q} if qd is None else {"q": q, "qd": qd}
        lead, flat = batch.as_states(self.dof, **states)
        qf = flat[0]
        J = np.concatenate([self.jacobian(qf, link, frame) for link in links], axis=1)  # J_r = J G
        x = taskspace.TaskInputs(J, *self._inverse_mass(qf))
        if what in ("bias", "gravity"):
            N = self.gravity_vector(qf)
            h = bias = None
            if qd is not None:
                qdf = flat[1]
                h = self.inverse_dynamics(qf, qdf, np.zeros_like(qdf))  # Gᵀ (C q̇ + N) = C_r q̇ + N_r
                bias = np.concatenate([self.frame_bias_acceleration(qf, qdf, k, frame) for k in links], axis=1)
            x = x._replace(N=N, h=h, bias=bias)
        out = taskspace.operational_terms(x, damping, what)
        term = self._named(
            lead,
            lambda: taskspace.decided(
                out,
                lambda bad: taskspace.operational_terms(x.rows(bad), damping, what, eigen=True)[0],
                self._pivots(lead),
            ),
        )
        return term.reshape(lead + term.shape[1:])

    def operational_space_inertia(
        self, q: ArrayLike, links: str | Sequence[str], frame: str = "world", damping: float = 0.0
    ) -> Array:
        """As :meth:`Robot.operational_space_inertia`: ``Λ = (J_r M_r⁻¹ J_rᵀ)⁻¹`` (``+ ε 1`` damped)."""
        return self._operational("inertia", q, None, links, frame, damping)

    def dynamically_consistent_inverse(
        self, q: ArrayLike, links: str | Sequence[str], frame: str = "world", damping: float = 0.0
    ) -> Array:
        """As :meth:`Robot.dynamically_consistent_inverse`: ``J̄ = M_r⁻¹ J_rᵀ Λ``, ``(..., n, 6k)``."""
        return self._operational("inverse", q, None, links, frame, damping)

    def operational_space_bias(
        self, q: ArrayLike, qd: ArrayLike, links: str | Sequence[str], frame: str = "world", damping: float = 0.0
    ) -> Array:
        """As :meth:`Robot.operational_space_bias`: ``μ = J̄ᵀ C_r q̇ − Λ J̇_r q̇``."""
        return self._operational("bias", q, qd, links, frame, damping)

    def operational_space_gravity(
        self, q: ArrayLike, links: str | Sequence[str], frame: str = "world", damping: float = 0.0
    ) -> Array:
        """As :meth:`Robot.operational_space_gravity`: ``p = J̄ᵀ N_r``."""
        return self._operational("gravity", q, None, links, frame, damping)

    def constrained_forward_dynamics(
        self,
        q: ArrayLike,
        qd: ArrayLike,
        tau: ArrayLike,
        contacts,
        baumgarte: tuple[float, float] = (0.0, 0.0),
        rtol: float | None = None,
    ) -> tuple[Array, Array]:
        """As :meth:`Robot.constrained_forward_dynamics`, in the independent coordinates: the KKT system with
        ``M_r``, ``C_r q̇ + N_r`` and the rows ``J G`` (the drift ``J̇ q̇``, ``J q̇`` and the error ``e`` are the
        tree's at the mapped states); ``λ`` the same contact forces."""
        cs = contact.parse(self, contacts)
        kp, kd = contact.check_baumgarte(baumgarte, cs)
        r = contact.check_rtol(rtol)
        lead, (qf, qdf, tf) = batch.as_states(self.dof, q=q, qd=qd, tau=tau)
        sp, m = self.space, contact.rows(cs)
        a, lam = self._named(
            lead,
            lambda: contact.constrained_forward_dynamics(
                self.full, sp.to_full(qf), sp.rate_to_full(qdf), tf, cs, (kp, kd), r, self.G, self._pivots(lead)
            ),
        )
        return a.reshape(lead + (self.dof,)), lam.reshape(lead + (m,))

    def impulse_dynamics(
        self, q: ArrayLike, qd: ArrayLike, contacts, restitution: float = 0.0, rtol: float | None = None
    ) -> tuple[Array, Array]:
        """As :meth:`Robot.impulse_dynamics`, in the independent coordinates (``M_r``, ``J G``)."""
        cs = contact.parse(self, contacts)
        e = contact.check_restitution(restitution)
        r = contact.check_rtol(rtol)
        lead, (qf, qdf) = batch.as_states(self.dof, q=q, qd=qd)
        sp, m = self.space, contact.rows(cs)
        v, imp = self._named(
            lead,
            lambda: contact.impulse_dynamics(
                self.full, sp.to_full(qf), sp.rate_to_full(qdf), cs, e, r, self.G, self._pivots(lead), qdf
            ),
        )
        return v.reshape(lead + (self.dof,)), imp.reshape(lead + (m,))

    @staticmethod
    def _named(lead: tuple[int, ...], f: Callable):
        """``f()``, a :class:`~liescrew.algorithms.taskspace.SingularConfiguration` named on the axes ``lead``."""
        try:
            return f()
        except taskspace.SingularConfiguration as e:
            raise e.moved(np.arange(int(np.prod(lead, dtype=np.int64))), lead) from None

    # ------------------------------------------------------------------ the terms written in the reduced coordinates
    def external_torque(
        self, q: ArrayLike, qd: ArrayLike, t: float = 0.0, *, torque_other: Callable | None = None, **parts
    ) -> Array:
        """As :meth:`Robot.external_torque` (``Gᵀ`` of the tree's); ``torque_other(t, q, q̇)`` takes and returns
        independent coordinates."""
        sp = self.space
        tau = sp.force(self.full.external_torque(sp.to_full(q), sp.rate_to_full(qd), t, **parts))
        if torque_other is None:
            return tau
        check_torque_other(torque_other)
        return tau + other_torque(torque_other, t, q, qd, tau.shape)

    def inverse_dynamics(
        self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, method: str = "recursive", **parts
    ) -> Array:
        """``Gᵀ τ_full`` at ``(G q + b, G q̇, G q̈)``, less :meth:`external_torque`'s parts."""
        sp = self.space
        tau = sp.force(
            self.full.inverse_dynamics(sp.to_full(q), sp.rate_to_full(qd), sp.rate_to_full(qdd), method=method)
        )
        return tau - self.external_torque(q, qd, **parts) if parts else tau

    def forward_dynamics(
        self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike, method: str = "recursive", **parts
    ) -> Array:
        """``q̈ = M_r⁻¹(τ + τ_f + τ_i + τ_o − Gᵀ (C q̇ + N))``; a singular ``M_r`` raises ``LinAlgError`` naming
        the independent joint and the configuration's batch index."""
        if parts:
            tau = tau + self.external_torque(q, qd, **parts)
        lead, (qf, qdf, tf) = batch.as_states(self.dof, q=q, qd=qd, tau=tau)
        M = self.mass_matrix(qf, method=method)
        bias = self.inverse_dynamics(qf, qdf, np.zeros_like(qf), method=method)  # Gᵀ (C q̇ + N)
        with np.errstate(divide="ignore", invalid="ignore"):  # a zero pivot is named just below
            x, D = taskspace.mass_solve(self.full, M, (tf - bias)[:, :, None], taskspace.chain_parents(self.dof))
        self._pivots(lead)(D, np.einsum("bkk->bk", M))
        return x[:, :, 0].reshape(lead + (self.dof,))


Robot._mimic_robot = MimicRobot.of  # Robot.from_urdf(..., mimic=True)
