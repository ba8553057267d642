"""The robot: an immutable model built once from a URDF, and the terms of its equation of motion
``M(q) q̈ + C(q, q̇) q̇ + N(q) = τ``.

Every method takes leading batch axes: ``q`` of shape ``(..., n)`` gives ``M`` of shape ``(..., n, n)``.
``q`` has one coordinate per moving joint, in the order of :attr:`Robot.joint_names` (depth-first over
the URDF tree, as Pinocchio orders them); a continuous joint's coordinate is its angle.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Callable, Literal, Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import aba as _aba
from . import batch, lagrange
from . import jacobian as _jacobian
from . import coriolis as _coriolis
from . import crba as _crba
from . import rnea as _rnea

Array = NDArray[np.float64]
Method = Literal["recursive", "lagrange"]


def _frozen(a: ArrayLike, dtype=float) -> np.ndarray:
    x = np.array(a, dtype=dtype)
    x.setflags(write=False)
    return x


def _nan_rows(*names: str, tail: Callable[["Robot"], tuple[int, ...]]):
    """The states policy, on every state-taking method: a non-finite entry in a state argument (``names``) gives
    NaN in that configuration's output only; the other configurations are computed as if it were absent.

    The bad configurations are replaced by a good one before the method runs (so no kernel, and no singularity
    check, ever sees them), and their outputs are NaN afterwards.
    """
    import functools
    import inspect

    def wrap(method):
        sig = inspect.signature(method)

        @functools.wraps(method)
        def run(self, *args, **kwargs):
            out = checked(self, *args, **kwargs)
            # one configuration's scalar (K, P) is a NumPy scalar, as NumPy's reductions return
            return out[()] if isinstance(out, np.ndarray) and out.ndim == 0 else out

        def checked(self, *args, **kwargs):
            bound = sig.bind(self, *args, **kwargs)
            states = {}
            for name in names:
                if name in bound.arguments:
                    try:
                        x = np.asarray(bound.arguments[name], dtype=float)
                    except (TypeError, ValueError):
                        return method(self, *args, **kwargs)  # the method names the bad argument
                    if x.ndim == 0 or x.shape[-1] != self.dof:
                        return method(self, *args, **kwargs)
                    states[name] = x
            try:
                lead = np.broadcast_shapes(*(x.shape[:-1] for x in states.values()))
            except ValueError:
                return method(self, *args, **kwargs)
            bad = np.zeros(lead, dtype=bool)
            for x in states.values():
                bad = bad | ~np.isfinite(x).all(axis=-1)
            if not bad.any():
                return method(self, *args, **kwargs)
            good = np.argwhere(~bad)
            for name, x in states.items():
                x = np.array(np.broadcast_to(x, lead + (self.dof,)))
                x[bad] = x[tuple(good[0])] if len(good) else 0.0
                bound.arguments[name] = x
            try:
                out = np.array(method(*bound.args, **bound.kwargs), dtype=float)
            except np.linalg.LinAlgError:
                if len(good):
                    raise
                out = np.zeros(lead + tail(self))  # every configuration is bad: q = 0 may be singular
            out[bad] = np.nan
            return out

        return run

    return wrap


_VECTOR = lambda r: (r.dof,)  # noqa: E731
_MATRIX = lambda r: (r.dof, r.dof)  # noqa: E731
_CUBE = lambda r: (r.dof, r.dof, r.dof)  # noqa: E731
_SCALAR = lambda r: ()  # noqa: E731


@dataclass(frozen=True, eq=False)
class Robot:
    """A fixed-base kinematic tree of 1-DoF joints (revolute, continuous, prismatic).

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
    armature: np.ndarray | None = field(default=None, repr=False)  # (n,) rotor inertia on M's diagonal, 0 if None
    # derived topology
    ancestor: np.ndarray = field(init=False, repr=False)  # (n, n) bool, ancestor[j, i] = j ⪯ i
    ancestors: tuple = field(init=False, repr=False)  # ancestors[i] = indices j ⪯ i (root first)
    deeper: np.ndarray = field(init=False, repr=False)  # (n, n) the deeper of (a, b), -1 off a branch
    constants: object = field(init=False, repr=False)  # kinematics.JointConstants, what q does not change

    def __post_init__(self) -> None:
        n = len(self.joint_names)
        for name, shape in (("parent", (n,)), ("screw", (n, 6)), ("origin", (n, 4, 4)), ("inertia", (n, 6, 6))):
            if np.shape(getattr(self, name)) != shape:
                raise ValueError(f"Robot.{name} must have shape {shape}, got {np.shape(getattr(self, name))}")
        par = np.asarray(self.parent)
        if np.any(par >= np.arange(n)) or np.any(par < -1):
            raise ValueError("Robot.parent must list each joint after its parent (parent[i] < i, -1 = base)")
        anc = np.zeros((n, n), dtype=bool)
        chains = []
        for i in range(n):
            p = int(par[i])
            chain = (chains[p] if p >= 0 else []) + [i]
            chains.append(chain)
            anc[chain, i] = True
        deep = np.where(anc, np.arange(n)[None, :], np.where(anc.T, np.arange(n)[:, None], -1))
        g = np.asarray(self.gravity, dtype=float)
        if g.shape != (3,):
            raise ValueError(f"gravity must have shape (3,), got {g.shape}")
        set_ = object.__setattr__
        set_(self, "parent", _frozen(par, np.int64))
        for name in ("screw", "origin", "inertia", "lower", "upper", "velocity_limit", "effort_limit",
                     "damping", "friction"):
            set_(self, name, _frozen(getattr(self, name)))
        set_(self, "gravity", _frozen(g))
        arm = np.zeros(n) if self.armature is None else np.asarray(self.armature, dtype=float)
        if arm.shape != (n,):
            raise ValueError(f"Robot.armature must have shape ({n},), got {arm.shape}")
        set_(self, "armature", _frozen(arm))
        set_(self, "ancestor", _frozen(anc, bool))
        set_(self, "ancestors", tuple(_frozen(c, np.int64) for c in chains))
        set_(self, "deeper", _frozen(deep, np.int64))
        from types import MappingProxyType

        from .kinematics import joint_constants

        # every array reachable from a Robot is read-only, and its mappings cannot be changed
        set_(self, "frames", MappingProxyType({k: (int(b), _frozen(H)) for k, (b, H) in dict(self.frames).items()}))
        set_(self, "link_inertias", MappingProxyType({k: (float(m), _frozen(c), _frozen(J))
                                                      for k, (m, c, J) in dict(self.link_inertias).items()}))
        set_(self, "urdf_joints", tuple(MappingProxyType({k: tuple(v) if isinstance(v, list) else v
                                                          for k, v in dict(j).items()}) for j in self.urdf_joints))
        constants = joint_constants(self)
        for a in constants:
            if isinstance(a, np.ndarray):
                a.setflags(write=False)
        set_(self, "constants", constants)

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_urdf(cls, path: str | os.PathLike, gravity: ArrayLike = (0.0, 0.0, -9.81), *,
                  strict: bool = False, mimic: bool = False) -> "Robot":
        """Loads a URDF (meshes are never read; a ``.xacro`` file is expanded if the ``xacro`` package is installed).

        Raises ``FileNotFoundError`` or :class:`liescrew.URDFError`. A physically impossible inertia gives a
        :class:`liescrew.URDFWarning` naming the link and its numbers (the values are used as written);
        ``strict=True`` raises :class:`liescrew.URDFError` instead. ``mimic=True``: a joint with ``<mimic>``
        follows its joint (``q_j = multiplier · q_i + offset``) and ``q`` holds the independent coordinates only
        (a :class:`liescrew.mimic.MimicRobot`, same methods); by default every joint is independent, as Pinocchio.
        """
        from . import urdf

        robot = cls._from_parsed(urdf.load(path, strict=strict), gravity)
        return robot._mimicking() if mimic else robot

    @classmethod
    def from_urdf_string(cls, xml: str | bytes, name: str | None = None, gravity: ArrayLike = (0.0, 0.0, -9.81), *,
                         strict: bool = False, mimic: bool = False) -> "Robot":
        """:meth:`from_urdf` for URDF text; ``name`` overrides the ``<robot name>`` (``urdf_path`` is ``None``)."""
        from . import urdf

        robot = cls._from_parsed(urdf.load_string(xml, name=name, strict=strict), gravity)
        return robot._mimicking() if mimic else robot

    def _mimicking(self):
        from .mimic import MimicRobot

        return MimicRobot.of(self) if self.mimic_joints else self

    @classmethod
    def _from_parsed(cls, p, gravity: ArrayLike) -> "Robot":
        robot = cls(
            name=p.name, joint_names=p.joint_names, joint_types=p.joint_types, body_names=p.body_names,
            parent=p.parent, screw=p.screw, origin=p.origin, inertia=p.inertia,
            gravity=_finite_vector(gravity, (3,), "gravity"), lower=p.lower, upper=p.upper,
            velocity_limit=p.velocity_limit, effort_limit=p.effort_limit, damping=p.damping,
            friction=p.friction, root=p.root, urdf_path=p.path, mimic_joints=p.mimic_joints,
            frames=p.frames, link_inertias=p.link_inertias, urdf_joints=p.joints,
        )
        if p.indefinite:
            robot._check_indefinite(p.indefinite, p.path or p.name)
        return robot

    def _check_indefinite(self, bodies, where: str) -> None:
        """A moving body with a non-PSD inertia is refused if ``M(q)`` has a negative eigenvalue (beyond 1e-9 of
        ``max|M|``) at ``q = 0`` or at 32 random in-limit configurations (seed 0); else it loads with a
        :class:`URDFWarning`."""
        import warnings

        from .errors import URDFError, URDFWarning

        rng = np.random.default_rng(0)
        lo = np.where(np.isfinite(self.lower), self.lower, -np.pi)
        hi = np.where(np.isfinite(self.upper), self.upper, np.pi)
        q = np.concatenate([np.zeros((1, self.dof)), rng.uniform(lo, hi, size=(32, self.dof))])
        M = self.mass_matrix(q)
        # negative beyond rounding (a zero eigenvalue is a joint that moves no mass: forward dynamics names it)
        low = np.linalg.eigvalsh(M)[:, 0] / np.maximum(np.abs(M).max(axis=(1, 2)), 1e-300)
        msgs = "; ".join(m for _, m in bodies)
        if np.any(low < -1e-9):
            k = int(np.argmin(low))
            raise URDFError(f"{where}: {msgs}, and M(q) is indefinite at q = {np.round(q[k], 4).tolist()}")
        warnings.warn(f"{where}: {msgs}; M(q) has no negative eigenvalue at q = 0 and 32 random configurations, "
                      "so the robot loads (strict=True refuses it)", URDFWarning, stacklevel=4)

    def with_gravity(self, gravity: ArrayLike) -> "Robot":
        """The same robot under another gravity vector ``(3,)`` (finite)."""
        from dataclasses import replace

        return replace(self, gravity=_finite_vector(gravity, (3,), "gravity"))

    def with_friction(self, damping: Mapping[str, float] | Sequence[float] | None = None,
                      friction: Mapping[str, float] | Sequence[float] | None = None) -> "Robot":
        """The same robot with other viscous (``damping``, N·m·s/rad) or Coulomb (``friction``, N·m) coefficients:
        a ``{joint name: value}`` mapping (the other joints keep theirs) or one value per joint."""
        from dataclasses import replace

        def merged(current: np.ndarray, new, what: str) -> np.ndarray:
            if new is None:
                return current
            return _per_joint(self, current, new, what, nonnegative=True)

        return replace(self, damping=merged(self.damping, damping, "damping"),
                       friction=merged(self.friction, friction, "friction"))

    def with_armature(self, armature: Mapping[str, float] | Sequence[float]) -> "Robot":
        """The same robot with rotor inertias (armature, kg·m² or kg for a prismatic joint) added to the diagonal of
        ``M``: a ``{joint name: value}`` mapping (the other joints keep theirs) or one value per joint, each ≥ 0.
        Used by :meth:`mass_matrix`, :meth:`inverse_dynamics` (``+ armature · q̈``), :meth:`forward_dynamics`
        (then a Cholesky solve of ``M + diag(armature)``, not ABA), energies and simulation; Pinocchio's
        ``model.armature``. ``C`` and ``N`` do not change."""
        from dataclasses import replace

        return replace(self, armature=_per_joint(self, self.armature, armature, "armature", nonnegative=True))

    @property
    def has_armature(self) -> bool:
        """Whether any joint has a non-zero armature (see :meth:`with_armature`)."""
        return bool(np.any(self.armature))

    @property
    def has_prismatic(self) -> bool:
        """Whether any joint is prismatic (the kernels skip the prismatic terms otherwise)."""
        return "prismatic" in self.joint_types

    @property
    def dof(self) -> int:
        """Number of moving joints ``n``."""
        return len(self.joint_names)

    @property
    def total_mass(self) -> float:
        """Mass of the moving bodies (what is welded to the fixed base is not counted)."""
        return float(self.inertia[:, 5, 5].sum())

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, dof={self.dof}, joints={list(self.joint_names)})"

    # ------------------------------------------------------------------ the terms of the equation of motion
    def _states(self, **arrays: ArrayLike):
        return batch.as_states(self.dof, **arrays)

    def _chunk(self, method: str, matrix: bool = False) -> int:
        # the Lagrangian path holds (n, n, n) arrays per configuration: small chunks
        return 64 if method == "lagrange" else batch.chunk_for(self.dof, matrix)


    @_nan_rows("q", tail=_MATRIX)
    def mass_matrix(self, q: ArrayLike, method: Method = "recursive") -> Array:
        """``M(q)``, ``(..., n) -> (..., n, n)``: CRBA, or eq. 6.9 with ``method="lagrange"``."""
        lead, flat = self._states(q=q)
        if _check(method, recursive=True, lagrange=False):
            kernel = _batch_last(_crba.crba, self)
        else:
            kernel = lambda q: lagrange.mass_matrix(self, q)  # noqa: E731
        M = batch.run(kernel, lead, flat, (self.dof, self.dof), chunk=self._chunk(method, matrix=True))
        return M + np.diag(self.armature) if self.has_armature else M

    @_nan_rows("q", tail=_CUBE)
    def christoffel_symbols(self, q: ArrayLike) -> Array:
        """``Γ_ijk = ½(∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i)``, ``(..., n) -> (..., n, n, n)``."""
        lead, flat = self._states(q=q)
        n = self.dof
        return batch.run(lambda q: lagrange.christoffel_symbols(self, q), lead, flat, (n, n, n), chunk=64)

    @_nan_rows("q", tail=_CUBE)
    def mass_matrix_derivative(self, q: ArrayLike) -> Array:
        """``dM[..., a, b, k] = ∂M_ab/∂q_k`` from Lie brackets, ``(..., n) -> (..., n, n, n)``."""
        lead, flat = self._states(q=q)
        n = self.dof
        return batch.run(lambda q: lagrange.mass_matrix_derivative(self, q), lead, flat, (n, n, n), chunk=64)

    @_nan_rows("q", "qd", tail=_MATRIX)
    def coriolis_matrix(self, q: ArrayLike, qd: ArrayLike, method: Method = "recursive") -> Array:
        """``C(q, q̇)`` with ``C_ij = Σ_k Γ_ijk q̇_k`` (so ``Ṁ − 2C`` is skew), ``(..., n) -> (..., n, n)``."""
        lead, flat = self._states(q=q, qd=qd)
        if _check(method, recursive=True, lagrange=False):
            kernel = _batch_last(_coriolis.coriolis, self)
        else:
            kernel = lambda q, qd: lagrange.coriolis_matrix(self, q, qd)  # noqa: E731
        return batch.run(kernel, lead, flat, (self.dof, self.dof), chunk=self._chunk(method, matrix=True))

    @_nan_rows("q", tail=_VECTOR)
    def gravity_vector(self, q: ArrayLike, method: Method = "recursive") -> Array:
        """``N(q) = ∂P/∂q``, ``(..., n) -> (..., n)``: RNEA at rest, or the analytic gradient of ``P``."""
        lead, flat = self._states(q=q)
        if _check(method, recursive=True, lagrange=False):
            kernel = _batch_last(_rnea.gravity, self)
        else:
            kernel = lambda q: lagrange.gravity_vector(self, q)  # noqa: E731
        return batch.run(kernel, lead, flat, (self.dof,), chunk=self._chunk(method))

    @_nan_rows("q", "qd", tail=_SCALAR)
    def kinetic_energy(self, q: ArrayLike, qd: ArrayLike, method: Method = "recursive") -> Array:
        """``K = ½ q̇ᵀ M(q) q̇``, ``(..., n) -> (...)``."""
        M = self.mass_matrix(q, method=method)
        qd = np.asarray(qd, dtype=float)
        return 0.5 * np.einsum("...i,...ij,...j->...", qd, M, qd)

    @_nan_rows("q", tail=_SCALAR)
    def potential_energy(self, q: ArrayLike) -> Array:
        """``P(q) = −Σ_i m_i g⃗ · p_{c_i}^0(q)`` (the fixed base's constant share left out), ``(..., n) -> (...)``."""
        lead, flat = self._states(q=q)
        return batch.run(lambda q: lagrange.potential_energy(self, q), lead, flat, (), chunk=batch.chunk_for(self.dof))

    # ------------------------------------------------------------------ Jacobians and the parts of τ
    @_nan_rows("q", tail=lambda r: (4, 4))
    def link_pose(self, q: ArrayLike, link: str) -> Array:
        """``H_link^0(q)`` of any URDF link, ``(..., n) -> (..., 4, 4)``."""
        lead, flat = self._states(q=q)
        return batch.run(lambda q: _jacobian.link_pose(self, q, link), lead, flat, (4, 4), chunk=batch.chunk_for(self.dof))

    @_nan_rows("q", tail=lambda r: (6, r.dof))
    def jacobian(self, q: ArrayLike, link: str, frame: str = "world") -> Array:
        """The geometric Jacobian of any URDF link, ``(..., n) -> (..., 6, n)``, rows ``(ω, v)``:

        - ``frame="world"``: space twist (eq. 6.8), ``v`` is the velocity of the body point at the world origin;
        - ``"local"``: body twist in the link's frame;
        - ``"local_world_aligned"``: ``ω`` and the velocity of the link's origin, in world axes.
        """
        lead, flat = self._states(q=q)
        kernel = lambda q: _jacobian.jacobian(self, q, link, frame)  # noqa: E731
        return batch.run(kernel, lead, flat, (6, self.dof), chunk=batch.chunk_for(self.dof))

    @_nan_rows("qd", tail=_VECTOR)
    def friction_torque(self, qd: ArrayLike, smoothing: float | None = None) -> Array:
        """``τ_f = −b q̇ − f_c sign(q̇)`` from the URDF's ``<dynamics damping friction>`` (see :meth:`with_friction`);
        with ``smoothing = ε``, the Coulomb part is ``−f_c tanh(q̇/ε)`` (smooth, for integrators)."""
        self._states(qd=qd)  # checks the shape
        qd = np.asarray(qd, dtype=float)
        if smoothing is not None:
            smoothing = _finite_number(smoothing, "smoothing", positive=True)
        coulomb = np.sign(qd) if smoothing is None else np.tanh(qd / smoothing)
        return -self.damping * qd - self.friction * coulomb

    @_nan_rows("q", "qd", tail=_VECTOR)
    def external_torque(self, q: ArrayLike, qd: ArrayLike, t: float = 0.0, *, wrenches: Mapping[str, ArrayLike] | None = None,
                        wrench_frame: str = "local", friction: bool = False, friction_smoothing: float | None = None,
                        torque_other: Callable | None = None) -> Array:
        """``τ_f + τ_i + τ_o``, ``(..., n)``: friction (if asked), the generalised force ``Σ J_linkᵀ W_link`` of
        external wrenches (``{link: W}``, ``W = (m, f)`` of shape ``(..., 6)`` in ``wrench_frame``, see
        :meth:`jacobian`), and ``torque_other(t, q, qd)``."""
        lead, (qf, _) = self._states(q=q, qd=qd)
        from .jacobian import FRAMES

        if wrench_frame not in FRAMES:
            raise ValueError(f"wrench_frame must be one of {', '.join(map(repr, FRAMES))}, got {wrench_frame!r}"
                             + _closest(wrench_frame, FRAMES))
        if friction_smoothing is not None:
            friction_smoothing = _finite_number(friction_smoothing, "friction_smoothing", positive=True)
        if wrenches is not None and not isinstance(wrenches, Mapping):
            raise TypeError("wrenches must be a mapping {link name: W} with W = (m, f) of shape (..., 6), got "
                            f"{type(wrenches).__name__}" + (" (a list of pairs? use dict(...))"
                                                            if isinstance(wrenches, (list, tuple)) else ""))
        if torque_other is not None and not callable(torque_other):
            raise TypeError(f"torque_other must be a function (t, q, qd) -> (..., n), got {type(torque_other).__name__}")
        t = _finite_number(t, "t")
        tau = np.zeros(lead + (self.dof,))
        if friction:
            tau = tau + self.friction_torque(np.broadcast_to(np.asarray(qd, dtype=float), lead + (self.dof,)),
                                             friction_smoothing)
        if wrenches:
            Bn = qf.shape[0]
            Ws = []
            for link, W in wrenches.items():
                from .jacobian import link_frame

                link_frame(self, link)  # an unknown link is named with the closest ones
                try:
                    W = np.asarray(W, dtype=float)
                except (TypeError, ValueError):
                    raise TypeError(f"the wrench on {link!r} must be numbers of shape (..., 6), got {W!r}") from None
                if not np.all(np.isfinite(W)):
                    raise ValueError(f"the wrench on {link!r} must be finite, got {W.tolist()}")
                try:
                    Ws.append(np.broadcast_to(W, lead + (6,)).reshape(Bn, 6))
                except ValueError:
                    raise ValueError(f"the wrench on {link!r} must have shape (..., 6) broadcasting to "
                                     f"{lead + (6,)}, got {W.shape}") from None
            names = list(wrenches)
            kernel = lambda q, *W: _jacobian.wrench_torque(self, q, dict(zip(names, W)), wrench_frame)  # noqa: E731
            tau = tau + batch.run(kernel, lead, [qf] + Ws, (self.dof,), chunk=batch.chunk_for(self.dof))
        if torque_other is not None:
            raw = torque_other(t, np.asarray(q, dtype=float), np.asarray(qd, dtype=float))
            if raw is None:
                raise TypeError(f"torque_other returned None; it must return an array of shape {lead + (self.dof,)}")
            try:
                extra = np.asarray(raw, dtype=float)
            except (TypeError, ValueError):
                raise TypeError(f"torque_other must return numbers of shape {lead + (self.dof,)}, got "
                                f"{type(raw).__name__}") from None
            try:
                tau = tau + np.broadcast_to(extra, lead + (self.dof,))
            except ValueError:
                raise ValueError(f"torque_other must return shape {lead + (self.dof,)}, got {extra.shape}") from None
            if not np.all(np.isfinite(extra)):
                raise ValueError("torque_other returned a non-finite value")
        return tau

    @_nan_rows("q", "qd", "qdd", tail=_VECTOR)
    def inverse_dynamics(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, method: Method = "recursive",
                         **parts) -> Array:
        """The actuation ``τ_q`` that gives ``q̈``: ``M q̈ + C q̇ + N − (τ_f + τ_i + τ_o)``, ``(..., n) -> (..., n)``,
        by RNEA or the Lagrangian terms. Keyword ``parts`` as :meth:`external_torque` (``wrenches``,
        ``wrench_frame``, ``friction``, ``friction_smoothing``, ``torque_other``, ``t``); without them, τ."""
        tau = self._inverse_dynamics(q, qd, qdd, method)
        return tau - self.external_torque(q, qd, **parts) if parts else tau

    def _inverse_dynamics(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, method: Method) -> Array:
        lead, flat = self._states(q=q, qd=qd, qdd=qdd)
        if _check(method, recursive=True, lagrange=False):
            kernel = _batch_last(_rnea.rnea, self)
        else:
            def kernel(q, qd, qdd):
                M = lagrange.mass_matrix(self, q)
                C = lagrange.coriolis_matrix(self, q, qd)
                N = lagrange.gravity_vector(self, q)
                return np.einsum("bij,bj->bi", M, qdd) + np.einsum("bij,bj->bi", C, qd) + N
        tau = batch.run(kernel, lead, flat, (self.dof,), chunk=self._chunk(method))
        return tau + self.armature * flat[2].reshape(lead + (self.dof,)) if self.has_armature else tau

    @_nan_rows("q", "qd", "tau", tail=_VECTOR)
    def forward_dynamics(self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike, method: Method = "recursive",
                         **parts) -> Array:
        """``q̈ = M⁻¹(τ_q + τ_f + τ_i + τ_o − C q̇ − N)``, ``(..., n) -> (..., n)``: ABA, or a Cholesky solve of the
        Lagrangian terms. ``tau`` is the actuation; keyword ``parts`` as :meth:`external_torque` add the rest.

        Raises ``numpy.linalg.LinAlgError`` naming the joint and the configuration's batch index when ``M`` is
        singular there: a pivot (ABA's ``D_i = S_iᵀ IA_i S_i``, or Cholesky's) at or below ``PIVOT_RTOL`` of its
        own scale (``trace IA_i``, or ``M_jj``), so the decision does not depend on the robot's units or size.
        """
        if parts:
            tau = np.asarray(tau, dtype=float) + self.external_torque(q, qd, **parts)
        lead, flat = self._states(q=q, qd=qd, tau=tau)
        n = self.dof
        if self.has_armature:  # (M + diag(armature)) q̈ = τ − C q̇ − N: the terms of `method`, a Cholesky solve
            _check(method, recursive=True, lagrange=False)

            def kernel(q, qd, tau):
                M = self.mass_matrix(q, method=method)
                bias = self._inverse_dynamics(q, qd, np.zeros_like(q), method)  # C q̇ + N
                return np.stack(_cholesky_solve(M, tau - bias), axis=-1)
        elif _check(method, recursive=True, lagrange=False):
            kernel = _batch_last(lambda robot, *x: np.stack(_aba.aba_pivots(robot, *x), axis=1), self)
        else:
            def kernel(q, qd, tau):
                M = lagrange.mass_matrix(self, q)
                rhs = tau - np.einsum("bij,bj->bi", lagrange.coriolis_matrix(self, q, qd), qd)
                rhs = rhs - lagrange.gravity_vector(self, q)
                return np.stack(_cholesky_solve(M, rhs), axis=-1)
        with np.errstate(divide="ignore", invalid="ignore"):  # a zero pivot is named just below
            out = batch.run(kernel, lead, flat, (n, 3), chunk=self._chunk(method))
        _check_pivots(self, out[..., 1], out[..., 2], *(("articulated inertia", True) if method == "recursive" and
                                                         not self.has_armature else ("Cholesky pivot", False)))
        return out[..., 0]

