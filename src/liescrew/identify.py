"""System identification: the inertial (and friction) parameters of a robot from measured motion and torques.

Inverse dynamics is linear in the ten numbers of every body (:mod:`liescrew.regressor`), ``τ = Y(q, q̇, q̈) π``,
but not every column of ``Y`` is independent: a body's mass may only ever appear together with the next one's
(``m_3 + m_4``), a parameter of a body that a joint's motion never reveals drops out. What the data can
determine are the **base parameters** ``π_b = K π``, with ``Y π = Y_b π_b`` for every state:

- :func:`base_parameters` stacks ``Y`` over random states and factors it by QR with column pivoting,
  ``W P = Q R``. Columns whose pivot ``|R_kk|`` falls below ``tolerance · |R_11|`` (``tolerance = 1e-9`` unless
  given) depend on the ones before: ``π_b = π_1 + R_11⁻¹ R_12 π_2`` (independent ``π_1``, dependent ``π_2``), and
  ``Y_b`` is ``Y``'s independent columns. Coefficients below ``1e-10`` are zero; each base parameter is named by
  its combination (``"Izz_2 + 0.425 m_3"``), parameters ``m_i, mx_i, my_i, mz_i, Ixx_i, Ixy_i, Iyy_i, Ixz_i, Iyz_i,
  Izz_i`` of body ``i`` (the child link of joint ``i``, 1-based), ``fv_j`` (viscous) and ``fc_j`` (Coulomb).
- :func:`fit` solves the (weighted) least-squares problem ``min Σ w (τ − Y_b π_b)²`` and gives standard errors
  ``σ √diag((Y_bᵀ W Y_b)⁻¹)``, ``σ² = weighted residual² / (equations − base parameters)``. A full ``π`` with
  ``K π = π̂_b`` is made by keeping every *dependent* parameter at its prior (the URDF's) value and solving for the
  independent ones (``π_1 = π̂_b − R_11⁻¹ R_12 π_2``): that ``π`` predicts exactly the fitted torques. Every body of it
  is checked (positive mass, rotational inertia about the centre of mass positive semidefinite and meeting the
  triangle inequality); the problems are reported.
- ``physical=True`` instead fits ``π`` itself, every body parametrised by the log-Cholesky factor of its 4x4
  pseudo-inertia ``[[Σ, h], [hᵀ, m]] = U Uᵀ`` (``Σ = ½ tr(Ī) 1 − Ī``; ``U`` upper triangular with ``exp`` on its
  diagonal; Rucker & Wensing 2022, "Smooth parameterization of rigid-body inertia", after Wensing, Kim & Slotine
  2017): positive definite, hence physically realisable, by construction. A small pull towards the prior
  (``prior_weight``) fixes what the data cannot see. Solved by ``scipy.optimize.least_squares`` with the exact
  Jacobian ``Y ∂π/∂θ`` (no finite differences); friction coefficients are kept non-negative by bounds.

Measured data come as a CSV (:func:`read_csv`): one column per joint each of ``q_<joint>``, ``tau_<joint>``,
optionally ``qd_<joint>``, ``qdd_<joint>`` and ``t`` (seconds). Missing velocities or accelerations are obtained
from ``q`` and ``t`` by a Savitzky–Golay filter (:func:`differentiate`): over a sliding window of ``window``
samples a polynomial of degree ``order`` is fitted by least squares and differentiated at the window's centre
(``scipy.signal.savgol_filter``; the first and last half-windows use the polynomial fitted to the end window).
It needs uniformly spaced ``t``.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .model import Robot
from .regressor import physical_problem, triangle_problem

Array = NDArray[np.float64]

TOLERANCE = 1e-9
BODY_PARAMETERS = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")


def parameter_names(robot: Robot, friction: bool = False) -> tuple[str, ...]:
    """The names of ``π`` (:meth:`Robot.inertial_parameters`): ``m_1 … Izz_n`` and, with ``friction``,
    ``fv_1 … fv_n, fc_1 … fc_n``; body ``i`` is ``robot.body_names[i − 1]``."""
    n = robot.dof
    names = [f"{p}_{i + 1}" for i in range(n) for p in BODY_PARAMETERS]
    if friction:
        names += [f"fv_{j + 1}" for j in range(n)] + [f"fc_{j + 1}" for j in range(n)]
    return tuple(names)


# ------------------------------------------------------------------------------------------ base parameters
@dataclass(frozen=True)
class BaseParameters:
    """The identifiable combinations ``π_b = K π`` of a robot's parameters.

    ``matrix`` ``K`` ``(r, p)``; ``independent`` ``(r,)``: the columns of ``Y`` (and entries of ``π``) that stay,
    ``Y_b = Y[..., independent]``; ``dependent``: the others; ``names``: one per base parameter;
    ``parameter_names``: the ``p`` names of ``π``; ``tolerance``: the relative pivot threshold used.
    """

    matrix: Array
    independent: Array
    dependent: Array
    names: tuple[str, ...]
    parameter_names: tuple[str, ...]
    tolerance: float
    friction: bool
    pivots: Array = field(repr=False)  # |R_kk| / |R_11| of the stacked regressor, in pivot order

    @property
    def count(self) -> int:
        return len(self.names)

    def of(self, pi: ArrayLike) -> Array:
        """``π_b = K π`` for a full ``π`` ``(..., p)``."""
        return np.asarray(pi, dtype=float) @ self.matrix.T

    def regressor(self, Y: ArrayLike) -> Array:
        """``Y_b``: the independent columns of a full regressor ``(..., n, p)``."""
        return np.asarray(Y)[..., self.independent]

    def table(self) -> str:
        return "\n".join(f"{k + 1:3d}  {name}" for k, name in enumerate(self.names))


def _term(c: float, name: str, first: bool) -> str:
    mag = abs(c)
    coef = "" if abs(mag - 1.0) < 1e-9 else f"{mag:.6g} "
    if first:
        return ("-" if c < 0 else "") + coef + name
    return (" - " if c < 0 else " + ") + coef + name


def base_parameters(robot: Robot, friction: bool = False, samples: int | None = None, seed: int = 0,
                    tolerance: float = TOLERANCE) -> BaseParameters:
    """The base parameters of ``robot``: QR with column pivoting of the regressor stacked over ``samples``
    random states (``q`` within the joint limits, else ±π; ``q̇``, ``q̈`` standard normal; default enough for
    about ten equations per parameter). See the module docstring."""
    import scipy.linalg

    n = robot.dof
    names = parameter_names(robot, friction)
    p = len(names)
    if samples is None:
        samples = max(32, math.ceil(10 * p / max(n, 1)))
    from .validate import random_states

    q, qd, qdd = random_states(robot, samples, seed)
    W = robot.regressor(q, qd, qdd, friction=friction).reshape(samples * n, p)
    # columns of very different size (masses next to inertias) are compared as they are: the pivot order
    # only decides which member of a combination names it
    _, R, P = scipy.linalg.qr(W, mode="economic", pivoting=True)
    d = np.abs(np.diag(R))
    top = d[0] if d.size and d[0] > 0 else 1.0
    r = int(np.sum(d > tolerance * top))
    P1, P2 = P[:r], P[r:]
    beta = scipy.linalg.solve_triangular(R[:r, :r], R[:r, r:]) if r else np.zeros((0, p))
    beta[np.abs(beta) < 1e-10 * max(1.0, float(np.abs(beta).max(initial=0.0)))] = 0.0
    order = np.argsort(P1)  # base parameters in the order of π
    P1, beta = P1[order], beta[order]
    K = np.zeros((r, p))
    K[np.arange(r), P1] = 1.0
    K[:, P2] = beta
    labels = []
    for a in range(r):
        s = _term(1.0, names[P1[a]], True)
        for b in np.argsort(P2):
            if beta[a, b] != 0.0:
                s += _term(float(beta[a, b]), names[P2[b]], False)
        labels.append(s)
    return BaseParameters(matrix=K, independent=P1, dependent=np.sort(P2), names=tuple(labels),
                          parameter_names=names, tolerance=tolerance, friction=friction, pivots=d / top)


# ------------------------------------------------------------------------------------------ the fit
@dataclass(frozen=True)
class Fit:
    """The result of :func:`fit`.

    ``estimate`` ``(r,)`` the base parameters, ``stderr`` their standard errors (of the unconstrained least-squares
    estimate), ``pi`` ``(p,)`` a full parameter vector with ``K π = estimate`` (see the module docstring),
    ``prediction`` ``(N, n)`` the fitted torques, ``rms_error`` ``(n,)`` per joint, ``relative_error``
    ``‖τ − τ̂‖ / ‖τ‖``, ``condition`` of the (weighted) base regressor, ``physical`` whether every body of ``pi``
    is physically consistent, ``problems`` what is not (of the unconstrained estimate when ``physical=True`` was
    asked, in which case ``pi`` is the consistent fit and ``physical`` is true).
    """

    base: BaseParameters
    estimate: Array
    stderr: Array
    pi: Array
    prediction: Array
    rms_error: Array
    relative_error: float
    condition: float
    physical: bool
    problems: tuple[str, ...]
    method: str
    prior: Robot = field(repr=False)

    def robot(self) -> Robot:
        """The prior robot with the parameters ``pi`` (:meth:`Robot.with_inertial_parameters`, which refuses a
        negative mass or an indefinite inertia but, as the URDF loader, not a broken triangle inequality: check
        :attr:`physical`)."""
        return self.prior.with_inertial_parameters(self.pi)

    def report(self, truth: ArrayLike | None = None) -> str:
        """A table of the base parameters: estimate, standard error (and truth, error)."""
        rows = [f"{'':>3}  {'base parameter':<44} {'estimate':>12} {'std. error':>11}"
                + (f" {'truth':>12} {'error':>10}" if truth is not None else "")]
        tv = None if truth is None else np.asarray(truth, dtype=float)
        for k, name in enumerate(self.base.names):
            label = name if len(name) <= 44 else name[:41] + "..."
            line = f"{k + 1:3d}  {label:<44} {self.estimate[k]:12.6g} {self.stderr[k]:11.3g}"
            if tv is not None:
                line += f" {tv[k]:12.6g} {self.estimate[k] - tv[k]:10.3g}"
            rows.append(line)
        return "\n".join(rows)


def _check_states(robot: Robot, **arrays: ArrayLike) -> dict[str, Array]:
    n = robot.dof
    out = {}
    for name, a in arrays.items():
        x = np.asarray(a, dtype=float)
        if x.ndim != 2 or x.shape[1] != n:
            raise ValueError(f"{name} must have shape (samples, {n}) (one column per joint of {robot.name!r}), "
                             f"got {x.shape}")
        out[name] = x
    N = {x.shape[0] for x in out.values()}
    if len(N) != 1:
        raise ValueError("q, qd, qdd and tau must have the same number of samples, got "
                         + ", ".join(f"{k} {v.shape[0]}" for k, v in out.items()))
    bad = np.zeros(next(iter(N)), dtype=bool)
    for x in out.values():
        bad |= ~np.all(np.isfinite(x), axis=1)
    if bad.any():
        rows = np.nonzero(bad)[0]
        shown = ", ".join(str(int(r)) for r in rows[:10]) + (" …" if len(rows) > 10 else "")
        raise ValueError(f"{len(rows)} sample(s) hold NaN or inf (rows {shown}, counted from 0): drop or repair them")
    return out


def fit(robot: Robot, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, tau: ArrayLike, weights: ArrayLike | None = None,
        friction: bool = False, physical: bool = False, base: BaseParameters | None = None,
        prior_weight: float = 1e-4) -> Fit:
    """Least-squares estimate of the base parameters from ``N`` samples, each array ``(N, n)``.

    ``weights``: ``(n,)`` per joint or ``(N, n)`` per sample, the weight ``w`` of each equation in
    ``Σ w (τ − Y_b π_b)²`` (e.g. ``1/σ_j²``); uniform if ``None``. ``friction``: also viscous and Coulomb
    coefficients. ``physical``: the physically consistent fit (module docstring). ``robot`` is the prior: its
    parameters fill what the data cannot determine.

    Raises ``ValueError`` for NaN rows, wrong shapes, too few samples or data that leave a base parameter
    undetermined (not exciting enough), naming the problem.
    """
    arrays = _check_states(robot, q=q, qd=qd, qdd=qdd, tau=tau)
    q, qd, qdd, tau = arrays["q"], arrays["qd"], arrays["qdd"], arrays["tau"]
    N, n = q.shape
    base = base_parameters(robot, friction=friction) if base is None else base
    if base.friction != friction:
        raise ValueError("the base parameters were computed with friction="
                         f"{base.friction}, the fit asks friction={friction}")
    r = base.count
    if N * n < r:
        raise ValueError(f"too few samples: {N} samples × {n} joints = {N * n} equations for {r} base parameters "
                         f"(need at least {math.ceil(r / n)} samples, many more for a useful estimate)")
    if weights is None:
        w = np.ones((N, n))
    else:
        try:
            w = np.broadcast_to(np.asarray(weights, dtype=float), (N, n))
        except ValueError:
            w = None
        if w is None or not np.all(np.isfinite(w)) or np.any(w <= 0):
            raise ValueError(f"weights must be positive and finite, of shape ({n},) or ({N}, {n})")
    Y = robot.regressor(q, qd, qdd, friction=friction)  # (N, n, p)
    sw = np.sqrt(w).reshape(-1)
    A = base.regressor(Y).reshape(N * n, r) * sw[:, None]
    b = tau.reshape(-1) * sw
    U, s, Vt = np.linalg.svd(A, full_matrices=False)
    if s.size == 0 or s[-1] <= 1e-10 * s[0]:
        import scipy.linalg

        _, R, P = scipy.linalg.qr(A, mode="economic", pivoting=True)
        d = np.abs(np.diag(R))
        missing = [base.names[P[k]] for k in range(r) if d[k] <= 1e-10 * d[0]]
        raise ValueError(f"the data do not excite every base parameter: {len(missing)} of {r} are not determined "
                         f"(e.g. {', '.join(missing[:4])}); use a richer trajectory (more joints moving, larger "
                         "velocities and accelerations)")
    est = Vt.T @ ((U.T @ b) / s)
    res = b - A @ est
    dof = N * n - r
    sigma2 = float(res @ res) / dof if dof > 0 else float("nan")
    stderr = np.sqrt(sigma2 * np.sum((Vt.T / s) ** 2, axis=1))
    prior_pi = robot.inertial_parameters(friction=friction)
    pi = _distribute(base, est, prior_pi)
    problems = tuple(_problems(robot, pi))
    method = "least squares"
    if physical:
        pi = _physical_fit(robot, Y.reshape(N * n, -1) * sw[:, None], b, prior_pi, prior_weight, pi)
        method = "physically consistent (log-Cholesky)"
        still = _problems(robot, pi, rtol=1e-9)
        if still:  # the parametrisation makes this impossible unless the optimiser failed
            raise RuntimeError("the physically consistent fit returned unphysical parameters: " + "; ".join(still))
        est = base.of(pi)
    pred = (Y @ pi) if physical else base.regressor(Y) @ est
    err = tau - pred
    return Fit(base=base, estimate=est, stderr=stderr, pi=pi, prediction=pred,
               rms_error=np.sqrt(np.mean(err**2, axis=0)),
               relative_error=float(np.linalg.norm(err) / max(np.linalg.norm(tau), 1e-300)),
               condition=float(s[0] / s[-1]), physical=physical or not problems, problems=problems, method=method,
               prior=robot)


def _distribute(base: BaseParameters, est: Array, prior: Array) -> Array:
    """A full ``π`` with ``K π = est``: dependent parameters keep the prior, the independent ones make up the rest."""
    pi = np.array(prior, dtype=float)
    dep = base.dependent
    pi[base.independent] = est - base.matrix[:, dep] @ prior[dep]
    return pi


def _problems(robot: Robot, pi: Array, rtol: float = 1e-12) -> list[str]:
    n = robot.dof
    out = []
    for i in range(n):
        for check in (physical_problem, triangle_problem):
            msg = check(pi[10 * i : 10 * i + 10], rtol=rtol)
            if msg:
                out.append(f"body {i + 1} ({robot.body_names[i]!r}): {msg}")
                break
    if pi.size > 10 * n:
        for kind, k0 in (("viscous", 10 * n), ("Coulomb", 11 * n)):
            for j in np.nonzero(pi[k0 : k0 + n] < 0)[0]:
                out.append(f"joint {j + 1} ({robot.joint_names[j]!r}): negative {kind} friction {pi[k0 + j]:.4g}")
    return out


# ------------------------------------------------------------------------------------------ log-Cholesky
_OFF = ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3))


def _pseudo_inertia(pi: Array) -> Array:
    """``(…, 10) -> (…, 4, 4)``: ``[[Σ, h], [hᵀ, m]]``, ``Σ = ½ tr(Ī) 1 − Ī`` (second moment of the mass)."""
    m, h = pi[..., 0], pi[..., 1:4]
    xx, xy, yy, xz, yz, zz = (pi[..., k] for k in range(4, 10))
    Ib = np.stack([np.stack([xx, xy, xz], -1), np.stack([xy, yy, yz], -1), np.stack([xz, yz, zz], -1)], -2)
    Sig = 0.5 * (xx + yy + zz)[..., None, None] * np.eye(3) - Ib
    J = np.zeros(pi.shape[:-1] + (4, 4))
    J[..., :3, :3], J[..., :3, 3], J[..., 3, :3], J[..., 3, 3] = Sig, h, h, m
    return J


def _from_pseudo(J: Array) -> Array:
    """The inverse of :func:`_pseudo_inertia`: ``Ī = tr(Σ) 1 − Σ``."""
    Sig = J[..., :3, :3]
    Ib = np.trace(Sig, axis1=-2, axis2=-1)[..., None, None] * np.eye(3) - Sig
    return np.concatenate([J[..., 3, 3, None], J[..., :3, 3], np.stack(
        [Ib[..., 0, 0], Ib[..., 0, 1], Ib[..., 1, 1], Ib[..., 0, 2], Ib[..., 1, 2], Ib[..., 2, 2]], -1)], -1)


def _factor(theta: Array) -> tuple[Array, Array]:
    """``θ (…, 10) -> U (…, 4, 4)`` upper triangular with ``U_kk = exp θ_k`` and ``dU/dθ`` ``(…, 10, 4, 4)``."""
    U = np.zeros(theta.shape[:-1] + (4, 4))
    dU = np.zeros(theta.shape[:-1] + (10, 4, 4))
    for k in range(4):
        U[..., k, k] = np.exp(theta[..., k])
        dU[..., k, k, k] = U[..., k, k]
    for k, (a, c) in enumerate(_OFF):
        U[..., a, c] = theta[..., 4 + k]
        dU[..., 4 + k, a, c] = 1.0
    return U, dU


def _theta_of(pi: Array) -> Array:
    """Log-Cholesky coordinates of each body's ``π`` (``(…, 10)``), nudged to positive definite if needed."""
    J = _pseudo_inertia(pi)
    scale = np.maximum(np.abs(J).max(axis=(-1, -2)), 1e-6)
    out = []
    Px = np.eye(4)[::-1]
    for Jb, sc in zip(J.reshape(-1, 4, 4), scale.reshape(-1)):
        lam, V = np.linalg.eigh(Jb)
        Jb = (V * np.maximum(lam, 1e-6 * sc)) @ V.T  # the nearest matrix with eigenvalues ≥ 1e-6 of the scale
        L = np.linalg.cholesky(Px @ Jb @ Px)
        U = Px @ L @ Px  # upper triangular, U Uᵀ = Jb
        out.append(np.concatenate([np.log(np.diag(U)), [U[a, c] for a, c in _OFF]]))
    return np.array(out).reshape(pi.shape)


