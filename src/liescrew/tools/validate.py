"""Term-by-term comparison with Pinocchio, the reference C++ library.

The one place where Pinocchio's conventions meet ours (``CONVENTIONS.md``): joints are matched **by name**
(Pinocchio orders a tree depth-first on its own), a continuous joint's coordinate becomes ``(cos θ, sin θ)``,
``crba``'s upper triangle is symmetrised. Only joint-space quantities are compared here, so no twist
reordering is needed. Pinocchio is imported lazily: the rest of liescrew never needs it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from liescrew.api.robot import Robot

TOLERANCE = 1e-9
# The Lagrangian C holds (n, n, n) arrays per state (8 n³ bytes: 1.7 MB at 60 dof, 1 GB at 500): above this many
# dof, compare() leaves out the Lagrangian C and the terms built on it (τ, q̈), with a note, unless asked.
LAGRANGE_MAX_DOF = 60
TERMS = ("M", "C", "N", "K", "P", "tau", "qdd", "qdd_residual")
METHODS = ("recursive", "lagrange")
# memory per state of a comparison (see state_bytes): at least this much whatever the robot (Python objects
# per state: Pinocchio's terms and the single-configuration results, ~16 small arrays and two dicts)
MIN_STATE_BYTES = 2048
# the exit status of `liescrew validate` when a robot could not be compared (ERROR), distinct from a FAIL (1)
EXIT_ERROR = 3


def state_bytes(nv: int, *, lagrange: bool = True) -> int:
    """The memory :func:`compare` holds per state (bytes), the estimate it refuses ``samples`` against before
    allocating (:func:`liescrew.multibody.checks.memory`): ``2048 + 8 (6 nv² + 16 nv)`` (M and C from Pinocchio, the batch
    and the single-configuration paths; the vectors), plus ``8 · 2 nv³`` with the Lagrangian C (its ``(nv, nv,
    nv)`` Christoffel symbols)."""
    return MIN_STATE_BYTES + 8 * (6 * nv * nv + 16 * nv) + (16 * nv**3 if lagrange else 0)


class PinocchioMissing(ImportError):
    pass


class PinocchioRefused(RuntimeError):
    """Pinocchio cannot build a model from the file: the robot is "not checked", with this reason."""


def import_pinocchio():
    try:
        import pinocchio
    except ImportError:
        raise PinocchioMissing(
            "Pinocchio is not installed; it is only needed to validate. Install the test extra: "
            'pip install -e ".[test]" (Pinocchio\'s PyPI package is `pin`)'
        ) from None
    return pinocchio


def relative_error(ours: np.ndarray, ref: np.ndarray) -> float:
    """``max|ours − ref| / max(1, max|ref|)``."""
    ours, ref = np.asarray(ours, dtype=float), np.asarray(ref, dtype=float)
    if ref.size == 0:
        return 0.0
    return float(np.abs(ours - ref).max() / max(1.0, float(np.abs(ref).max())))


class PinocchioModel:
    """A Pinocchio model of the same URDF, with ``q``/``v`` index maps to our joint order.

    A floating robot is compared with ``buildModelFromUrdf(path, JointModelFreeFlyer())``: Pinocchio's free flyer
    has ``q = (p, quaternion xyzw)`` and the base's body twist **linear first** ``(v, ω)`` (its wrench ``(f, m)``);
    ours is ``(p, quaternion wxyz)`` and ``(ω, v)``, so only the orders differ (:meth:`q`, :meth:`v`, :meth:`back`).
    """

    def __init__(self, robot: Robot, path: str | Path | None = None, gravity=None):
        """``gravity``: Pinocchio's own gravity vector (default the robot's); the comparison hands Pinocchio the
        vector the user asked for, so a robot that ignored it would disagree."""
        pin = import_pinocchio()
        self.pin = pin
        path = str(path or robot.urdf_path)
        try:
            if robot.floating:
                self.model = pin.buildModelFromUrdf(path, pin.JointModelFreeFlyer())
            else:
                self.model = pin.buildModelFromUrdf(path)
        except Exception as e:  # Pinocchio's own exceptions (RuntimeError, ValueError, …)
            raise PinocchioRefused(f"Pinocchio cannot load {path}: {type(e).__name__}: {e}") from None
        self.model.gravity.linear = np.asarray(robot.gravity if gravity is None else gravity, dtype=float)
        self.robot = robot
        if self.model.nv != robot.nv:
            raise ValueError(f"Pinocchio sees {self.model.nv} degrees of freedom, liescrew {robot.nv}")
        self.idx_q, self.idx_v, self.continuous = [], [], []
        for name in robot.joint_names:
            jid = self.model.getJointId(name)
            if jid >= self.model.njoints:
                raise ValueError(f"Pinocchio has no joint named {name!r}")
            j = self.model.joints[jid]
            self.idx_q.append(j.idx_q)
            self.idx_v.append(j.idx_v)
            self.continuous.append(j.nq == 2)
        o = 6 if robot.floating else 0
        # our velocity index k -> Pinocchio's: the base (ω, v) -> Pinocchio's (v, ω) at 3, 4, 5, 0, 1, 2
        self.idx_v = np.array(([3, 4, 5, 0, 1, 2] if o else []) + self.idx_v, dtype=int)
        self.idx_q = np.array(self.idx_q, dtype=int)
        self.continuous = np.array(self.continuous, dtype=bool)
        self.model.armature[self.idx_v[o:]] = robot.armature  # rotor inertias (see Robot.with_armature)
        self.data = self.model.createData()

    def q(self, q: np.ndarray) -> np.ndarray:
        """Our ``q`` (..., nq) → Pinocchio's ``q`` (..., nq_pin)."""
        q = np.asarray(q, dtype=float)
        out = np.zeros(q.shape[:-1] + (self.model.nq,))
        o = 0
        if self.robot.floating:  # (p, w, x, y, z) -> (p, x, y, z, w)
            out[..., :3], out[..., 3:6], out[..., 6] = q[..., :3], q[..., 4:7], q[..., 3]
            o = 7
        qj = q[..., o:]
        c, iq = self.continuous, self.idx_q
        out[..., iq[~c]] = qj[..., ~c]
        out[..., iq[c]], out[..., iq[c] + 1] = np.cos(qj[..., c]), np.sin(qj[..., c])
        return out

    def v(self, x: np.ndarray) -> np.ndarray:
        """A velocity-like vector (..., nv) in our order → Pinocchio's (base linear first, its joint order)."""
        x = np.asarray(x, dtype=float)
        out = np.zeros(x.shape[:-1] + (self.model.nv,))
        out[..., self.idx_v] = x
        return out

    def back(self, x: np.ndarray) -> np.ndarray:
        """Pinocchio's velocity-like vector (..., nv) → ours (inverse of :meth:`v`)."""
        return np.asarray(x, dtype=float)[..., self.idx_v]

    def q_back(self, q_pin: np.ndarray) -> np.ndarray:
        """Pinocchio's ``q`` → ours (a continuous joint's angle is ``atan2(sin, cos)``; quaternions as given)."""
        q_pin = np.asarray(q_pin, dtype=float)
        qj = np.empty(q_pin.shape[:-1] + (self.robot.dof,))
        c, iq = self.continuous, self.idx_q
        qj[..., ~c] = q_pin[..., iq[~c]]
        qj[..., c] = np.arctan2(q_pin[..., iq[c] + 1], q_pin[..., iq[c]])
        if not self.robot.floating:
            return qj
        base = np.concatenate([q_pin[..., :3], q_pin[..., 6:7], q_pin[..., 3:6]], axis=-1)
        return np.concatenate([base, qj], axis=-1)

    def terms(self, q, qd, qdd, tau) -> dict[str, np.ndarray]:
        """Every term at one state, in our joint order."""
        pin, model, data = self.pin, self.model, self.data
        pq, pv, pa, pt = self.q(q), self.v(qd), self.v(qdd), self.v(tau)
        iv = self.idx_v
        M = pin.crba(model, data, pq).copy()
        M = np.triu(M) + np.triu(M, 1).T
        return {
            "M": M[np.ix_(iv, iv)],
            "C": pin.computeCoriolisMatrix(model, data, pq, pv).copy()[np.ix_(iv, iv)],
            "N": pin.computeGeneralizedGravity(model, data, pq).copy()[iv],
            "K": np.array(pin.computeKineticEnergy(model, data, pq, pv)),
            "P": np.array(pin.computePotentialEnergy(model, data, pq)),
            "tau": pin.rnea(model, data, pq, pv, pa).copy()[iv],
            "qdd": pin.aba(model, data, pq, pv, pt).copy()[iv],
        }


