"""Data for :mod:`liescrew.tools.identify`: measurements from CSV, derivatives by a Savitzky–Golay filter, excitation
trajectories and synthetic measurements, and the URDF writer.

Measured data come as a CSV (:func:`read_csv`): one column per joint each of ``q_<joint>``, ``tau_<joint>``,
optionally ``qd_<joint>``, ``qdd_<joint>`` and ``t`` (seconds). Missing velocities or accelerations are obtained
from ``q`` and ``t`` by a Savitzky–Golay filter (:func:`differentiate`): over a sliding window of ``window``
samples a polynomial of degree ``order`` is fitted by least squares and differentiated at the window's centre
(``scipy.signal.savgol_filter``; the first and last half-windows use the polynomial fitted to the end window).
It needs uniformly spaced ``t``.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from liescrew.api.robot import Robot

Array = NDArray[np.float64]

# the largest torque noise simulate() takes, as a fraction of each joint's RMS torque (1000 times the signal:
# beyond it the data say nothing, and far beyond it the numbers overflow)
MAX_NOISE = 1e3


def differentiate(t: ArrayLike, q: ArrayLike, window: int = 11, order: int = 3) -> tuple[Array, Array]:
    """``(q̇, q̈)`` from samples ``q`` ``(N, n)`` at uniformly spaced times ``t`` ``(N,)`` by a Savitzky–Golay
    filter (module docstring). Raises ``ValueError`` for non-uniform or too short ``t``."""
    import scipy.signal

    window, order = _filter(window, order)
    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    if q.ndim != 2 or q.shape[0] != t.shape[0]:
        raise ValueError(f"q must have shape ({t.shape[0]}, n) (one row per time of t), got {q.shape}")
    dt = _uniform_step(t)
    if len(t) < window:
        raise ValueError(f"{len(t)} samples are fewer than the filter window ({window}): too few to differentiate")
    kw = dict(window_length=window, polyorder=order, axis=0, delta=dt, mode="interp")
    return scipy.signal.savgol_filter(q, deriv=1, **kw), scipy.signal.savgol_filter(q, deriv=2, **kw)


def _filter(window, order) -> tuple[int, int]:
    """The Savitzky–Golay ``window`` (odd, > order) and ``order`` (≥ 2: q̈ is its second derivative), checked
    with their names."""
    from liescrew.multibody import checks

    order = checks.order(order, "order", minimum=2, maximum=100)
    window = checks.count(window, "window", minimum=3, maximum=10**6, what="samples")
    if window % 2 == 0 or window <= order:
        raise ValueError(f"window must be odd and longer than the order {order}, got {window}")
    return window, order


def _uniform_step(t: Array) -> float:
    if t.ndim != 1 or len(t) < 2:
        raise ValueError("the time column t must hold at least two samples")
    d = np.diff(t)
    dt = float(np.median(d))
    if not np.all(d > 0):
        k = int(np.nonzero(d <= 0)[0][0])
        raise ValueError(f"the time column t must increase strictly (row {k + 1}: {t[k + 1]} after {t[k]})")
    if np.abs(d - dt).max() > 1e-6 * dt + 1e-12:
        k = int(np.argmax(np.abs(d - dt)))
        raise ValueError(
            f"the time column t must be uniformly spaced to differentiate q (step {dt:g} s, but "
            f"{d[k]:g} s between rows {k} and {k + 1}); resample it or give qd_ and qdd_ columns"
        )
    return dt


@dataclass(frozen=True)
class Data:
    """Measured samples, each ``(N, n)`` in the robot's joint order; ``t`` ``(N,)`` or ``None``;
    ``derived``: which of ``qd``, ``qdd`` were filtered from ``q``."""

    q: Array
    qd: Array
    qdd: Array
    tau: Array
    t: Array | None
    derived: tuple[str, ...]


def check_robot(robot, what: str) -> None:
    """Identification takes a fixed-base :class:`Robot` or a mimic robot (``Robot.from_urdf(path, mimic=True)``:
    its regressor is the tree's projected, ``Gᵀ Y``, its parameters the tree's bodies); anything else is a
    ``TypeError``, a floating robot a ``ValueError`` naming ``what``."""
    from liescrew.api.mimic import MimicRobot

    if not isinstance(robot, (Robot, MimicRobot)):
        raise TypeError(f"{what}: robot must be a liescrew.Robot, got {type(robot).__name__}")
    if robot.floating:
        raise ValueError(
            f"{what} is for fixed-base robots so far; {robot.name!r} was loaded with floating=True "
            "(its regressor, Robot.regressor, is not: it has the base's rows and ten columns)"
        )


def read_csv(robot: Robot, path: str | Path, window: int = 11, order: int = 3) -> Data:
    """Reads a CSV with a header row: ``q_<joint>`` and ``tau_<joint>`` for every joint, optionally ``qd_<joint>``,
    ``qdd_<joint>`` (all joints or none) and ``t``. Missing ``qd``/``qdd`` come from :func:`differentiate`.
    Raises ``ValueError`` naming the file and the problem (missing/unknown columns, non-numbers, NaN rows)."""
    check_robot(robot, "identify.read_csv")
    window, order = _filter(window, order)
    path = Path(path)
    try:
        with path.open(newline="") as fh:
            rows = list(csv.reader(fh))
    except OSError as e:
        raise FileNotFoundError(f"{path}: cannot read ({e.strerror or e})") from None
    rows = [r for r in rows if any(c.strip() for c in r)]
    if not rows:
        raise ValueError(f"{path}: empty file (expected a header row)")
    header = [c.strip() for c in rows[0]]
    joints = robot.joint_names
    kinds = ("q", "qd", "qdd", "tau")
    expected = {f"{k}_{j}": (k, i) for k in kinds for i, j in enumerate(joints)}
    unknown = [c for c in header if c not in expected and c != "t"]
    if unknown:
        raise ValueError(
            f"{path}: unknown column(s) {', '.join(map(repr, unknown[:6]))}; expected t and "
            f"q_<joint>, qd_<joint>, qdd_<joint>, tau_<joint> for the joints of {robot.name!r}: "
            f"{', '.join(joints)}"
        )
    dup = sorted({c for c in header if header.count(c) > 1})
    if dup:
        raise ValueError(f"{path}: column(s) {', '.join(dup)} appear more than once")
    present = {k: [f"{k}_{j}" in header for j in joints] for k in kinds}
    for k in ("q", "tau"):
        if not all(present[k]):
            missing = [f"{k}_{j}" for j, ok in zip(joints, present[k]) if not ok]
            raise ValueError(f"{path}: missing column(s) {', '.join(missing)}")
    for k in ("qd", "qdd"):
        if any(present[k]) and not all(present[k]):
            missing = [f"{k}_{j}" for j, ok in zip(joints, present[k]) if not ok]
            raise ValueError(
                f"{path}: {k}_ columns are given for some joints but not for {', '.join(missing)} (give all or none)"
            )
    data = np.empty((len(rows) - 1, len(header)))
    for r, row in enumerate(rows[1:]):
        if len(row) != len(header):
            raise ValueError(f"{path}, line {r + 2}: {len(row)} values for {len(header)} columns")
        for c, cell in enumerate(row):
            try:
                data[r, c] = float(cell) if cell.strip() else np.nan
            except ValueError:
                raise ValueError(f"{path}, line {r + 2}, column {header[c]!r}: not a number: {cell!r}") from None
    bad = ~np.all(np.isfinite(data), axis=1)
    if bad.any():
        lines = np.nonzero(bad)[0] + 2
        raise ValueError(
            f"{path}: {len(lines)} row(s) hold empty, NaN or inf values (lines "
            f"{', '.join(map(str, lines[:10]))}{' …' if len(lines) > 10 else ''}): drop or repair them"
        )
    col = {c: k for k, c in enumerate(header)}
    get = lambda k: data[:, [col[f"{k}_{j}"] for j in joints]]  # noqa: E731
    t = data[:, col["t"]] if "t" in col else None
    q, tau = get("q"), get("tau")
    derived = tuple(k for k in ("qd", "qdd") if not all(present[k]))
    if derived:
        if t is None:
            raise ValueError(
                f"{path}: without {' and '.join(k + '_' for k in derived)} columns a time column t is "
                "needed to differentiate q"
            )
        try:
            qd_f, qdd_f = differentiate(t, q, window, order)
        except ValueError as e:
            raise ValueError(f"{path}: {e}") from None
    qd = get("qd") if all(present["qd"]) else qd_f
    qdd = get("qdd") if all(present["qdd"]) else qdd_f
    return Data(q=q, qd=qd, qdd=qdd, tau=tau, t=t, derived=derived)


def write_csv(
    robot: Robot,
    path: str | Path,
    t: Array | None,
    q: Array,
    tau: Array,
    qd: Array | None = None,
    qdd: Array | None = None,
) -> None:
    """Writes samples in the format :func:`read_csv` reads."""
    check_robot(robot, "identify.write_csv")
    cols, names = [], []
    if t is not None:
        cols.append(np.asarray(t)[:, None])
        names.append("t")
    for k, x in (("q", q), ("qd", qd), ("qdd", qdd), ("tau", tau)):
        if x is not None:
            cols.append(np.asarray(x))
            names += [f"{k}_{j}" for j in robot.joint_names]
    np.savetxt(path, np.hstack(cols), delimiter=",", header=",".join(names), comments="", fmt="%.17g")


def excitation(
    robot: Robot,
    duration: float = 20.0,
    rate: float = 100.0,
    harmonics: int = 5,
    base_frequency: float = 0.1,
    seed: int = 0,
) -> tuple[Array, Array, Array, Array]:
    """A periodic Fourier-series trajectory (Swevers et al. 1997) for every joint, ``(t, q, q̇, q̈)``:
    ``q_j(t) = q0_j + Σ_l (a_jl sin(l ω t) − b_jl cos(l ω t)) / (l ω)``, ``ω = 2π base_frequency``, random
    coefficients scaled so that ``q`` stays within 90 % of the joint's range (``±π`` when unlimited)."""
    from liescrew.multibody import checks

    check_robot(robot, "identify.excitation")
    duration = checks.number(duration, "duration", positive=True)
    rate = checks.rate(rate, "rate")
    harmonics = checks.count(harmonics, "harmonics", maximum=1000)
    base_frequency = checks.number(base_frequency, "base_frequency", positive=True)
    seed = checks.seed(seed)
    samples = checks.product_count(duration, rate, "duration × rate")
    checks.memory(8.0 * samples * (robot.dof * 8 + 2 * harmonics), "duration × rate", f"{samples} samples")
    rng = np.random.default_rng(seed)
    n = robot.dof
    lo = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
    q0, half = 0.5 * (lo + hi), 0.45 * (hi - lo)
    w = 2 * np.pi * base_frequency
    l = np.arange(1, harmonics + 1)
    a, b = rng.normal(size=(2, n, harmonics))
    amp = np.sum((np.abs(a) + np.abs(b)) / (l * w), axis=1)  # a bound on |q − q0|
    k = half / amp
    a, b = a * k[:, None], b * k[:, None]
    t = np.arange(0.0, duration, 1.0 / rate)
    wt = w * l[None, :] * t[:, None]  # (N, L)
    s, c = np.sin(wt), np.cos(wt)
    q = q0 + (s @ (a / (l * w)).T) - (c @ (b / (l * w)).T)
    qd = c @ a.T + s @ b.T
    qdd = (-s * (l * w)) @ a.T + (c * (l * w)) @ b.T
    return t, q, qd, qdd