def _pi_of_theta(theta: Array) -> tuple[Array, Array]:
    """``π(θ)`` per body ``(…, 10)`` and its Jacobian ``∂π/∂θ`` ``(…, 10, 10)`` (exact)."""
    U, dU = _factor(theta)
    J = U @ np.swapaxes(U, -1, -2)
    dJ = dU @ np.swapaxes(U, -1, -2)[..., None, :, :]
    dJ = dJ + np.swapaxes(dJ, -1, -2)  # d(U Uᵀ) = dU Uᵀ + U dUᵀ
    return _from_pseudo(J), np.swapaxes(_from_pseudo(dJ), -1, -2)  # [..., param, θ]


def _physical_fit(robot: Robot, A: Array, b: Array, prior: Array, prior_weight: float, start: Array) -> Array:
    """``min ‖A π(x) − b‖² / ‖b‖² + prior_weight / p · ‖(π(x) − π_prior) / s‖²`` over log-Cholesky coordinates of each
    body and friction coefficients ``φ²``, from ``start`` (the unconstrained estimate, projected onto the
    consistent set: pseudo-inertia eigenvalues raised to ≥ 1e-6 of its scale)."""
    import scipy.optimize

    n = robot.dof
    p = prior.size
    nb = 10 * n
    scale_b = max(float(np.linalg.norm(b)), 1e-300)
    s = np.maximum(np.abs(prior), 1e-3 * max(float(np.abs(prior[:nb]).max(initial=0.0)), 1e-9))
    lam = math.sqrt(prior_weight / p)
    # ‖A π − b‖² = ‖R π − Qᵀ b‖² + const with A = Q R: the data enter through p rows only
    Q, R = np.linalg.qr(A)
    A, b = R, Q.T @ b
    fr0 = np.maximum(start[nb:], 1e-6 * max(float(np.abs(start[nb:]).max(initial=0.0)), 1e-6))
    x0 = np.concatenate([_theta_of(start[:nb].reshape(n, 10)).reshape(-1), np.sqrt(fr0)])

    def unpack(x):
        pib, dpi = _pi_of_theta(x[:nb].reshape(n, 10))
        return np.concatenate([pib.reshape(-1), x[nb:] ** 2]), dpi

    def residual(x):
        pi, _ = unpack(x)
        return np.concatenate([(A @ pi - b) / scale_b, lam * (pi - prior) / s])

    def jacobian(x):
        _, dpi = unpack(x)
        D = np.zeros((p, p))  # ∂π/∂x: block diagonal per body, 2 φ for friction
        for i in range(n):
            D[10 * i : 10 * i + 10, 10 * i : 10 * i + 10] = dpi[i]
        D[nb:, nb:] = np.diag(2.0 * x[nb:])
        return np.concatenate([A @ D / scale_b, lam * D / s[:, None]])

    # Levenberg–Marquardt (MINPACK) with the exact Jacobian
    sol = scipy.optimize.least_squares(residual, x0, jac=jacobian, method="lm", xtol=1e-10, ftol=1e-10, gtol=1e-10,
                                       max_nfev=1000)
    return unpack(sol.x)[0]