def _batch_last(kernel, robot):
    """Wraps a batch-last kernel ``(n, B) ... -> (n, B)`` or ``(n, n, B)`` as ``(B, n) ... -> (B, ...)``."""

    def run(*xs: Array) -> Array:
        out = kernel(robot, *(np.ascontiguousarray(x.T) for x in xs))
        return np.moveaxis(out, -1, 0)

    return run


def _check(method: str, **choices):
    if method not in choices:
        raise ValueError(f"method must be one of {', '.join(map(repr, choices))}, got {method!r}")
    return choices[method]


PIVOT_RTOL = 1e-12  # a pivot at or below this fraction of its scale is a joint that moves no mass


def _check_pivots(robot: Robot, pivot: Array, scale: Array, what: str, deepest: bool) -> None:
    """``pivot``, ``scale``: ``(..., n)``. Raises ``LinAlgError`` naming the first singular configuration's batch
    index and its joint: ABA's deepest (the one the others inherit from, ``deepest``) or the first Cholesky
    pivot that fails (the later ones follow from it); rows of non-finite input are skipped."""
    with np.errstate(invalid="ignore"):
        bad = ~(pivot > PIVOT_RTOL * scale) & np.isfinite(scale)
    if not bad.any():
        return
    rows = np.argwhere(bad.any(axis=-1))
    idx = tuple(int(x) for x in rows[0])
    i = int(np.nonzero(bad[idx])[0].max() if deepest else np.nonzero(bad[idx])[0].min())
    where = f" at configuration {idx if len(idx) != 1 else idx[0]} of the batch" if bad.ndim > 1 else ""
    more = f" (and {len(rows) - 1} other configuration{'s' if len(rows) > 2 else ''})" if len(rows) > 1 else ""
    raise np.linalg.LinAlgError(
        f"M(q) is singular{where}{more}: joint '{robot.joint_names[i]}' moves no mass ({what} "
        f"{pivot[idx][i]:.3g} along its axis, {pivot[idx][i] / scale[idx][i] if scale[idx][i] else 0.0:.1e} of its "
        f"scale {scale[idx][i]:.3g})"
    )


