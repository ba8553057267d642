"""The terms: one declared row per public quantity of :class:`liescrew.Robot` (:data:`TERMS`).

A row says, for one ``Robot`` method that computes a quantity from states (``M``, ``C``, ``N``, τ, q̈, their
derivatives, ``K``, ``P``, Jacobians, frame and operational-space terms, contact terms, the parts of τ):

- ``method``, its ``states`` (name and kind, in order) and its other arguments (``options``);
- ``shape``: one configuration's output (:func:`shape`);
- ``kernel``: the generated kernel that computes it (``liescrew.codegen.compiled.KERNELS``), with ``function``
  (the batch-last algorithm the kernel is traced from), ``kernel_shape`` (its output, where it is not ``shape``),
  ``checks`` (what its one-configuration shortcut checks of that output before it stands as the answer,
  ``compiled._checks_source``), ``estimate`` (the generated code's size from the tree, ``(per body, per
  ancestor pair)`` assignments, ``compiled.ESTIMATE``), ``rows_lines`` (the rows form's lines per body,
  ``compiled.ROWS_LINES_PER_BODY``) and ``rows_limit`` (the program size above which its batches run the generic
  kernels, ``compiled.MAX_ROWS_OPS``);
- or ``task``: ``(kind, term)`` of a task kernel, one per link, task or contact set (``compiled.TASK_KINDS``;
  ``term`` is the first entry of its key, ``None`` for a contact set), whose function, estimate, rows' lines and
  checks are the kind's (:data:`KINDS`);
- ``shortcut``: whether the method has a one-configuration shortcut (the state policy tries it first);
- ``mimic``: how a :class:`liescrew.api.mimic.MimicRobot` computes it (a rule of ``mimic.RULES``;
  ``"definition"``: the method's own body holds in the reduced coordinates; ``"own"``: the mimic robot defines
  it itself);
- ``symbol``: its short name (``backend_status``, ``served_by``, the sweeps' ``terms=``), ``sweep``: whether a
  sweep computes it, ``validate``: its name in ``liescrew validate``'s report, ``jax``: whether
  :func:`liescrew.codegen.jax.functions` has a function of the same name, ``standalone``: whether
  ``liescrew compile --python`` writes one.

Today each of these facts is also written in the table of the module that uses it (``tests/test_terms.py``
checks that the two agree, row by row); the next step is to derive those tables from this one.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import NamedTuple

from liescrew.algorithms import aba, contacts, coriolis, crba, derivatives, rnea, taskspace


class State(NamedTuple):
    """A state argument: its name and its kind — ``"configuration"`` (a point of the configuration space, size
    ``nq``), ``"velocity"`` (a tangent vector, size ``nv``: ``q̇``, ``q̈``) or ``"force"`` (a cotangent vector, size
    ``nv``: ``τ``)."""

    name: str
    kind: str


Q = State("q", "configuration")
QD = State("qd", "velocity")
QDD = State("qdd", "velocity")
TAU = State("tau", "force")

#: an output's shape: entries are numbers or sizes — ``"nv"``, ``"m"`` (a contact set's rows), ``"6k"`` (six rows
#: per link of a task), ``"p"`` (the inertial parameters' count); a tuple of shapes for a tuple of outputs
Shape = tuple
Mimic = str | tuple

#: the sizes a shape may name, besides ``nv``
SIZES = ("nv", "m", "k", "p")


class Term(NamedTuple):
    """One public quantity (the module docs say what each field holds)."""

    method: str
    states: tuple[State, ...]
    options: tuple[str, ...]
    shape: Shape
    mimic: Mimic
    kernel: str | None = None
    function: Callable | None = None
    kernel_shape: Shape | None = None
    task: tuple[str, str | None] | None = None
    checks: tuple[str, ...] = ()
    shortcut: bool = False
    estimate: tuple[int, int] | None = None
    rows_lines: int | None = None
    rows_limit: int | None = None
    symbol: str | None = None
    sweep: bool = False
    validate: str | None = None
    jax: bool = False
    standalone: bool = False


class Kind(NamedTuple):
    """A kind of task kernel (one kernel per key: a link and frame, a stacked task, a contact set): the
    batch-last function it is traced from, its size estimate ``(per body, 0)``, the rows form's lines per body,
    the checks of its shortcut."""

    function: Callable
    estimate: tuple[int, int]
    rows_lines: int
    checks: tuple[str, ...]


KINDS: dict[str, Kind] = {
    "link": Kind(taskspace.link_kernel, (20, 0), 300, ()),
    "operational": Kind(taskspace.operational_kernel, (60, 0), 300, ("mass pivots", "task regular")),
    "constrained": Kind(contacts.constrained_kernel, (150, 0), 300, ("mass pivots", "contacts regular")),
}

PARTS = ("t", "wrenches", "wrench_frame", "friction", "friction_smoothing", "torque_other")
PART_DERIVATIVES = ("friction", "friction_smoothing", "wrenches", "wrench_frame")
LINK, TASK, CONTACTS = ("link", "frame"), ("links", "frame", "damping"), ("contacts",)

# fmt: off
TERMS: tuple[Term, ...] = (
    # ---------------------------------------------------------------- the equation of motion and its derivatives
    Term("mass_matrix", (Q,), ("method",), ("nv", "nv"), "matrix", kernel="crba", function=crba.crba,
         shortcut=True, estimate=(10, 6), rows_lines=150, symbol="M", sweep=True, validate="M", jax=True,
         standalone=True),
    Term("coriolis_matrix", (Q, QD), ("method",), ("nv", "nv"), "matrix", kernel="coriolis",
         function=coriolis.coriolis, shortcut=True, estimate=(20, 25), rows_lines=370, symbol="C", sweep=True,
         validate="C", jax=True, standalone=True),
    Term("gravity_vector", (Q,), ("method",), ("nv",), "force", kernel="gravity", function=rnea.gravity,
         shortcut=True, estimate=(15, 0), rows_lines=70, symbol="N", sweep=True, validate="N", jax=True,
         standalone=True),
    Term("inverse_dynamics", (Q, QD, QDD), ("method", "parts"), ("nv",), "own", kernel="rnea",
         function=rnea.rnea, shortcut=True, estimate=(50, 0), rows_lines=220, symbol="ID", sweep=True,
         validate="tau", jax=True, standalone=True),
    Term("forward_dynamics", (Q, QD, TAU), ("method", "parts"), ("nv",), "own", kernel="aba",
         function=aba.articulated, kernel_shape=(3, "nv"), checks=("articulated pivots",), shortcut=True,
         estimate=(200, 0), rows_lines=350, symbol="FD", sweep=True, validate="qdd", jax=True, standalone=True),
    Term("inverse_dynamics_derivatives", (Q, QD, QDD), PART_DERIVATIVES, (("nv", "nv"), ("nv", "nv")),
         ("matrix", "matrix"), kernel="rnea_derivatives", function=derivatives.rnea_derivatives,
         kernel_shape=(2, "nv", "nv"), estimate=(100, 30), rows_lines=630, rows_limit=40_000, symbol="dID",
         jax=True),
    Term("forward_dynamics_derivatives", (Q, QD, TAU), PART_DERIVATIVES, (("nv", "nv"),) * 3, "definition"),
    Term("kinetic_energy", (Q, QD), ("method",), (), "same", symbol="K", sweep=True, validate="K", jax=True),
    Term("potential_energy", (Q,), (), (), "same", symbol="P", sweep=True, validate="P", jax=True),
    Term("christoffel_symbols", (Q,), (), ("nv", "nv", "nv"), "cube"),
    Term("mass_matrix_derivative", (Q,), (), ("nv", "nv", "nv"), "cube"),
    Term("inverse_mass_matrix", (Q,), (), ("nv", "nv"), "own"),
    Term("regressor", (Q, QD, QDD), ("friction",), ("nv", "p"), "rows"),
    # ---------------------------------------------------------------- the parts of τ
    Term("friction_torque", (QD,), ("smoothing",), ("nv",), "force"),
    Term("external_torque", (Q, QD), PARTS, ("nv",), "own"),
    # ---------------------------------------------------------------- poses, Jacobians, momentum
    Term("link_pose", (Q,), ("link",), (4, 4), "same"),
    Term("jacobian", (Q,), LINK, (6, "nv"), "columns"),
    Term("center_of_mass", (Q,), (), (3,), "same"),
    Term("com_jacobian", (Q,), (), (3, "nv"), "columns"),
    Term("spatial_momentum", (Q, QD), (), (6,), "same"),
    Term("centroidal_momentum_matrix", (Q,), (), (6, "nv"), "columns"),
    Term("centroidal_momentum_bias", (Q, QD), (), (6,), "same"),
    # ---------------------------------------------------------------- frame terms (task kernels of kind "link")
    Term("frame_velocity", (Q, QD), LINK, (6,), "same", task=("link", "velocity"), shortcut=True),
    Term("frame_acceleration", (Q, QD, QDD), LINK + ("kind",), (6,), "same", task=("link", "acceleration"),
         shortcut=True),
    Term("jacobian_derivative", (Q, QD), LINK, (6, "nv"), "columns", task=("link", "jacobian_derivative"),
         shortcut=True),
    Term("frame_bias_acceleration", (Q, QD), LINK, (6,), "same", task=("link", "bias"), shortcut=True),
    # ---------------------------------------------------------------- operational space (kind "operational")
    Term("operational_space_inertia", (Q,), TASK, ("6k", "6k"), "own", task=("operational", "inertia"),
         shortcut=True),
    Term("dynamically_consistent_inverse", (Q,), TASK, ("nv", "6k"), "own",
         task=("operational", "inverse"), shortcut=True),
    Term("operational_space_bias", (Q, QD), TASK, ("6k",), "own", task=("operational", "bias"), shortcut=True),
    Term("operational_space_gravity", (Q,), TASK, ("6k",), "own", task=("operational", "gravity"), shortcut=True),
    # ---------------------------------------------------------------- contacts (kind "constrained", per contact set)
    Term("constrained_forward_dynamics", (Q, QD, TAU), CONTACTS + ("baumgarte", "rtol"), (("nv",), ("m",)), "own",
         task=("constrained", None), shortcut=True),
    Term("impulse_dynamics", (Q, QD), CONTACTS + ("restitution", "rtol"), (("nv",), ("m",)), "own"),
)
# fmt: on

#: the rows by method name
BY_METHOD: dict[str, Term] = {t.method: t for t in TERMS}


def shape(term: Term, nv: int, m: int = 0, k: int = 0, p: int = 0, which: Shape | None = None) -> tuple:
    """``term``'s output shape for one configuration (``which``: another shape of it, e.g. ``kernel_shape``) with
    the sizes ``nv``, ``m`` (a contact set's rows), ``k`` (a task's links), ``p`` (the inertial parameters);
    a tuple of shapes for a method that returns a tuple."""
    sizes: Mapping[str, int] = {"nv": nv, "m": m, "k": k, "p": p}
    out = term.shape if which is None else which
    if out and isinstance(out[0], tuple):
        return tuple(shape(term, nv, m, k, p, part) for part in out)
    return tuple(_size(entry, sizes) for entry in out)


def _size(entry: int | str, sizes: Mapping[str, int]) -> int:
    if isinstance(entry, int):
        return entry
    name = entry.lstrip("0123456789")  # "6k": 6 times k
    return int(entry[: len(entry) - len(name)] or 1) * sizes[name]