# ------------------------------------------------------------------------------------------ data
def differentiate(t: ArrayLike, q: ArrayLike, window: int = 11, order: int = 3) -> tuple[Array, Array]:
    """``(q̇, q̈)`` from samples ``q`` ``(N, n)`` at uniformly spaced times ``t`` ``(N,)`` by a Savitzky–Golay
    filter (module docstring). Raises ``ValueError`` for non-uniform or too short ``t``."""
    import scipy.signal

    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    dt = _uniform_step(t)
    if window % 2 == 0 or window <= order:
        raise ValueError(f"the filter window must be odd and longer than the order {order}, got {window}")
    if len(t) < window:
        raise ValueError(f"{len(t)} samples are fewer than the filter window ({window}): too few to differentiate")
    kw = dict(window_length=window, polyorder=order, axis=0, delta=dt, mode="interp")
    return scipy.signal.savgol_filter(q, deriv=1, **kw), scipy.signal.savgol_filter(q, deriv=2, **kw)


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
        raise ValueError(f"the time column t must be uniformly spaced to differentiate q (step {dt:g} s, but "
                         f"{d[k]:g} s between rows {k} and {k + 1}); resample it or give qd_ and qdd_ columns")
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


def read_csv(robot: Robot, path: str | Path, window: int = 11, order: int = 3) -> Data:
    """Reads a CSV with a header row: ``q_<joint>`` and ``tau_<joint>`` for every joint, optionally ``qd_<joint>``,
    ``qdd_<joint>`` (all joints or none) and ``t``. Missing ``qd``/``qdd`` come from :func:`differentiate`.
    Raises ``ValueError`` naming the file and the problem (missing/unknown columns, non-numbers, NaN rows)."""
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
        raise ValueError(f"{path}: unknown column(s) {', '.join(map(repr, unknown[:6]))}; expected t and "
                         f"q_<joint>, qd_<joint>, qdd_<joint>, tau_<joint> for the joints of {robot.name!r}: "
                         f"{', '.join(joints)}")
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
            raise ValueError(f"{path}: {k}_ columns are given for some joints but not for {', '.join(missing)} "
                             "(give all or none)")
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
        raise ValueError(f"{path}: {len(lines)} row(s) hold empty, NaN or inf values (lines "
                         f"{', '.join(map(str, lines[:10]))}{' …' if len(lines) > 10 else ''}): drop or repair them")
    col = {c: k for k, c in enumerate(header)}
    get = lambda k: data[:, [col[f"{k}_{j}"] for j in joints]]  # noqa: E731
    t = data[:, col["t"]] if "t" in col else None
    q, tau = get("q"), get("tau")
    derived = tuple(k for k in ("qd", "qdd") if not all(present[k]))
    if derived:
        if t is None:
            raise ValueError(f"{path}: without {' and '.join(k + '_' for k in derived)} columns a time column t is "
                             "needed to differentiate q")
        try:
            qd_f, qdd_f = differentiate(t, q, window, order)
        except ValueError as e:
            raise ValueError(f"{path}: {e}") from None
    qd = get("qd") if all(present["qd"]) else qd_f
    qdd = get("qdd") if all(present["qdd"]) else qdd_f
    return Data(q=q, qd=qd, qdd=qdd, tau=tau, t=t, derived=derived)