def _sized(x, n: int, name: str, meaning: str, other: int | None = None, hint: str = "") -> np.ndarray:
    """``x`` with exactly ``n`` values on its last axis (no broadcasting of a 1-value array, no dropped extra);
    ``hint`` is added when ``x`` has the other side's size ``other`` (given in the wrong convention)."""
    from liescrew.multibody import checks

    try:
        return checks.size(x, n, name, meaning)
    except ValueError as e:
        given = np.shape(x)[-1:] if np.ndim(x) else ()
        if other is not None and other != n and given == (other,):
            raise ValueError(f"{e}: {hint}") from None
        raise


def to_pinocchio(robot: Robot, q, v=None, path: str | Path | None = None):
    """Our ``(q, v)`` → Pinocchio's ``(q_pin, v_pin)`` for the model ``buildModelFromUrdf(path)`` (fixed base) or
    ``buildModelFromUrdf(path, JointModelFreeFlyer())`` (floating): quaternion ``wxyz → xyzw``, base twist
    ``(ω, v) → (v, ω)`` (both local), continuous joints ``θ → (cos θ, sin θ)``, joints in Pinocchio's order.
    Leading batch axes are kept; ``v_pin`` is ``None`` when ``v`` is. (Any velocity-like vector — ``q̈``, ``τ`` —
    maps as ``v``.) ``q`` must have ``robot.nq`` values on its last axis and ``v`` ``robot.nv``, else
    ``ValueError`` naming the argument, both sizes and Pinocchio's (a 1-value ``v`` is not broadcast)."""
    ref = PinocchioModel(robot, path)
    q = _sized(
        q,
        robot.nq,
        "q",
        f"liescrew's q of {robot.name!r}: nq = {robot.nq}; Pinocchio's has nq = {ref.model.nq}",
        ref.model.nq,
        "that is Pinocchio's size: convert it with from_pinocchio",
    )
    if v is not None:
        v = _sized(v, robot.nv, "v", f"liescrew's velocity of {robot.name!r}: nv = {robot.nv}")
    return ref.q(q), (None if v is None else ref.v(v))