def _cholesky_solve(M: Array, rhs: Array) -> tuple[Array, Array, Array]:
    """Solves ``M x = rhs`` by a batched Cholesky factorisation ``M = L Lᵀ``, ``(B, n, n), (B, n)``; returns
    ``(x, pivots, diag)``, each ``(B, n)``: the pivots ``d_j`` (``L_jj²``) and ``M_jj`` they are judged against
    (:func:`_check_pivots`). A non-positive pivot gives ``nan`` in its configuration's row."""
    B, n = rhs.shape
    L = np.zeros_like(M)
    pivots = np.empty_like(rhs)
    with np.errstate(divide="ignore", invalid="ignore"):
        for j in range(n):
            d = M[:, j, j] - np.einsum("bk,bk->b", L[:, j, :j], L[:, j, :j])
            pivots[:, j] = d
            L[:, j, j] = np.sqrt(np.where(d > 0, d, np.nan))
            L[:, j + 1 :, j] = (M[:, j + 1 :, j] - np.einsum("bik,bk->bi", L[:, j + 1 :, :j], L[:, j, :j])) / L[
                :, j, j, None
            ]
        y = np.empty_like(rhs)
        for i in range(n):  # L y = rhs
            y[:, i] = (rhs[:, i] - np.einsum("bk,bk->b", L[:, i, :i], y[:, :i])) / L[:, i, i]
        x = np.empty_like(rhs)
        for i in reversed(range(n)):  # Lᵀ x = y
            x[:, i] = (y[:, i] - np.einsum("bk,bk->b", L[:, i + 1 :, i], x[:, i + 1 :])) / L[:, i, i]
    return x, pivots, np.einsum("bii->bi", M)


