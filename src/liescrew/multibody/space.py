"""Coordinate spaces: what ``q`` and ``q̇`` of a robot are, owned in one place.

A robot's space (:attr:`liescrew.Robot.space`) knows its sizes ``nq`` and ``nv``, the names of the coordinates,
the neutral configuration, random configurations, ``integrate`` (``q ⊕ v dt``) and ``difference`` (its inverse),
and which configurations are *ordinary* — every entry finite, a floating base's quaternion of unit norm — the
one rule that the state policy (:mod:`liescrew.api.policy`), the one-configuration shortcut and the generated code
all read from here (:func:`ordinary_source` writes it as source for the generated kernels).

Three spaces, as in Pinocchio's joint models (``neutral``, ``integrate``, ``difference``,
``randomConfiguration``):

- :class:`FixedSpace`: ``q`` one coordinate per moving joint, ``nq = nv = n``;
- :class:`FloatingSpace`: ``q = (p, quaternion wxyz, joints)``, ``nq = 7 + n``; ``v = (T_b, q̇)``, ``nv = 6 + n``,
  ``T_b = (ω, v)`` the base's body twist (see :mod:`liescrew.multibody.floating`);
- :class:`MimicSpace`: the independent coordinates of a tree with ``<mimic>`` joints, ``q_full = G q + b``,
  ``q̇_full = G q̇`` and, for generalized forces, ``τ = Gᵀ τ_full`` (virtual work).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from liescrew.multibody import checks, floating

Array = NDArray[np.float64]
Mask = NDArray[np.bool_]  # one flag a row

# the state arguments of every public method, by name, and the size each has: a configuration (``nq``) or a
# velocity-like vector — a rate, an acceleration, a generalized force — (``nv``)
CONFIGURATIONS = ("q", "q0", "q1")
# the third part of the ordinary-configuration rule, for forward dynamics: a pivot (ABA's ``D_i = S_iᵀ IA_i S_i``,
# or M = Lᵀ D L's) at or below this fraction of its own scale is a joint that moves no mass (M is singular there)
PIVOT_RTOL = 1e-12
VELOCITIES = ("qd", "v", "qdd", "tau")
STATES = CONFIGURATIONS + VELOCITIES


class FixedSpace:
    """The coordinates of a fixed-base tree: one per moving joint (a continuous joint's is its angle)."""

    kind = "fixed"
    base_configuration: tuple[str, ...] = ()
    base_velocity: tuple[str, ...] = ()

    def __init__(self, joint_names: Sequence[str], lower: ArrayLike, upper: ArrayLike) -> None:
        self.joint_names = tuple(joint_names)
        self.lower = np.asarray(lower, dtype=float)
        self.upper = np.asarray(upper, dtype=float)

    # ------------------------------------------------------------------ sizes and names
    @property
    def dof(self) -> int:
        return len(self.joint_names)

    @property
    def nq(self) -> int:
        return len(self.base_configuration) + self.dof

    @property
    def nv(self) -> int:
        return len(self.base_velocity) + self.dof

    def size(self, name: str) -> int:
        """The size of state argument ``name`` (:data:`STATES`): ``nq`` or ``nv``."""
        return self.nq if name in CONFIGURATIONS else self.nv

    @property
    def configuration_names(self) -> tuple[str, ...]:
        """Labels of ``q``'s ``nq`` entries."""
        return self.base_configuration + self.joint_names

    @property
    def velocity_names(self) -> tuple[str, ...]:
        """Labels of the ``nv`` entries of ``q̇``, ``q̈``, ``τ`` (and of ``M``'s rows)."""
        return self.base_velocity + self.joint_names

    def coordinate_name(self, k: int) -> str:
        """What velocity coordinate ``k`` is, for messages: ``"joint 'name'"`` or ``"the floating base (ω_x)"``."""
        o = len(self.base_velocity)
        if k < o:
            return f"the floating base ({('ω_x', 'ω_y', 'ω_z', 'v_x', 'v_y', 'v_z')[k]})"
        return f"joint '{self.joint_names[k - o]}'"

    def describe(self, name: str) -> str:
        """What the size of state argument ``name`` is made of, for the shape error."""
        n = self.dof
        extra = 7 if name in CONFIGURATIONS else 6
        return (
            f"one value per joint: {n} joints, fixed base; a floating base would make it {extra} + {n} = "
            f"{extra + n}, with Robot.from_urdf(path, floating=True)"
        )

    # ------------------------------------------------------------------ the group
    def neutral(self) -> Array:
        """``(nq,)``: every joint at 0."""
        return np.zeros(self.nq)

    def _joints(self, rng: np.random.Generator, shape: tuple[int, ...]) -> Array:
        lo = np.where(np.isfinite(self.lower), self.lower, -np.pi)
        hi = np.where(np.isfinite(self.upper), self.upper, np.pi)
        return rng.uniform(lo, hi, size=tuple(shape) + (self.dof,))

    def _random_arguments(self, rng, shape, position_range) -> tuple[np.random.Generator, tuple[int, ...], float]:
        """The checked arguments of :meth:`random_configuration` (each refused naming it; the batch's memory is
        estimated before it is drawn)."""
        shape = checks.shape(shape, "shape")
        position_range = checks.number(position_range, "position_range", nonnegative=True)
        checks.memory(8.0 * math.prod(shape) * self.nq, "shape", f"{math.prod(shape):.6g} configurations {shape}")
        return checks.generator(rng, "rng"), shape, position_range

    def random_configuration(
        self, rng: np.random.Generator | int | None = None, shape: tuple[int, ...] = (), position_range: float = 1.0
    ) -> Array:
        """``shape + (nq,)``: joints uniform within finite limits (else ±π). ``rng``: a generator, a seed in
        ``[0, 2⁶³ − 1]`` or ``None``; ``shape``: a tuple of whole numbers (or one)."""
        rng, shape, _ = self._random_arguments(rng, shape, position_range)
        return self._joints(rng, shape)

    def integrate(self, q: Array, v: Array, dt: Array) -> Array:
        """``q ⊕ v dt`` on broadcast arrays ``(..., nq), (..., nv), (...)``: ``q + v dt``."""
        return q + v * dt[..., None]

    def difference(self, q0: Array, q1: Array) -> Array:
        """``v`` with ``integrate(q0, v, 1) = q1``: ``q1 − q0``."""
        return q1 - q0

    # ------------------------------------------------------------------ ordinary configurations
    def ordinary(self, name: str, x: Array) -> Mask:
        """``(...)`` bool: rows of state ``name`` ``(..., size)`` that a kernel may see — every entry finite (and,
        for a configuration of a floating base, a unit quaternion: :meth:`FloatingSpace.ordinary`)."""
        return np.asarray(np.isfinite(x).all(axis=-1))

    def check(self, name: str, x: Array) -> None:
        """Raises ``ValueError`` where a finite configuration is not one of the space (a floating base's
        quaternion of norm ≠ 1); a fixed base has none."""


class FloatingSpace(FixedSpace):
    """A free base and its joints: ``q = (p, quaternion wxyz, joints)``, ``v = (T_b, q̇)``, see :mod:`floating`."""

    kind = "floating"
    base_configuration = floating.BASE_CONFIGURATION_NAMES
    base_velocity = floating.BASE_VELOCITY_NAMES

    def describe(self, name: str) -> str:
        what = "7 base coordinates (p, quaternion wxyz)" if name in CONFIGURATIONS else "6 base components (ω, v)"
        return f"{what} + {self.dof} joints, floating base"

    def neutral(self) -> Array:
        """``(nq,)``: the base at the origin, unrotated ``(1, 0, 0, 0)``, the joints at 0."""
        return np.concatenate([[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0], np.zeros(self.dof)])

    def random_configuration(
        self, rng: np.random.Generator | int | None = None, shape: tuple[int, ...] = (), position_range: float = 1.0
    ) -> Array:
        """``shape + (nq,)``: the joints as :meth:`FixedSpace.random_configuration`, the base uniform in
        ``[−position_range, position_range]³`` with a uniformly random orientation."""
        rng, shape, position_range = self._random_arguments(rng, shape, position_range)
        q = self._joints(rng, shape)
        p = rng.uniform(-position_range, position_range, size=shape + (3,))
        return np.concatenate([p, floating.random_quaternions(rng, shape), q], axis=-1)

    def integrate(self, q: Array, v: Array, dt: Array) -> Array:
        """The base as ``H_b exp(T̂_b dt)`` on SE(3) (quaternions are never added), the joints ``q + q̇ dt``."""
        return floating.integrate(q, v, dt)

    def difference(self, q0: Array, q1: Array) -> Array:
        """The base's ``log(H_0⁻¹ H_1)`` (rotation angle ≤ π), the joints' ``q1 − q0``."""
        return floating.difference(q0, q1)

    def ordinary(self, name: str, x: Array) -> Mask:
        ok = np.asarray(np.isfinite(x).all(axis=-1))
        return ok & np.asarray(floating.unit_quaternions(x), dtype=bool) if name in CONFIGURATIONS else ok

    def check(self, name: str, x: Array) -> None:
        if name in CONFIGURATIONS:
            floating.check_quaternions(x, name)


class MimicSpace(FixedSpace):
    """The independent coordinates of a tree whose ``<mimic>`` joints follow others: ``q_full = G q + b``.

    ``full`` is the tree's own space (every joint independent), ``G`` ``(n_full, n)`` and ``b`` ``(n_full,)``."""

    kind = "mimic"

    def __init__(self, full: FixedSpace, G: Array, offset: Array, independent: Sequence[int]) -> None:
        if full.kind != "fixed":
            raise ValueError("mimic joints are supported on a fixed base only (mimic=True with floating=True is not)")
        idx = list(independent)
        super().__init__([full.joint_names[i] for i in idx], full.lower[idx], full.upper[idx])
        self.full, self.G, self.offset = full, G, offset

    def describe(self, name: str) -> str:
        return (
            f"one value per independent joint: {', '.join(self.joint_names)}; the robot has mimic joints "
            f"(mimic=True), which follow them"
        )

    # ------------------------------------------------------------------ the map to the full tree
    def to_full(self, q: Array) -> Array:
        """``q_full = G q + b``, ``(..., n) -> (..., n_full)``."""
        return q @ self.G.T + self.offset

    def rate_to_full(self, v: Array) -> Array:
        """``q̇_full = G q̇`` (or ``q̈``), ``(..., n) -> (..., n_full)``."""
        return v @ self.G.T

    def force(self, tau_full: Array) -> Array:
        """``τ = Gᵀ τ_full`` (virtual work), ``(..., n_full) -> (..., n)``: the transpose of :meth:`rate_to_full`."""
        return tau_full @ self.G


def ordinary_source(space: FixedSpace, args: Sequence[str], form: str = "loop", indent: str = "    ") -> list[str]:
    """Python source lines that ``return False`` unless the one configuration given as sequences ``args`` is
    ordinary (:meth:`FixedSpace.ordinary`), with the quaternion tolerance read from a variable ``qtol``: the
    rule of :meth:`FixedSpace.ordinary` written for the generated kernels (``form="loop"``: entry by entry, as
    numba compiles best) and for plain Python floats (``"sum"``: ``isfinite`` of each argument's sum, which is
    not finite if an entry is not, or if the sum overflows — a configuration the full path then takes)."""
    lines = []
    for a in args:
        if form == "sum":
            lines += [f"{indent}if not isfinite(sum({a})):", f"{indent}    return False"]
        else:
            lines += [
                f"{indent}for i in range({space.size(a)}):",
                f"{indent}    if not isfinite({a}[i]):",
                f"{indent}        return False",
            ]
    for a in args:
        if space.kind == "floating" and a in CONFIGURATIONS:
            lines += [
                f"{indent}if not abs(sqrt({a}[3] * {a}[3] + {a}[4] * {a}[4] + {a}[5] * {a}[5] + "
                f"{a}[6] * {a}[6]) - 1.0) <= qtol:",
                f"{indent}    return False",
            ]
    return lines


def pivots_source(nv: int, out: str = "out", indent: str = "    ") -> list[str]:
    """Source lines that ``return False`` unless every pivot of ABA's rows ``(q̈, D, scale)``, the array
    ``out`` of shape ``(3, nv)``, is regular: ``D_i > PIVOT_RTOL · scale_i``, the tolerance read from a variable
    ``rtol``."""
    return [
        f"{indent}for i in range({nv}):",
        f"{indent}    if not {out}[1, i] > rtol * {out}[2, i]:",
        f"{indent}        return False",
    ]


def check_pivots(robot, pivot: Array, scale: Array, what: str, rtol: float | None = None, count: bool = True) -> None:
    """The one check of the pivots of a factorisation of ``M``: ``pivot``, ``scale`` ``(..., nv)``; a pivot at or
    below ``rtol · scale`` is a coordinate that moves no mass. Raises
    :class:`liescrew.multibody.batch.SingularConfiguration` (a ``LinAlgError``) naming the first singular
    configuration's batch index and the coordinate the failure starts at: the deepest bad pivot (every
    factorisation of ``M`` runs from the leaves, ABA's and ``M = Lᵀ D L``: the ancestors' pivots follow from it,
    ``nan``). Rows whose scale is not finite (a non-finite input, made NaN by the state
    policy) are skipped. ``count``: say how many other configurations fail (``False`` where the arrays are a chunk
    of the batch). ``robot``: anything with a ``space`` and a ``name``. ``rtol``: default :data:`PIVOT_RTOL`, read
    at the call."""
    rtol = PIVOT_RTOL if rtol is None else rtol
    if pivot.ndim == 1 and all(d > rtol * c for d, c in zip(pivot.tolist(), scale.tolist())):
        return  # one configuration, regular: decided on Python floats (cheaper than NumPy for a few numbers)
    with np.errstate(invalid="ignore"):
        bad = ~(pivot > rtol * scale) & np.isfinite(scale)
    if not bad.any():
        return
    n = bad.shape[-1]
    rows = np.flatnonzero(bad.reshape(-1, n).any(axis=-1))
    row = int(rows[0])
    cols = np.nonzero(bad.reshape(-1, n)[row])[0]
    i = int(cols.max())
    d, c = float(pivot.reshape(-1, n)[row, i]), float(scale.reshape(-1, n)[row, i])
    if i < len(robot.space.base_velocity):
        detail = (
            f"the floating base of {robot.name!r} has a singular {what} ({d:.3g} in its 6x6 block): the robot has "
            "no mass or no rotational inertia"
        )
    else:
        detail = (
            f"{robot.space.coordinate_name(i)} moves no mass ({what} {d:.3g} along its axis, "
            f"{d / c if c else 0.0:.1e} of its scale {c:.3g})"
        )
    from liescrew.multibody.batch import SingularConfiguration

    lead = bad.shape[:-1]
    if not lead:
        raise SingularConfiguration("M(q) is singular: " + detail, 0)
    k = len(rows) - 1
    more = f" (and {k} other configuration{'s' if k > 1 else ''})" if count and k else ""
    at = tuple(int(x) for x in np.unravel_index(row, lead)) if len(lead) > 1 else row
    raise SingularConfiguration("M(q) is singular at configuration {at} of the batch" + more + ": " + detail, row, at)


def ordinary_function(space: FixedSpace, args: Sequence[str]):
    """``ordinary(*args, qtol) -> bool`` on Python sequences, from :func:`ordinary_source` (``form="sum"``)."""
    src = "\n".join(
        [f"def ordinary({', '.join([*args, 'qtol'])}):"] + ordinary_source(space, args, "sum") + ["    return True"]
    )
    scope: dict = {}
    exec(
        compile(src, "<liescrew.multibody.space.ordinary>", "exec"),
        {"isfinite": math.isfinite, "sqrt": math.sqrt},
        scope,
    )
    return scope["ordinary"]
