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

from .model import Robot

TOLERANCE = 1e-9
TERMS = ("M", "C", "N", "K", "P", "tau", "qdd")
METHODS = ("recursive", "lagrange")


class PinocchioMissing(ImportError):
    pass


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
    """A Pinocchio model of the same URDF, with ``q``/``v`` index maps to our joint order."""

    def __init__(self, robot: Robot, path: str | Path | None = None):
        pin = import_pinocchio()
        self.pin = pin
        path = str(path or robot.urdf_path)
        self.model = pin.buildModelFromUrdf(path)
        self.model.gravity.linear = np.asarray(robot.gravity, dtype=float)
        self.data = self.model.createData()
        self.robot = robot
        if self.model.nv != robot.dof:
            raise ValueError(f"Pinocchio sees {self.model.nv} degrees of freedom, liescrew {robot.dof}")
        self.idx_q, self.idx_v, self.continuous = [], [], []
        for name, kind in zip(robot.joint_names, robot.joint_types):
            jid = self.model.getJointId(name)
            if jid >= self.model.njoints:
                raise ValueError(f"Pinocchio has no joint named {name!r}")
            j = self.model.joints[jid]
            self.idx_q.append(j.idx_q)
            self.idx_v.append(j.idx_v)
            self.continuous.append(j.nq == 2)
        self.idx_v = np.array(self.idx_v, dtype=int)

    def q(self, q: np.ndarray) -> np.ndarray:
        """Our ``q`` (n,) → Pinocchio's ``q`` (nq,)."""
        out = np.zeros(self.model.nq)
        for k, (iq, cont) in enumerate(zip(self.idx_q, self.continuous)):
            if cont:
                out[iq], out[iq + 1] = np.cos(q[k]), np.sin(q[k])
            else:
                out[iq] = q[k]
        return out

    def v(self, x: np.ndarray) -> np.ndarray:
        """A vector in our joint order → Pinocchio's velocity order."""
        out = np.zeros(self.model.nv)
        out[self.idx_v] = x
        return out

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


def random_states(robot: Robot, samples: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``samples`` random ``(q, q̇, q̈)``, each ``(samples, n)``: ``q`` within finite limits (else ±π)."""
    rng = np.random.default_rng(seed)
    n = robot.dof
    lo = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
    q = rng.uniform(lo, hi, size=(samples, n))
    return q, rng.normal(size=(samples, n)), rng.normal(size=(samples, n))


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
    reason: str | None = None

    @property
    def passed(self) -> bool:
        return self.reason is None and all(e <= self.tolerance for e in self.errors.values())

    def as_dict(self) -> dict:
        d = {"name": self.name, "urdf": self.urdf, "dof": self.dof, "errors": self.errors,
             "passed": self.passed, "samples": self.samples, "tolerance": self.tolerance,
             "seconds": round(self.seconds, 3)}
        if self.reason is not None:
            d["reason"] = self.reason
        return d


def compare(path: str | Path, samples: int = 20, seed: int = 0, tolerance: float = TOLERANCE,
            methods: tuple[str, ...] = METHODS, name: str | None = None,
            gravity=(0.0, 0.0, -9.81)) -> Report:
    """Compares every term of every method with Pinocchio on ``samples`` random states of a URDF.

    Keys of ``Report.errors``: ``"M"``, ``"C"``, ``"N"``, ``"K"``, ``"P"``, ``"tau"`` (RNEA), ``"qdd"`` (ABA) for
    the default (recursive) methods, and the same with ``":lagrange"`` for the text's path.
    """
    t0 = time.perf_counter()
    robot = Robot.from_urdf(path, gravity=gravity)
    ref = PinocchioModel(robot, path)
    q, qd, qdd = random_states(robot, samples, seed)
    # τ for the forward-dynamics check comes from Pinocchio, so q̈ has the size of real accelerations
    pins = []
    taus = np.empty_like(q)
    for s in range(samples):
        taus[s] = ref.pin.rnea(ref.model, ref.data, ref.q(q[s]), ref.v(qd[s]), ref.v(qdd[s]))[ref.idx_v]
        pins.append(ref.terms(q[s], qd[s], qdd[s], taus[s]))
    report = Report(name or robot.name, str(path), robot.dof, samples, tolerance=tolerance)
    for method in methods:
        suffix = "" if method == "recursive" else f":{method}"
        ours = {
            "M": robot.mass_matrix(q, method=method),
            "C": robot.coriolis_matrix(q, qd, method=method),
            "N": robot.gravity_vector(q, method=method),
            "K": robot.kinetic_energy(q, qd, method=method),
            "P": robot.potential_energy(q),
            "tau": robot.inverse_dynamics(q, qd, qdd, method=method),
            "qdd": robot.forward_dynamics(q, qd, taus, method=method),
        }
        for term in TERMS:
            if term == "P" and suffix:
                continue
            report.errors[term + suffix] = max(relative_error(ours[term][s], pins[s][term]) for s in range(samples))
    report.seconds = time.perf_counter() - t0
    return report