# ---------------------------------------------------------------------- checks of parameters given through the API
def _finite_vector(value, shape: tuple[int, ...], what: str) -> np.ndarray:
    """``value`` as a finite float array of ``shape``, else ``TypeError``/``ValueError`` naming ``what``."""
    if value is None:
        raise TypeError(f"{what} must be an array of shape {shape}, got None")
    try:
        x = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{what} must be an array of numbers of shape {shape}, got {value!r}") from None
    if x.shape != shape:
        raise ValueError(f"{what} must have shape {shape}, got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{what} must be finite, got {x.tolist()}")
    return x


def _finite_number(value, what: str, nonnegative: bool = False, positive: bool = False) -> float:
    """A finite float (``bool`` and ``None`` refused), else ``TypeError``/``ValueError`` naming ``what``."""
    if value is None or isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
        raise TypeError(f"{what} must be a number, got {value!r}")
    x = float(value)
    if not np.isfinite(x):
        raise ValueError(f"{what} must be finite, got {x}")
    if positive and not x > 0.0:
        raise ValueError(f"{what} must be > 0, got {x:g}")
    if nonnegative and x < 0.0:
        raise ValueError(f"{what} must be ≥ 0, got {x:g}")
    return x


def _closest(name: str, choices: Sequence[str]) -> str:
    near = __import__("difflib").get_close_matches(str(name), list(choices), n=3, cutoff=0.5)
    return f"; did you mean {', '.join(map(repr, near))}?" if near else ""