def write_csv(robot: Robot, path: str | Path, t: Array | None, q: Array, tau: Array, qd: Array | None = None,
              qdd: Array | None = None) -> None:
    """Writes samples in the format :func:`read_csv` reads."""
    cols, names = [], []
    if t is not None:
        cols.append(np.asarray(t)[:, None])
        names.append("t")
    for k, x in (("q", q), ("qd", qd), ("qdd", qdd), ("tau", tau)):
        if x is not None:
            cols.append(np.asarray(x))
            names += [f"{k}_{j}" for j in robot.joint_names]
    np.savetxt(path, np.hstack(cols), delimiter=",", header=",".join(names), comments="", fmt="%.17g")


def excitation(robot: Robot, duration: float = 20.0, rate: float = 100.0, harmonics: int = 5,
               base_frequency: float = 0.1, seed: int = 0) -> tuple[Array, Array, Array, Array]:
    """A periodic Fourier-series trajectory (Swevers et al. 1997) for every joint, ``(t, q, q̇, q̈)``:
    ``q_j(t) = q0_j + Σ_l (a_jl sin(l ω t) − b_jl cos(l ω t)) / (l ω)``, ``ω = 2π base_frequency``, random
    coefficients scaled so that ``q`` stays within 90 % of the joint's range (``±π`` when unlimited)."""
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
    t, q, qd, qdd = excitation(robot, seed=seed, **trajectory)
    tau = robot.inverse_dynamics(q, qd, qdd, friction=True) if friction else robot.inverse_dynamics(q, qd, qdd)
    rng = np.random.default_rng(seed + 1)
    sigma = noise * np.sqrt(np.mean(tau**2, axis=0))
    return Data(q=q, qd=qd, qdd=qdd, tau=tau + rng.normal(size=tau.shape) * sigma, t=t, derived=())


