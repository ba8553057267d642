"""System identification: the inertial (and friction) parameters of a robot from measured motion and torques.

Inverse dynamics is linear in the ten numbers of every body (:mod:`liescrew.algorithms.regressor`), ``τ = Y(q, q̇, q̈) π``,
but not every column of ``Y`` is independent: a body's mass may only ever appear together with the next one's
(``m_3 + m_4``), a parameter of a body that a joint's motion never reveals drops out. What the data can
determine are the **base parameters** ``π_b = K π``, with ``Y π = Y_b π_b`` for every state:

- :func:`base_parameters` stacks ``Y`` over random states and factors it by QR with column pivoting,
  ``W P = Q R``. Columns whose pivot ``|R_kk|`` falls below ``tolerance · |R_11|`` (``tolerance = 1e-9`` unless
  given) depend on the ones before: ``π_b = π_1 + R_11⁻¹ R_12 π_2`` (independent ``π_1``, dependent ``π_2``), and
  ``Y_b`` is ``Y``'s independent columns. Coefficients below ``1e-10`` are zero; each base parameter is named by
  its combination (``"Izz_2 + 0.425 m_3"``), parameters ``m_i, mx_i, my_i, mz_i, Ixx_i, Ixy_i, Iyy_i, Ixz_i, Iyz_i,
  Izz_i`` of body ``i`` (the child link of joint ``i``, 1-based), ``Ia_j`` (the rotor inertia of a joint with an
  armature, :meth:`Robot.with_armature`: ``τ_j += Ia_j q̈_j``, a column of the regressor of its own), ``fv_j``
  (viscous) and ``fc_j`` (Coulomb). A joint's rotor is estimated when the prior robot has one there (give it a
  guess with ``robot.with_armature``); its column ``q̈_j`` may combine with a body's (``Izz`` of the first joint's
  body about a vertical axis moves with ``q̈_1`` alone: ``"Izz_1 + Ia_1"``).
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
  (``prior_weight``) fixes what the data cannot see. Armature and friction coefficients are squares ``φ²``,
  non-negative. It
  starts from the unconstrained estimate projected onto the consistent set and is solved by Levenberg–Marquardt
  (``scipy.optimize.least_squares``, ``method="lm"``) with the exact Jacobian ``Y ∂π/∂θ`` (no finite differences).

A mimic robot (``Robot.from_urdf(path, mimic=True)``) is identified in its independent coordinates: its
regressor is the tree's projected (``Gᵀ Y``), its parameters those of the tree's bodies, rotors and joints.
A floating robot is refused so far.

Measured data, their filter, excitation trajectories and the URDF writer: :mod:`liescrew.tools.identify_data`
(re-exported here); the ``liescrew identify`` command: :mod:`liescrew.cli.identify`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from liescrew.algorithms.regressor import physical_problem, triangle_problem
from liescrew.api.robot import Robot
from liescrew.tools.identify_data import check_robot

Array = NDArray[np.float64]

TOLERANCE = 1e-9
BODY_PARAMETERS = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")


def _layout(robot) -> tuple[int, tuple[int, ...], tuple[str, ...]]:
    """``(bodies, rotors, joints)`` of ``π``: the number of bodies (ten numbers each), the joints with an armature
    (indices into ``joints``: one parameter each, after the bodies), the joints with friction coefficients — a
    mimic robot's are its tree's."""
    from liescrew.algorithms.regressor import armature_joints
    from liescrew.api import _parameters

    tree = _parameters._tree(robot)
    return len(robot.parameter_bodies), armature_joints(tree), tuple(tree.joint_names)


def parameter_names(robot: Robot, friction: bool = False) -> tuple[str, ...]:
    """The names of ``π`` (:meth:`Robot.inertial_parameters`): ``m_1 … Izz_b`` (body ``i`` is
    ``robot.parameter_bodies[i − 1]``: a mimic robot's are its tree's), then ``Ia_j`` for each joint ``j`` with an
    armature (its rotor inertia; ``j`` 1-based in the tree's ``joint_names``), and with ``friction``
    ``fv_1 … fv_n, fc_1 … fc_n``."""
    check_robot(robot, "identify.parameter_names")
    nb, rotors, joints = _layout(robot)
    names = [f"{p}_{i + 1}" for i in range(nb) for p in BODY_PARAMETERS]
    names += [f"Ia_{j + 1}" for j in rotors]
    if friction:
        names += [f"fv_{j + 1}" for j in range(len(joints))] + [f"fc_{j + 1}" for j in range(len(joints))]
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
    robot_hash: str = ""  # model_hash of the robot they were computed for: refused for another (see check)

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

    def check(self, robot: Robot) -> None:
        """``ValueError`` unless these base parameters were computed for ``robot``'s model (:func:`model_hash`:
        its joints, kinematics and gravity, not its inertias, which are what identification estimates)."""
        _same_model(self.robot_hash, robot, self.friction, "the base parameters")


def model_hash(robot: Robot, friction: bool = False) -> str:
    """A SHA-256 of what the regressor's columns depend on: the robot's ``"identification"`` fields
    (:func:`liescrew.multibody.fingerprint.fingerprint`: its name, joint names and types, the arrays ``parent,
    screw, origin, gravity``, a floating base, which joints have a rotor, a mimic robot's map) and ``friction``
    (whether friction columns are included) — not the inertias, armature, damping or friction values, which
    identification estimates. A :class:`BaseParameters` or a :class:`Fit` carries the hash of its robot and is
    refused for another."""
    from liescrew.multibody.fingerprint import fingerprint

    return fingerprint(robot, "identification", f"friction={bool(friction)}")


def _same_model(have: str, robot: Robot, friction: bool, what: str) -> None:
    if have and have != model_hash(robot, friction):
        raise ValueError(
            f"{what} were computed for another robot (model hash {have[:12]}…) than {robot.name!r} "
            f"(hash {model_hash(robot, friction)[:12]}…: other joints, kinematics, gravity or rotors): compute "
            f"them for this robot (identify.base_parameters(robot))"
        )


def _term(c: float, name: str, first: bool) -> str:
    mag = abs(c)
    coef = "" if abs(mag - 1.0) < 1e-9 else f"{mag:.6g} "
    if first:
        return ("-" if c < 0 else "") + coef + name
    return (" - " if c < 0 else " + ") + coef + name


def base_parameters(
    robot: Robot, friction: bool = False, samples: int | None = None, seed: int = 0, tolerance: float = TOLERANCE
) -> BaseParameters:
    """The base parameters of ``robot``: QR with column pivoting of the regressor stacked over ``samples``
    random states (``q`` within the joint limits, else ±π; ``q̇``, ``q̈`` standard normal; default enough for
    about ten equations per parameter). ``tolerance``: the relative pivot below which a column is taken as
    dependent (a larger one finds fewer base parameters). See the module docstring."""
    import scipy.linalg

    from liescrew.multibody import checks

    check_robot(robot, "identify.base_parameters")
    n = robot.nv  # equations per state: one per (independent) joint
    friction = checks.flag(friction, "friction")
    names = parameter_names(robot, friction)
    p = len(names)
    seed = checks.seed(seed)
    tolerance = checks.tolerance(tolerance, "tolerance")
    need = math.ceil(p / max(n, 1))  # rows (samples × joints) at least the columns, or the rank is the rows'
    if samples is None:
        samples = max(32, math.ceil(10 * p / max(n, 1)))
    samples = checks.count(samples, "samples", maximum=10**7, what="states")
    if samples < need:
        raise ValueError(
            f"samples must be at least {need} for {robot.name!r} ({samples} × {n} joints = {samples * n} "
            f"equations for the regressor's {p} columns: fewer would decide the number of base "
            f"parameters, not the robot); the default is {max(32, math.ceil(10 * p / max(n, 1)))}"
        )
    checks.memory(8.0 * samples * n * p * 3, "samples", f"the stacked regressor of {samples} states")
    from liescrew.tools.validate import random_states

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
    return BaseParameters(
        matrix=K,
        independent=P1,
        dependent=np.sort(P2),
        names=tuple(labels),
        parameter_names=names,
        tolerance=tolerance,
        friction=friction,
        pivots=d / top,
        robot_hash=model_hash(robot, friction),
    )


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
    completed: bool = False  # pi is a consistent completion of the estimate (not the prior's dependent values)
    robot_hash: str = ""  # model_hash of the robot it was fitted for

    def check(self, robot: Robot) -> None:
        """``ValueError`` unless this fit was made for ``robot``'s model (:func:`model_hash`)."""
        _same_model(self.robot_hash, robot, self.base.friction, "this fit's parameters")

    def predict(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> Array:
        """The torques of the fitted parameters at other states ``(N, n)`` each: ``Y(q, q̇, q̈) π``."""
        arrays = _check_states(self.prior, q=q, qd=qd, qdd=qdd)
        return self.prior.regressor(arrays["q"], arrays["qd"], arrays["qdd"], friction=self.base.friction) @ self.pi

    def robot(self) -> Robot:
        """The prior robot with the parameters ``pi`` (:meth:`Robot.with_inertial_parameters`, which refuses a
        negative mass or an indefinite inertia but, as the URDF loader, not a broken triangle inequality: check
        :attr:`physical`)."""
        return self.prior.with_inertial_parameters(self.pi)

    def report(self, truth: ArrayLike | None = None) -> str:
        """A table of the base parameters: estimate, standard error (and truth, error)."""
        rows = [
            f"{'':>3}  {'base parameter':<44} {'estimate':>12} {'std. error':>11}"
            + (f" {'truth':>12} {'error':>10}" if truth is not None else "")
        ]
        tv = None if truth is None else np.asarray(truth, dtype=float)
        for k, name in enumerate(self.base.names):
            label = name if len(name) <= 44 else name[:41] + "..."
            line = f"{k + 1:3d}  {label:<44} {self.estimate[k]:12.6g} {self.stderr[k]:11.3g}"
            if tv is not None:
                line += f" {tv[k]:12.6g} {self.estimate[k] - tv[k]:10.3g}"
            rows.append(line)
        return "\n".join(rows)


def _check_states(robot: Robot, **arrays: ArrayLike) -> dict[str, Array]:
    """The samples ``(N, n)`` each through the state policy (:func:`liescrew.api.policy.as_state`: numbers, the
    robot's size), then one row per sample, the same ``N`` for all, no NaN row."""
    from liescrew.api.policy import as_state

    n = robot.nv
    out = {}
    for name, a in arrays.items():
        x = as_state(a, name, robot.space)
        if x.ndim != 2:
            raise ValueError(
                f"{name} must have shape (samples, {n}) (one row per sample, one column per joint of "
                f"{robot.name!r}), got {x.shape}"
            )
        out[name] = x
    N = {x.shape[0] for x in out.values()}
    if len(N) != 1:
        raise ValueError(
            "q, qd, qdd and tau must have the same number of samples, got "
            + ", ".join(f"{k} {v.shape[0]}" for k, v in out.items())
        )
    bad = np.zeros(next(iter(N)), dtype=bool)
    for x in out.values():
        bad |= ~np.all(np.isfinite(x), axis=1)
    if bad.any():
        rows = np.nonzero(bad)[0]
        shown = ", ".join(str(int(r)) for r in rows[:10]) + (" …" if len(rows) > 10 else "")
        raise ValueError(f"{len(rows)} sample(s) hold NaN or inf (rows {shown}, counted from 0): drop or repair them")
    return out


def fit(
    robot: Robot,
    q: ArrayLike,
    qd: ArrayLike,
    qdd: ArrayLike,
    tau: ArrayLike,
    weights: ArrayLike | None = None,
    *,
    friction: bool = False,
    physical: bool = False,
    base: BaseParameters | None = None,
    prior_weight: float = 1e-4,
) -> Fit:
    """Least-squares estimate of the base parameters from ``N`` samples, each array ``(N, n)``.

    ``weights``: ``(n,)`` per joint or ``(N, n)`` per sample, the weight ``w`` of each equation in
    ``Σ w (τ − Y_b π_b)²`` (e.g. ``1/σ_j²``); uniform if ``None``. ``friction``: also viscous and Coulomb
    coefficients. ``physical``: the physically consistent fit (module docstring). ``robot`` is the prior: its
    parameters fill what the data cannot determine.

    Raises ``ValueError`` for NaN rows, wrong shapes, too few samples or data that leave a base parameter
    undetermined (not exciting enough), naming the problem.
    """
    friction, physical, prior_weight = _fit_arguments(robot, friction, physical, base, prior_weight)
    arrays = _check_states(robot, q=q, qd=qd, qdd=qdd, tau=tau)
    q, qd, qdd, tau = arrays["q"], arrays["qd"], arrays["qdd"], arrays["tau"]
    N, n = q.shape
    base = base_parameters(robot, friction=friction) if base is None else base
    _check_equations(base, friction, N, n)
    sw = _root_weights(weights, N, n)
    Y = robot.regressor(q, qd, qdd, friction=friction)  # (N, n, p)
    A = base.regressor(Y).reshape(N * n, base.count) * sw[:, None]
    b = tau.reshape(-1) * sw
    est, stderr, s = _least_squares(base, A, b)
    prior_pi = robot.inertial_parameters(friction=friction)
    pi, problems, completed = _full_parameters(robot, base, est, prior_pi, look_further=not physical)
    method = "least squares"
    if physical:
        pi = _physical_estimate(robot, Y.reshape(N * n, -1) * sw[:, None], b, prior_pi, prior_weight, pi)
        method = "physically consistent (log-Cholesky)"
        est = base.of(pi)
    pred = (Y @ pi) if physical else base.regressor(Y) @ est
    err = tau - pred
    return Fit(
        base=base,
        estimate=est,
        stderr=stderr,
        pi=pi,
        prediction=pred,
        rms_error=np.sqrt(np.mean(err**2, axis=0)),
        relative_error=float(np.linalg.norm(err) / max(np.linalg.norm(tau), 1e-300)),
        condition=float(s[0] / s[-1]),
        physical=physical or not problems,
        problems=problems,
        method=method,
        prior=robot,
        completed=completed,
        robot_hash=model_hash(robot, friction),
    )


def _fit_arguments(
    robot: Robot, friction: bool, physical: bool, base: BaseParameters | None, prior_weight: float
) -> tuple[bool, bool, float]:
    """:func:`fit`'s robot, flags, ``prior_weight`` and ``base`` checked (``base`` computed for this robot's
    model); returns ``(friction, physical, prior_weight)``."""
    from liescrew.multibody import checks

    check_robot(robot, "identify.fit")
    friction, physical = checks.flag(friction, "friction"), checks.flag(physical, "physical")
    prior_weight = checks.number(prior_weight, "prior_weight", positive=True)
    if base is not None and not isinstance(base, BaseParameters):
        raise TypeError(
            f"base must be identify.BaseParameters (from base_parameters(robot)), got {type(base).__name__}"
        )
    if base is not None:
        base.check(robot)
    return friction, physical, prior_weight


def _check_equations(base: BaseParameters, friction: bool, N: int, n: int) -> None:
    """``ValueError`` unless ``base`` has the fit's friction columns and ``N`` samples of ``n`` joints give at
    least as many equations as there are base parameters."""
    if base.friction != friction:
        raise ValueError(
            f"the base parameters were computed with friction={base.friction}, the fit asks friction={friction}"
        )
    r = base.count
    if N * n < r:
        raise ValueError(
            f"too few samples: {N} samples × {n} joints = {N * n} equations for {r} base parameters "
            f"(need at least {math.ceil(r / n)} samples, many more for a useful estimate)"
        )


def _root_weights(weights: ArrayLike | None, N: int, n: int) -> Array:
    """``√w`` of every equation, ``(N n,)`` in the samples' row order, from ``weights`` ``(n,)``, ``(N, n)`` or
    ``None`` (uniform); ``ValueError`` unless positive, finite and of one of those shapes."""
    if weights is None:
        w = np.ones((N, n))
    else:
        try:
            w = np.broadcast_to(np.asarray(weights, dtype=float), (N, n))
        except ValueError:
            w = None
        if w is None or not np.all(np.isfinite(w)) or np.any(w <= 0):
            raise ValueError(f"weights must be positive and finite, of shape ({n},) or ({N}, {n})")
    return np.sqrt(w).reshape(-1)


def _least_squares(base: BaseParameters, A: Array, b: Array) -> tuple[Array, Array, Array]:
    """``min ‖A π_b − b‖`` by SVD: ``(π̂_b (r,), standard errors (r,), singular values of A)``. Data whose
    ``A`` is rank-deficient are a ``ValueError`` naming base parameters they leave undetermined (pivoted QR)."""
    r = base.count
    U, s, Vt = np.linalg.svd(A, full_matrices=False)
    if s.size == 0 or s[-1] <= 1e-10 * s[0]:
        import scipy.linalg

        _, R, P = scipy.linalg.qr(A, mode="economic", pivoting=True)
        d = np.abs(np.diag(R))
        missing = [base.names[P[k]] for k in range(r) if d[k] <= 1e-10 * d[0]]
        raise ValueError(
            f"the data do not excite every base parameter: {len(missing)} of {r} are not determined "
            f"(e.g. {', '.join(missing[:4])}); use a richer trajectory (more joints moving, larger "
            "velocities and accelerations)"
        )
    est = Vt.T @ ((U.T @ b) / s)
    res = b - A @ est
    dof = A.shape[0] - r
    sigma2 = float(res @ res) / dof if dof > 0 else float("nan")
    return est, np.sqrt(sigma2 * np.sum((Vt.T / s) ** 2, axis=1)), s


def _full_parameters(
    robot: Robot, base: BaseParameters, est: Array, prior: Array, *, look_further: bool
) -> tuple[Array, tuple[str, ...], bool]:
    """``(π, its problems, completed)``: a full ``π`` with ``K π = est``, the dependent parameters at the prior's
    values (:func:`_distribute`). If that ``π`` is not physical and ``look_further``, a consistent ``π`` with the
    same ``K π`` where there is one (:func:`_consistent_completion`; ``completed`` true)."""
    pi = _distribute(base, est, prior)
    problems = tuple(_problems(robot, pi))
    if problems and look_further:
        better = _consistent_completion(robot, base, est, prior)
        if better is not None:
            return better, (), True
    return pi, problems, False


def _physical_estimate(robot: Robot, A: Array, b: Array, prior: Array, prior_weight: float, start: Array) -> Array:
    """The physically consistent ``π`` (:func:`_physical_fit` of the weighted full regressor ``A`` and torques
    ``b``); a ``RuntimeError`` should the optimiser return one that is not physical (the parametrisation makes
    that impossible unless it failed)."""
    pi = _physical_fit(robot, A, b, prior, prior_weight, start)
    still = _problems(robot, pi)
    if still:
        raise RuntimeError("the physically consistent fit returned unphysical parameters: " + "; ".join(still))
    return pi


def _distribute(base: BaseParameters, est: Array, prior: Array) -> Array:
    """A full ``π`` with ``K π = est``: dependent parameters keep the prior, the independent ones make up the rest."""
    pi = np.array(prior, dtype=float)
    dep = base.dependent
    pi[base.independent] = est - base.matrix[:, dep] @ prior[dep]
    return pi


def _problems(robot: Robot, pi: Array) -> list[str]:
    """What is not physical in ``π``: a body (:func:`physical_problem`, :func:`triangle_problem`), a negative
    armature or friction coefficient."""
    nb, rotors, joints = _layout(robot)
    bodies = robot.parameter_bodies
    out = []
    for i in range(nb):
        for check in (physical_problem, triangle_problem):
            msg = check(pi[10 * i : 10 * i + 10])
            if msg:
                out.append(f"body {i + 1} ({bodies[i]!r}): {msg}")
                break
    k0 = 10 * nb
    for c, joint in enumerate(rotors):
        if pi[k0 + c] < 0:
            out.append(f"joint {joint + 1} ({joints[joint]!r}): negative armature {pi[k0 + c]:.4g}")
    k0 += len(rotors)
    n = len(joints)
    if pi.size > k0:
        for kind, k in (("viscous", k0), ("Coulomb", k0 + n)):
            for j in np.nonzero(pi[k : k + n] < 0)[0]:
                out.append(f"joint {j + 1} ({joints[j]!r}): negative {kind} friction {pi[k + j]:.4g}")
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
    return np.concatenate(
        [
            J[..., 3, 3, None],
            J[..., :3, 3],
            np.stack([Ib[..., 0, 0], Ib[..., 0, 1], Ib[..., 1, 1], Ib[..., 0, 2], Ib[..., 1, 2], Ib[..., 2, 2]], -1),
        ],
        -1,
    )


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


_THETA_BOUND = 30.0  # |log-diagonal| of a body's log-Cholesky factor: exp(±30) spans any mass or inertia there is
# the continuation of the physically consistent fit: the prior's pull is divided by these factors in turn, each
# stage starting from the last, so that what the data determine is fitted to ~1e-10 while what they cannot see
# stays where the first (prior-weighted) stage put it
_CONTINUATION = (1.0, 1e-4, 1e-8)


def _physical_fit(robot: Robot, A: Array, b: Array, prior: Array, prior_weight: float, start: Array) -> Array:
    """``min ‖A π(x) − b‖² / ‖b‖² + w / p · ‖(π(x) − π_prior) / s‖²`` over log-Cholesky coordinates of each
    body and friction coefficients ``φ²``, from ``start`` (projected onto the consistent set: pseudo-inertia
    eigenvalues raised to ≥ 1e-6 of its scale), for ``w = prior_weight`` and then ``w`` divided by each factor of
    :data:`_CONTINUATION` (warm-started): the last stage's bias towards the prior in what the data determine is
    ``~1e-8 prior_weight``. ``A, b`` are data (the weighted regressor and torques) or ``K, π_b`` (a consistent
    ``π`` reproducing base parameters). Trust-region reflective least squares (``scipy.optimize.least_squares``,
    ``method="trf"``) with the exact Jacobian ``A ∂π/∂θ``; the log-diagonal entries are bounded by
    ``±_THETA_BOUND``, so no step overflows."""
    import scipy.optimize

    n = _layout(robot)[0]  # bodies; the armature and friction coefficients after them are squares φ²
    p = prior.size
    nb = 10 * n
    scale_b = max(float(np.linalg.norm(b)), 1e-300)
    s = np.maximum(np.abs(prior), 1e-3 * max(float(np.abs(prior[:nb]).max(initial=0.0)), 1e-9))
    # ‖A π − b‖² = ‖R π − Qᵀ b‖² + const with A = Q R: the data enter through min(rows, p) rows only
    Q, R = np.linalg.qr(A)
    A, b = R, Q.T @ b
    fr0 = np.maximum(start[nb:], 1e-6 * max(float(np.abs(start[nb:]).max(initial=0.0)), 1e-6))
    x = np.concatenate([_theta_of(start[:nb].reshape(n, 10)).reshape(-1), np.sqrt(fr0)])
    diag = np.zeros(p, dtype=bool)
    for i in range(n):
        diag[10 * i : 10 * i + 4] = True
    lo = np.where(diag, -_THETA_BOUND, -np.inf)
    hi = np.where(diag, _THETA_BOUND, np.inf)
    x = np.clip(x, lo + 1e-12, hi - 1e-12)

    def unpack(x):
        pib, dpi = _pi_of_theta(x[:nb].reshape(n, 10))
        return np.concatenate([pib.reshape(-1), x[nb:] ** 2]), dpi

    for factor in _CONTINUATION:
        lam = math.sqrt(prior_weight * factor / p)

        def residual(x, lam=lam):
            pi, _ = unpack(x)
            return np.concatenate([(A @ pi - b) / scale_b, lam * (pi - prior) / s])

        def jacobian(x, lam=lam):
            _, dpi = unpack(x)
            D = np.zeros((p, p))  # ∂π/∂x: block diagonal per body, 2 φ for friction
            for i in range(n):
                D[10 * i : 10 * i + 10, 10 * i : 10 * i + 10] = dpi[i]
            D[nb:, nb:] = np.diag(2.0 * x[nb:])
            return np.concatenate([A @ D / scale_b, lam * D / s[:, None]])

        with np.errstate(all="ignore"):
            sol = scipy.optimize.least_squares(
                residual,
                x,
                jac=jacobian,
                bounds=(lo, hi),
                method="trf",
                xtol=1e-14,
                ftol=1e-14,
                gtol=1e-14,
                max_nfev=2000,
                x_scale="jac",
            )
        if np.all(np.isfinite(sol.x)):
            x = sol.x
    return unpack(x)[0]


def _consistent_completion(robot: Robot, base: BaseParameters, est: Array, prior: Array) -> Array | None:
    """A physically consistent full ``π`` with ``K π = est`` (to ``1e-9`` relative), found from the prior by the
    log-Cholesky fit of ``K π(θ)`` to ``est``; ``None`` when the search ends without one (then perhaps none
    exists: the base parameters themselves are not physical)."""
    start = _distribute(base, est, prior)
    pi = _physical_fit(robot, base.matrix, est, prior, 1e-6, start)
    gap = float(np.abs(base.of(pi) - est).max() / max(1.0, float(np.abs(est).max())))
    if gap > 1e-9 or _problems(robot, pi):
        return None
    return pi


from liescrew.tools.identify_data import Data, differentiate, excitation, read_csv, simulate, write_csv, write_urdf  # noqa: E402

__all__ = [
    "BaseParameters",
    "Data",
    "Fit",
    "base_parameters",
    "differentiate",
    "excitation",
    "fit",
    "parameter_names",
    "physical_problem",
    "read_csv",
    "simulate",
    "triangle_problem",
    "write_csv",
    "write_urdf",
]