def _per_joint(robot: "Robot", current: np.ndarray, new, what: str, nonnegative: bool = False) -> np.ndarray:
    """A ``{joint name: value}`` mapping merged into ``current``, or one value per joint; finite values only."""
    out = np.array(current, dtype=float)
    if isinstance(new, Mapping):
        for name, value in new.items():
            if name not in robot.joint_names:
                raise ValueError(f"{what}: robot {robot.name!r} has no moving joint named {name!r}"
                                 + _closest(name, robot.joint_names))
            out[robot.joint_names.index(name)] = _finite_number(value, f"{what}[{name!r}]", nonnegative=nonnegative)
        return out
    if isinstance(new, (str, bytes)):
        raise TypeError(f"{what} must be a {{joint name: value}} mapping or one value per joint, got {new!r}")
    try:
        arr = np.asarray(new, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{what} must be a {{joint name: value}} mapping or one value per joint, got {new!r}") from None
    if arr.shape != (robot.dof,):
        raise ValueError(f"{what} must have shape ({robot.dof},) (one value per joint: "
                         f"{', '.join(robot.joint_names)}), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{what} must be finite, got {arr.tolist()}")
    if nonnegative and np.any(arr < 0):
        k = int(np.argmax(arr < 0))
        raise ValueError(f"{what} must be ≥ 0: joint {robot.joint_names[k]!r} has {arr[k]:g}")
    return arr