def simulate(robot: Robot, noise: float = 0.01, friction: bool = False, seed: int = 0, **trajectory) -> Data:
    """Synthetic measurements: an :func:`excitation` trajectory, its exact torques (with the URDF's friction when
    asked) and Gaussian noise of standard deviation ``noise ·`` RMS torque of each joint."""
    from liescrew.multibody import checks

    noise = checks.number(noise, "noise", nonnegative=True, high=MAX_NOISE)
    seed = checks.seed(seed)
    t, q, qd, qdd = excitation(robot, seed=seed, **trajectory)
    tau = robot.inverse_dynamics(q, qd, qdd, friction=True) if friction else robot.inverse_dynamics(q, qd, qdd)
    rng = np.random.default_rng(seed + 1)
    sigma = noise * np.sqrt(np.mean(tau**2, axis=0))
    return Data(q=q, qd=qd, qdd=qdd, tau=tau + rng.normal(size=tau.shape) * sigma, t=t, derived=())


# ------------------------------------------------------------------------------------------ URDF out
def write_urdf(robot: Robot, path: str | Path, source: str | Path | None = None) -> None:
    """Writes the URDF ``source`` (default ``robot.urdf_path``) with the inertial elements of ``robot``'s links
    (:attr:`Robot.link_inertias`; see :meth:`Robot.with_inertia`) and its joints' damping and friction."""
    import xml.etree.ElementTree as ET

    src = Path(source or robot.urdf_path or "")
    if not src.is_file():
        raise FileNotFoundError(f"the robot's URDF {str(src)!r} is not there to copy")
    tree = ET.parse(src)
    root = tree.getroot()
    fmt = lambda xs: " ".join(f"{float(x):.17g}" for x in xs)  # noqa: E731
    for link in root.findall("link"):
        name = link.get("name")
        if name not in robot.link_inertias:
            continue
        m, c, J = robot.link_inertias[name]
        old = link.find("inertial")
        if old is not None:
            link.remove(old)
        if m == 0.0 and not np.any(J):
            continue  # massless: no <inertial>
        el = ET.SubElement(link, "inertial")
        ET.SubElement(el, "origin", xyz=fmt(c), rpy="0 0 0")
        ET.SubElement(el, "mass", value=f"{float(m):.17g}")
        ET.SubElement(
            el,
            "inertia",
            ixx=f"{J[0, 0]:.17g}",
            ixy=f"{J[0, 1]:.17g}",
            ixz=f"{J[0, 2]:.17g}",
            iyy=f"{J[1, 1]:.17g}",
            iyz=f"{J[1, 2]:.17g}",
            izz=f"{J[2, 2]:.17g}",
        )
    index = {name: k for k, name in enumerate(robot.joint_names)}
    for joint in root.findall("joint"):
        k = index.get(joint.get("name"))
        if k is None:
            continue
        dyn = joint.find("dynamics")
        if robot.damping[k] == 0.0 and robot.friction[k] == 0.0 and dyn is None:
            continue
        if dyn is None:
            dyn = ET.SubElement(joint, "dynamics")
        dyn.set("damping", f"{robot.damping[k]:.17g}")
        dyn.set("friction", f"{robot.friction[k]:.17g}")
    tree.write(path, encoding="utf-8", xml_declaration=True)