# ------------------------------------------------------------------------------------------ URDF out
def write_urdf(robot: Robot, path: str | Path, source: str | Path | None = None) -> None:
    """Writes the URDF ``source`` (default ``robot.urdf_path``) with the inertial elements of ``robot``'s links
    (:attr:`Robot.link_inertias`; see :meth:`Robot.inertia_with`) and its joints' damping and friction."""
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
        ET.SubElement(el, "inertia", ixx=f"{J[0, 0]:.17g}", ixy=f"{J[0, 1]:.17g}", ixz=f"{J[0, 2]:.17g}",
                      iyy=f"{J[1, 1]:.17g}", iyz=f"{J[1, 2]:.17g}", izz=f"{J[2, 2]:.17g}")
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


# ------------------------------------------------------------------------------------------ the command
def plot(fit_: Fit, tau: Array, t: Array | None, path: str | Path, joint_names: tuple[str, ...]) -> None:
    """Measured vs predicted torque, one panel per joint (matplotlib)."""
    try:
        import matplotlib
    except ImportError:
        raise ImportError("the figure needs matplotlib: pip install 'liescrew[plot]'") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = tau.shape[1]
    x = np.arange(len(tau)) if t is None else t
    fig, axes = plt.subplots(n, 1, figsize=(8, 1.6 * n + 0.6), sharex=True, squeeze=False)
    for j, ax in enumerate(axes[:, 0]):
        ax.plot(x, tau[:, j], lw=0.8, color="0.55", label="measured")
        ax.plot(x, fit_.prediction[:, j], lw=0.7, color="C3", label="predicted")
        ax.set_ylabel(joint_names[j], fontsize=7, rotation=0, ha="right")
        ax.tick_params(labelsize=7)
    axes[0, 0].legend(fontsize=7, loc="upper right")
    axes[0, 0].set_title(f"torque, measured vs predicted ({fit_.method}; relative error "
                         f"{100 * fit_.relative_error:.2f} %)", fontsize=9)
    axes[-1, 0].set_xlabel("t (s)" if t is not None else "sample")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def command(args) -> int:
    """``liescrew identify URDF [DATA.csv] [--simulate] …`` (see ``liescrew identify --help``)."""
    import sys

    from .errors import URDFError

    def fail(msg: str, code: int = 2) -> int:
        print(f"liescrew identify: {msg}", file=sys.stderr)
        return code

    if (args.data is None) == (not args.simulate):
        return fail("give a DATA.csv file or --simulate (not both)")
    if args.write_csv and not args.simulate:
        return fail("--write-csv writes the data of --simulate")
    try:
        robot = Robot.from_urdf(args.urdf)
        base = base_parameters(robot, friction=args.friction)
        if args.simulate:
            data = simulate(robot, noise=args.noise, friction=args.friction, seed=args.seed,
                            duration=args.duration, rate=args.rate)
            source = (f"simulated: Fourier-series excitation, {args.duration:g} s at {args.rate:g} Hz, torque noise "
                      f"{100 * args.noise:g} % of each joint's RMS (seed {args.seed})")
            if args.write_csv:
                write_csv(robot, args.write_csv, data.t, data.q, data.tau, data.qd, data.qdd)
                source += f"; written to {args.write_csv}"
        else:
            data = read_csv(robot, args.data, window=args.window, order=args.order)
            source = f"{args.data}: {len(data.q)} samples"
            if data.derived:
                source += (f"; {' and '.join(data.derived)} from q by a Savitzky–Golay filter (window {args.window}, "
                           f"order {args.order})")
        result = fit(robot, data.q, data.qd, data.qdd, data.tau, friction=args.friction, physical=args.physical,
                     base=base)
    except (FileNotFoundError, URDFError, ValueError) as e:
        return fail(str(e))
    print(f"{robot.name}: {robot.dof} dof, {base.count} base parameters of {len(base.parameter_names)} "
          f"(pivoted QR, tolerance {base.tolerance:g}){', with friction' if args.friction else ''}")
    print(f"data: {source}")
    print(f"fit: {result.method}, condition number {result.condition:.3g}, relative torque error "
          f"{100 * result.relative_error:.3g} %")
    print("RMS torque error per joint: " + ", ".join(f"{j} {e:.3g}" for j, e in zip(robot.joint_names, result.rms_error)))
    truth = base.of(robot.inertial_parameters(friction=args.friction)) if args.simulate else None
    print(result.report(truth))
    if truth is not None:
        err = np.abs(result.estimate - truth) / max(float(np.abs(truth).max()), 1e-300)
        z = np.abs(result.estimate - truth) / np.where(result.stderr > 0, result.stderr, np.inf)
        print(f"error against the truth: worst {err.max():.3g} of the largest base parameter; worst "
              f"{z.max():.3g} standard errors (median {np.median(z):.3g})")
    if result.problems:
        what = "the unconstrained estimate" if args.physical else "the estimate"
        print(f"{what} is NOT physically consistent (dependent parameters kept at the URDF's values):")
        for p in result.problems:
            print(f"  {p}")
        if args.physical:
            print("the physically consistent fit above replaces it")
    else:
        print("every body is physically consistent")
    if args.plot:
        try:
            plot(result, data.tau, data.t, args.plot, robot.joint_names)
        except ImportError as e:
            return fail(str(e))
        print(f"figure: {args.plot}")
    if args.write_urdf:
        if not result.physical:
            return fail("not writing the URDF: the estimate is not physically consistent (see above); use "
                        "--physical", code=1)
        new = result.robot()
        write_urdf(new, args.write_urdf)
        back = Robot.from_urdf(args.write_urdf)
        pred = back.inverse_dynamics(data.q, data.qd, data.qdd, friction=args.friction)
        rel = float(np.linalg.norm(data.tau - pred) / np.linalg.norm(data.tau))
        print(f"wrote {args.write_urdf}: it predicts the measured torques with relative error {100 * rel:.3g} %")
    return 0