def from_pinocchio(robot: Robot, q_pin, v_pin=None, path: str | Path | None = None):
    """Pinocchio's ``(q_pin, v_pin)`` → our ``(q, v)``, the inverse of :func:`to_pinocchio`. ``q_pin`` must have
    Pinocchio's ``nq`` values (a continuous joint takes two: ``cos θ, sin θ``) and ``v_pin`` its ``nv``, else
    ``ValueError`` naming the argument and both sizes."""
    ref = PinocchioModel(robot, path)
    q_pin = _sized(
        q_pin,
        ref.model.nq,
        "q_pin",
        f"Pinocchio's q of {robot.name!r}: nq = {ref.model.nq}, a "
        f"continuous joint as (cos θ, sin θ); liescrew's has nq = {robot.nq}",
        robot.nq,
        "that is liescrew's size: convert it with to_pinocchio",
    )
    if v_pin is not None:
        v_pin = _sized(v_pin, ref.model.nv, "v_pin", f"Pinocchio's velocity of {robot.name!r}: nv = {ref.model.nv}")
    return ref.q_back(q_pin), (None if v_pin is None else ref.back(v_pin))


def random_states(robot: Robot, samples: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``samples`` random ``(q, q̇, q̈)``, ``(samples, nq)``, ``(samples, nv)`` twice: joints within finite limits
    (else ±π), a floating base anywhere in the unit cube, any orientation (``Robot.random_configuration``)."""
    rng = np.random.default_rng(seed)
    if not robot.floating:  # fixed base: uniform within the limits, the draw the recorded reports were made with
        n = robot.dof
        lo = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
        hi = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
        q = rng.uniform(lo, hi, size=(samples, n))
        return q, rng.normal(size=(samples, n)), rng.normal(size=(samples, n))
    q = robot.random_configuration(rng, (samples,))
    return q, rng.normal(size=(samples, robot.nv)), rng.normal(size=(samples, robot.nv))


@dataclass
class Report:
    """The worst relative error of each term over the states tried."""

    name: str
    urdf: str
    dof: int
    samples: int
    errors: dict[str, float] = field(default_factory=dict)
    tolerance: float = TOLERANCE
    seconds: float = 0.0
    reason: str | None = None  # why the robot was not checked at all
    note: str | None = None  # what was left out of an otherwise checked robot
    term_tolerance: dict[str, float] = field(default_factory=dict)  # where a term's bound is wider (see compare)
    warnings: list[str] = field(default_factory=list)  # the URDF's warnings (physically impossible inertias)
    error: str | None = None  # why the comparison could not run (ERROR): never a verdict on the dynamics

    def tolerance_of(self, term: str) -> float:
        return max(self.tolerance, self.term_tolerance.get(term, 0.0))

    @property
    def status(self) -> str:
        """``"PASS"``; ``"FAIL"``: a term disagrees with Pinocchio; ``"ERROR"``: the comparison could not run
        (:attr:`error` says why: memory, the cache, a bug — nothing about the dynamics); ``"NOT CHECKED"``: the
        file cannot be compared (:attr:`reason`)."""
        if self.reason is not None:
            return "NOT CHECKED"
        if self.error is not None:
            return "ERROR"
        return "PASS" if all(e <= self.tolerance_of(t) for t, e in self.errors.items()) else "FAIL"

    @property
    def passed(self) -> bool:
        return self.status == "PASS"

    def as_dict(self) -> dict:
        d = {
            "name": self.name,
            "urdf": self.urdf,
            "dof": self.dof,
            "errors": self.errors,
            "passed": self.passed,
            "status": self.status,
            "samples": self.samples,
            "tolerance": self.tolerance,
            "seconds": round(self.seconds, 3),
        }
        if self.reason is not None:
            d["reason"] = self.reason
        if self.note is not None:
            d["note"] = self.note
        if self.term_tolerance:
            d["term_tolerance"] = self.term_tolerance
        if self.warnings:
            d["warnings"] = self.warnings
        if self.error is not None:
            d["error"] = self.error
        return d


def compare(
    path: str | Path,
    samples: int = 20,
    seed: int = 0,
    tolerance: float = TOLERANCE,
    methods: tuple[str, ...] = METHODS,
    name: str | None = None,
    gravity=(0.0, 0.0, -9.81),
    *,
    floating: bool = False,
    backend: str = "compiled",
    lagrange_max_dof: int = LAGRANGE_MAX_DOF,
) -> Report:
    """Compares every term of every method with Pinocchio on ``samples`` random states of a URDF.

    Keys of ``Report.errors``: ``"M"``, ``"C"``, ``"N"``, ``"K"``, ``"P"``, ``"tau"`` (RNEA), ``"qdd"`` (ABA) and
    ``"qdd_residual"`` for the default (recursive) methods, and the same with ``":lagrange"`` for the text's path.

    Forward dynamics solves with ``M``, so no double-precision implementation can match another's ``q̈``
    better than about ``n κ(M) ε``: ``"qdd"`` is held to ``max(tolerance, n κ(M) ε)`` (``term_tolerance``; the
    same as ``tolerance`` for well-conditioned robots), and ``"qdd_residual"`` — Pinocchio's own equation of
    motion at our ``q̈``, ``|M_pin q̈ + b_pin − τ| / max(1, |τ|)`` — is held to ``tolerance`` whatever ``κ``.
    A robot whose ``M`` is singular (a joint that moves no mass) is compared on everything but ``q̈``. Above
    ``lagrange_max_dof`` dof (0: no limit) the Lagrangian ``C``, ``τ`` and ``q̈`` are left out, with a note.
    The URDF's warnings (physically impossible inertias) are kept in ``Report.warnings``.

    ``floating=True`` loads the robot with a free base and compares with Pinocchio's free-flyer model (all the
    terms, base block included, after the mapping of :class:`PinocchioModel`).

    ``backend`` (see :mod:`liescrew.codegen.compiled`) runs the recursive terms; each is computed both for the whole
    batch of states at once and one configuration at a time (the two paths of every backend), and the worse
    of the two errors is reported.
    """
    from liescrew.multibody import checks

    samples, seed, tolerance = _arguments(samples, seed, tolerance)
    t0 = time.perf_counter()
    robot, urdf_warnings = _load(path, gravity=gravity, floating=floating, backend=backend)
    big_lagrange = "lagrange" in methods and not 0 < lagrange_max_dof < robot.nv
    need = samples * state_bytes(robot.nv, lagrange=big_lagrange)
    checks.memory(need, "samples", f"{samples} states of {robot.name!r} ({robot.nv} dof)")
    ref = PinocchioModel(robot, path, gravity=gravity)
    states = random_states(robot, samples, seed)
    pins, bias, taus, kappa = _reference(ref, *states)
    report = Report(name or robot.name, str(path), robot.nv, samples, tolerance=tolerance, warnings=urdf_warnings)
    if robot.nv == 0:
        report.reason = "no moving joint: nothing to compare"
        report.seconds = time.perf_counter() - t0
        return report
    bound = robot.nv * kappa * np.finfo(float).eps
    notes: list[str] = []
    for method in methods:
        big = method == "lagrange" and 0 < lagrange_max_dof < robot.nv
        if big:
            notes.append(
                f"Lagrangian C, τ, q̈ not compared: {robot.nv} dof > {lagrange_max_dof} "
                f"(O(n³) memory; --lagrange-max-dof 0 compares them)"
            )
        ours = _ours(robot, method, big, *states, taus, pins, notes)
        _score(report, ours, pins, bias, taus, "" if method == "recursive" else f":{method}", bound)
    report.note = "; ".join(notes) or None
    report.seconds = time.perf_counter() - t0
    return report


def _arguments(samples: int, seed: int, tolerance: float) -> tuple[int, int, float]:
    """:func:`compare`'s ``samples``, ``seed`` and ``tolerance`` checked, and the states' memory at the least
    (:data:`MIN_STATE_BYTES` each) refused before the robot is loaded."""
    from liescrew.multibody import checks

    samples = checks.count(samples, "samples", what="states")
    seed = checks.seed(seed)
    tolerance = checks.tolerance(tolerance)
    checks.memory(samples * MIN_STATE_BYTES, "samples", f"{samples} states")
    return samples, seed, tolerance


def _load(path: str | Path, *, gravity, floating: bool, backend: str) -> tuple[Robot, list[str]]:
    """The robot of a URDF and the texts of its :class:`~liescrew.errors.URDFWarning`\\ s, caught for the report
    (every other warning is given again as it came)."""
    import warnings

    from liescrew.errors import URDFWarning

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", URDFWarning)
        robot = Robot.from_urdf(path, gravity=gravity, floating=floating, backend=backend)
    for w in caught:
        if not issubclass(w.category, URDFWarning):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return robot, [str(w.message) for w in caught if issubclass(w.category, URDFWarning)]


def _reference(
    ref: PinocchioModel, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray
) -> tuple[list[dict], list[np.ndarray], np.ndarray, float]:
    """Pinocchio's side, state by state: ``(its terms, its bias C q̇ + N (nv,), τ (samples, nv), the largest
    condition number of M)``. τ comes from Pinocchio's RNEA at ``(q, q̇, q̈)``, so that the forward-dynamics check
    solves for accelerations of a real size."""
    pin_, model, data = ref.pin, ref.model, ref.data
    pins, bias, kappa = [], [], 0.0
    taus = np.empty_like(qd)
    for s in range(len(q)):
        pq, pv = ref.q(q[s]), ref.v(qd[s])
        taus[s] = pin_.rnea(model, data, pq, pv, ref.v(qdd[s]))[ref.idx_v]
        pins.append(ref.terms(q[s], qd[s], qdd[s], taus[s]))
        bias.append(pin_.rnea(model, data, pq, pv, np.zeros(model.nv))[ref.idx_v])  # C q̇ + N
        kappa = max(kappa, float(np.linalg.cond(pins[-1]["M"])) if qd.shape[1] else 1.0)
    return pins, bias, taus, kappa


def _terms(robot: Robot, method: str, big: bool, q, qd, qdd, taus, notes: list[str]) -> dict[str, np.ndarray]:
    """Our terms by ``method`` at one configuration or a batch; ``big``: without the Lagrangian C, τ and q̈. A
    singular M leaves q̈ out, with one note in ``notes``."""
    out = {
        "M": robot.mass_matrix(q, method=method),
        "N": robot.gravity_vector(q, method=method),
        "K": robot.kinetic_energy(q, qd, method=method),
        "P": robot.potential_energy(q),
    }
    if not big:
        out["C"] = robot.coriolis_matrix(q, qd, method=method)
        out["tau"] = robot.inverse_dynamics(q, qd, qdd, method=method)
        try:
            out["qdd"] = robot.forward_dynamics(q, qd, taus, method=method)
        except np.linalg.LinAlgError as e:
            if not any(n.startswith("q̈ not compared") for n in notes):
                notes.append(f"q̈ not compared: {e}")
    return out


def _ours(robot: Robot, method: str, big: bool, q, qd, qdd, taus, pins: list[dict], notes: list[str]) -> dict:
    """Our terms by ``method`` for the batch of states. The recursive method also runs one configuration at a time
    (the other path of every backend), and each state keeps the entry further from Pinocchio."""
    ours = _terms(robot, method, big, q, qd, qdd, taus, notes)
    if method != "recursive":
        return ours
    one = [_terms(robot, method, big, q[s], qd[s], qdd[s], taus[s], notes) for s in range(len(q))]
    for term in list(ours):
        ours[term] = np.array(ours[term], dtype=float)
        for s in range(len(q)):
            if term in one[s] and relative_error(one[s][term], pins[s][term]) > relative_error(
                ours[term][s], pins[s][term]
            ):
                ours[term][s] = one[s][term]
    return ours


def _score(
    report: Report, ours: dict, pins: list[dict], bias: list[np.ndarray], taus: np.ndarray, suffix: str, bound: float
) -> None:
    """Writes one method's worst errors into ``report.errors`` (keys ``term + suffix``): P for the recursive
    method only, q̈ and its residual where q̈ was computed; q̈'s bound ``n κ(M) ε`` into ``report.term_tolerance``
    where it is wider than the tolerance."""
    for term in TERMS:
        if (term == "P" and suffix) or ("qdd" if term.startswith("qdd") else term) not in ours:
            continue
        if term == "qdd_residual":
            res = [pins[s]["M"] @ ours["qdd"][s] + bias[s] - taus[s] for s in range(len(taus))]
            err = max(
                float(np.abs(r).max(initial=0.0)) / max(1.0, float(np.abs(t).max(initial=0.0)))
                for r, t in zip(res, taus)
            )
        else:
            err = max(relative_error(ours[term][s], pins[s][term]) for s in range(len(taus)))
        report.errors[term + suffix] = err
        if term == "qdd" and bound > report.tolerance:
            report.term_tolerance[term + suffix] = bound


def check(
    name: str,
    path: str | Path,
    samples: int = 20,
    seed: int = 0,
    tolerance: float = TOLERANCE,
    methods: tuple[str, ...] = METHODS,
    floating: bool = False,
    backend: str = "compiled",
    lagrange_max_dof: int = LAGRANGE_MAX_DOF,
) -> Report:
    """:func:`compare`, but a robot that cannot be checked comes back with its ``reason`` instead of raising."""
    from liescrew.errors import URDFError

    t0 = time.perf_counter()
    error = reason = None
    try:
        return compare(
            path,
            samples=samples,
            seed=seed,
            tolerance=tolerance,
            methods=methods,
            name=name,
            floating=floating,
            backend=backend,
            lagrange_max_dof=lagrange_max_dof,
        )
    except PinocchioMissing:
        raise
    except (FileNotFoundError, URDFError, PinocchioRefused) as e:  # the file's defect, named: not checked
        reason = str(e)
    except MemoryError:  # could not run: never a verdict on the dynamics
        error = (
            f"out of memory comparing {samples} states (MemoryError): use fewer samples "
            f"(an estimate: {state_bytes(0):,} bytes per state and more with the dof)"
        )
    except Exception as e:  # could not run (the cache, a bug, …): an ERROR, never a FAIL nor "not checked"
        error = f"could not run: {type(e).__name__}: {e}"
    dof = 0
    try:
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            dof = Robot.from_urdf(path, floating=floating).nv
    except Exception:
        pass
    return Report(
        name, str(path), dof, 0, tolerance=tolerance, seconds=time.perf_counter() - t0, reason=reason, error=error
    )


def cpu_name() -> str:
    """The CPU's model name (``/proc/cpuinfo``), for the benchmarks' reports: speed depends on it."""
    import platform

    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def environment() -> dict:
    """Versions, machine and date, for reports."""
    import datetime
    import platform

    from liescrew._version import __version__

    try:
        pin_version = import_pinocchio().__version__
    except PinocchioMissing:
        pin_version = "not installed"
    return {
        "liescrew": __version__,
        "pinocchio": pin_version,
        "numpy": np.__version__,
        "python": platform.python_version(),
        "machine": f"{platform.machine()} {platform.system()} {platform.release()}",
        "date": datetime.datetime.now().strftime("%Y-%m-%d %H:%M:%S"),
    }


def markdown(reports: list[Report], env: dict | None = None, title: str = "liescrew vs Pinocchio") -> str:
    """A Markdown table: per robot, the worst relative error of each term, the verdict, states tried, time."""
    env = environment() if env is None else env
    terms = []
    for r in reports:
        terms += [t for t in r.errors if t not in terms]
    lines = [
        f"# {title}",
        "",
        "Worst relative error `max|ours − pin| / max(1, max|pin|)` per term over random states; "
        "`:lagrange` marks the text's path, the others are the default recursive algorithms.",
        "",
        ", ".join(f"{k} {v}" for k, v in env.items()),
        "",
        "| robot | dof | " + " | ".join(terms) + " | tolerance | states | time (s) | verdict |",
        "|---|---|" + "---|" * len(terms) + "---|---|---|---|",
    ]
    for r in reports:
        if r.reason is not None:
            lines.append(
                f"| {r.name} | {r.dof} | "
                + " | ".join("–" for _ in terms)
                + f" | {r.tolerance:g} | 0 | {r.seconds:.2f} | not checked: {r.reason.replace('|', '/')} |"
            )
            continue
        cells = [f"{r.errors[t]:.1e}" if t in r.errors else "–" for t in terms]
        verdict = {"PASS": "pass", "FAIL": "FAIL", "ERROR": f"ERROR: {r.error}"}[r.status]
        if r.term_tolerance:
            verdict += " (q̈ held to n κ(M) ε = " + ", ".join(f"{v:.1e}" for v in r.term_tolerance.values()) + ")"
        if r.note:
            verdict += f"; {r.note}"
        lines.append(
            f"| {r.name} | {r.dof} | " + " | ".join(cells) + f" | {r.tolerance:g} | {r.samples} | "
            f"{r.seconds:.2f} | {verdict.replace('|', '/')} |"
        )
    lines += ["", summary(reports) + "."]
    return "\n".join(lines) + "\n"


def summary(reports: list[Report]) -> str:
    """``"4 robots: 3 pass, 1 fail, 0 not checked"`` (and ``", 1 error"`` after ``fail`` when a robot could not be
    compared)."""
    count = {s: sum(r.status == s for r in reports) for s in ("PASS", "FAIL", "ERROR", "NOT CHECKED")}
    error = f", {count['ERROR']} error" if count["ERROR"] else ""
    return (
        f"{len(reports)} robots: {count['PASS']} pass, {count['FAIL']} fail{error}, {count['NOT CHECKED']} not checked"
    )


def figure(reports: list[Report], path: str | Path) -> None:
    """Error per robot and term on a log axis (matplotlib)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    checked = [r for r in reports if r.reason is None and r.errors]
    terms = []
    for r in checked:
        terms += [t for t in r.errors if t not in terms]
    fig, ax = plt.subplots(figsize=(max(6.0, 0.45 * len(checked) + 2), 4.5))
    for k, t in enumerate(terms):
        xs = [i + (k - len(terms) / 2) * 0.6 / max(1, len(terms)) for i, r in enumerate(checked) if t in r.errors]
        ys = [max(r.errors[t], 1e-20) for r in checked if t in r.errors]
        ax.scatter(xs, ys, s=14, label=t, marker="o" if ":" not in t else "x")
    if checked:
        ax.axhline(checked[0].tolerance, color="k", ls="--", lw=1, label="tolerance")
    ax.set_yscale("log")
    ax.set_xticks(range(len(checked)))
    ax.set_xticklabels([r.name for r in checked], rotation=60, ha="right", fontsize=7)
    ax.set_ylabel("worst relative error vs Pinocchio")
    ax.legend(fontsize=6, ncol=2, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
