"""A property over the public API (issue 24): arguments drawn from valid and invalid ranges — NaN, inf, negative,
zero, huge, the wrong length, the wrong type, a list where a mapping belongs — and every call either

- returns finite numbers equal to the generic backend's (relative 1e-9, ``max|x − ref| / max(1, max|ref|)``), or
- returns NaN rows exactly where an input row held a NaN or an infinity (the state policy), or
- raises one of the documented exception types (``TypeError``, ``ValueError`` and its subclasses ``URDFError``,
  ``SweepError``, ``LinAlgError``) whose message names the argument,

never anything else, and never a hang (each call under a 120 s alarm: a hang, not a slow machine).

Every Robot method drawn here is drawn with every kind of state, non-numeric ones included (the state policy,
``liescrew.api.policy``), and the derivatives with the wrenches and smoothing of what they differentiate.
"""

from __future__ import annotations

import math
import re
import signal
import warnings
from contextlib import contextmanager

import numpy as np
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from liescrew import Robot, robots
from liescrew.multibody import checks
from liescrew.tools import identify
from liescrew.tools import validate as V
from liescrew.tools.sweep import sweep

DOCUMENTED = (TypeError, ValueError)  # URDFError, SweepError, LinAlgError are ValueErrors
SETTINGS = settings(
    max_examples=25,
    deadline=None,
    derandomize=True,
    phases=(Phase.explicit, Phase.reuse, Phase.generate),
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.function_scoped_fixture],
)

ARM = Robot.from_urdf(robots.find("3r"))
GENERIC = ARM.with_backend("generic")
N = ARM.dof
LINKS = ("link1", "link2", "link3", "tool")


@contextmanager
def alarm(seconds: float = 120.0):
    def hang(signum, frame):
        raise TimeoutError(f"the call did not return within {seconds:g} s")

    old = signal.signal(signal.SIGALRM, hang)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


# ---------------------------------------------------------------------------------------------- draws
NON_NUMERIC = ("abc", None, {"a": 1}, ["x"] * N, object())


def state(n: int = N, numeric_only: bool = False):
    """A state argument ``(…, n)``: valid (one or a batch, moderate or huge), with non-finite rows, the wrong
    length, or (unless ``numeric_only``) not numbers at all. Draws ``(value, kind)``, kind one of ``valid``,
    ``holes``, ``wrong``."""
    finite = st.floats(-3.0, 3.0, allow_nan=False)
    one = st.lists(finite, min_size=n, max_size=n).map(np.array)
    batch = (
        st.integers(1, 4)
        .flatmap(lambda b: st.lists(st.lists(finite, min_size=n, max_size=n), min_size=b, max_size=b))
        .map(np.array)
    )
    options = [
        one.map(lambda x: (x, "valid")),
        batch.map(lambda x: (x, "valid")),
        st.tuples(batch, st.sampled_from([np.nan, np.inf, -np.inf]), st.integers(0, 3), st.integers(0, n - 1)).map(
            lambda t: (_hole(*t), "holes")
        ),
        st.sampled_from([n - 1, n + 1, 1]).filter(lambda k: k != n).map(lambda k: (np.zeros(k), "wrong")),
        st.just((np.full(n, 1e6), "valid")),
    ]
    if not numeric_only:
        options.append(st.sampled_from(NON_NUMERIC).map(lambda v: (v, "wrong")))
    return st.one_of(*options)


def _hole(x: np.ndarray, value: float, row: int, col: int) -> np.ndarray:
    x = np.array(x, dtype=float)
    x[min(row, len(x) - 1), col] = value
    return x


BAD_SCALARS = (0.0, -1.0, -1e300, math.nan, math.inf, -math.inf, "1", True, [1.0])


def positive(low: float = 1e-6, high: float = 1e3):
    """A positive finite number (valid) or one of BAD_SCALARS (invalid): ``(value, valid)``."""
    return st.one_of(
        st.floats(low, high).map(lambda x: (x, True)),
        st.just((1e300, True)),
        st.sampled_from(BAD_SCALARS).map(lambda x: (x, False)),
    )


def _rows(x) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    return ~np.isfinite(a).all(axis=-1).reshape(-1)


def judge(call, reference, names: tuple[str, ...], states: dict, invalid: bool = False) -> None:
    """Runs ``call()`` and checks the outcome against ``reference()`` (the generic backend) and the rules of the
    module docstring; ``states``: the state arguments ``{name: (value, kind)}``; ``invalid``: some argument is
    out of its range, so the call must refuse it. Any breach is an ``AssertionError``."""
    wrong = invalid or any(k == "wrong" for _, k in states.values())
    try:
        with alarm(), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            out = call()
    except DOCUMENTED as e:
        msg = str(e)
        assert any(re.search(rf"(?<![\w]){re.escape(n)}(?![\w])", msg) for n in names), (
            f"{type(e).__name__} does not name any of {names}: {msg}"
        )
        return
    except AssertionError:
        raise
    except BaseException as e:  # noqa: BLE001 - anything else breaks the property
        raise AssertionError(f"undocumented {type(e).__name__}: {e}") from None
    assert not wrong, f"an invalid argument was accepted (returned {type(out).__name__})"
    outs = out if isinstance(out, tuple) else (out,)
    holes = [_rows(v) for v, k in states.values() if k == "holes"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        refs = reference()
    refs = refs if isinstance(refs, tuple) else (refs,)
    for o, ref in zip(outs, refs):
        o, ref = np.asarray(o, dtype=float), np.asarray(ref, dtype=float)
        assert o.shape == ref.shape, (o.shape, ref.shape)
        if not holes:
            assert np.all(np.isfinite(o)), f"a non-finite output for finite input: {o}"
            scale = max(1.0, float(np.abs(ref).max(initial=0.0)))
            assert float(np.abs(o - ref).max(initial=0.0)) / scale <= 1e-9, "differs from the generic backend"
            continue
        bad = np.zeros(max(len(h) for h in holes), dtype=bool)
        for h in holes:
            bad = bad | h if len(h) == len(bad) else bad | h.any()
        flat = o.reshape(len(bad), -1)
        assert np.all(np.isnan(flat[bad])), "a row with a non-finite input is not NaN"
        assert np.all(np.isfinite(flat[~bad])), "a finite row became non-finite"


# ---------------------------------------------------------------------------------------------- the Robot
@settings(SETTINGS, max_examples=10)  # seven methods on three drawn states: 2 s an example
@given(q=state(), qd=state(), qdd=state())
def test_state_methods(q, qd, qdd):
    for method, args, names in [
        ("mass_matrix", (q,), ("q",)),
        ("gravity_vector", (q,), ("q",)),
        ("potential_energy", (q,), ("q",)),
        ("coriolis_matrix", (q, qd), ("q", "qd")),
        ("kinetic_energy", (q, qd), ("q", "qd")),
        ("inverse_dynamics", (q, qd, qdd), ("q", "qd", "qdd")),
        ("forward_dynamics", (q, qd, qdd), ("q", "qd", "tau")),
    ]:
        values = tuple(a[0] for a in args)
        states = dict(zip(names, args))
        judge(
            lambda: getattr(ARM, method)(*values),
            lambda: getattr(GENERIC, method)(*values),
            names + ("states", "leading"),
            states,
        )


@SETTINGS
@given(qd=state(numeric_only=True), smoothing=st.one_of(st.just((None, True)), positive(1e-3, 10.0)))
def test_friction_torque(qd, smoothing):
    s, ok = smoothing
    judge(
        lambda: ARM.friction_torque(qd[0], s),
        lambda: GENERIC.friction_torque(qd[0], s),
        ("qd", "smoothing"),
        {"qd": qd},
        invalid=not ok,
    )


WRENCHES = [  # (value, valid)
    (None, True),
    ({"link3": np.array([0.1, 0.0, 0.0, 0.0, 0.0, 1.0])}, True),
    ({"link3": np.array([0.0, 0.0, 0.0, 0.0, 0.0, np.nan])}, False),
    ({"lnk3": np.zeros(6)}, False),
    ({"link3": np.zeros(5)}, False),
    ({"link3": "abc"}, False),
    ([("link3", np.zeros(6))], False),
    ("link3", False),
]


@SETTINGS
@given(
    q=state(numeric_only=True),
    qd=state(numeric_only=True),
    wrenches=st.sampled_from(WRENCHES),
    smoothing=st.one_of(st.just((None, True)), positive(1e-3, 1.0)),
)
def test_external_torque(q, qd, wrenches, smoothing):
    (w, w_ok), (s, s_ok) = wrenches, smoothing
    kw = dict(wrenches=w, friction=s is not None, friction_smoothing=s)
    judge(
        lambda: ARM.external_torque(q[0], qd[0], **kw),
        lambda: GENERIC.external_torque(q[0], qd[0], **kw),
        ("q", "qd", "wrenches", "friction_smoothing", "link", "lnk3", "link3", "wrench"),
        {"q": q, "qd": qd},
        invalid=not (w_ok and s_ok),
    )
    # the derivatives run the checks of what they differentiate
    judge(
        lambda: ARM.inverse_dynamics_derivatives(q[0], qd[0], qd[0], **kw),
        lambda: GENERIC.inverse_dynamics_derivatives(q[0], qd[0], qd[0], **kw),
        ("q", "qd", "qdd", "wrenches", "friction_smoothing", "link", "lnk3", "link3", "wrench"),
        {"q": q, "qd": qd, "qdd": qd},
        invalid=not (w_ok and s_ok),
    )


@SETTINGS
@given(
    q=state(numeric_only=True),
    link=st.sampled_from([(x, True) for x in LINKS] + [("lnk3", False), ("", False), (None, False), (3, False)]),
    frame=st.sampled_from(
        [("world", True), ("local", True), ("local_world_aligned", True), ("wrold", False), (None, False)]
    ),
)
def test_kinematics(q, link, frame):
    (l, l_ok), (f, f_ok) = link, frame
    judge(
        lambda: ARM.jacobian(q[0], l, f),
        lambda: GENERIC.jacobian(q[0], l, f),
        ("q", "link", "frame", str(l), str(f)),
        {"q": q},
        invalid=not (l_ok and f_ok),
    )
    judge(
        lambda: ARM.link_pose(q[0], l),
        lambda: GENERIC.link_pose(q[0], l),
        ("q", "link", str(l)),
        {"q": q},
        invalid=not l_ok,
    )


@SETTINGS
@given(
    gravity=st.sampled_from(
        [((0.0, 0.0, -9.81), True), ((0.0, np.nan, 0.0), False), ((1.0, 2.0), False), ("down", False), (None, False)]
    ),
    per_joint=st.sampled_from(
        [
            ({"joint2": 0.3}, True),
            ({"joint9": 0.3}, False),
            ([0.1, 0.2, 0.3], True),
            ([0.1], False),
            ({"joint2": -1.0}, False),
            ({"joint2": np.inf}, False),
            ("0.1", False),
        ]
    ),
)
def test_robot_variants(gravity, per_joint):
    (g, g_ok), (d, d_ok) = gravity, per_joint
    for names, call, ok in (
        (("gravity",), lambda: ARM.with_gravity(g), g_ok),
        (("damping", "joint9"), lambda: ARM.with_friction(damping=d), d_ok),
        (("armature", "joint9"), lambda: ARM.with_armature(d), d_ok),
    ):
        judge(
            lambda: call().mass_matrix(np.zeros(N)),
            lambda: call().with_backend("generic").mass_matrix(np.zeros(N)),
            names,
            {},
            invalid=not ok,
        )


# ---------------------------------------------------------------------------------------------- issue 24's surfaces
@SETTINGS
@given(q=state(), v=state())
def test_pinocchio_conversions(q, v):
    (qv, qk), (vv, vk) = q, v
    valid = qk != "wrong" and (vk != "wrong" or vv is None)  # v is optional (None: no velocity)
    out = outcome(lambda: V.from_pinocchio(ARM, *V.to_pinocchio(ARM, qv, vv)), ("q", "v", "q_pin", "v_pin"), valid)
    if out is not None:  # the round trip gives back the same numbers (a non-finite value stays where it was)
        assert (out[1] is None) == (vv is None)
        for back, given_ in zip(out, (qv, vv) if vv is not None else (qv,)):
            given_ = np.asarray(given_, dtype=float)
            ok = np.isfinite(given_)
            assert back.shape == given_.shape and np.array_equal(back[ok], given_[ok])


def nonnegative(high: float):
    """``0``, a positive number up to ``high`` (valid) or one of BAD_SCALARS but 0 (invalid): ``(value, valid)``."""
    return st.one_of(
        st.just((0.0, True)),
        st.floats(1e-6, high).map(lambda x: (x, True)),
        st.sampled_from([x for x in BAD_SCALARS if x != 0.0]).map(lambda x: (x, False)),
    )


COUNTS = st.one_of(
    st.integers(1, 40).map(lambda k: (k, True)),
    st.just((10**6, True)),
    st.sampled_from([0, -3, 10**13, 2.5, "10", True, math.nan]).map(lambda k: (k, False)),
)
SEEDS = st.one_of(
    st.integers(0, 2**63 - 1).map(lambda k: (k, True)),
    st.sampled_from([-1, 2**64, None, 1.5, "1"]).map(lambda k: (k, False)),
)


def outcome(call, names: tuple[str, ...], valid: bool):
    """``call()``'s result, or ``None`` after a documented refusal naming one of ``names``; an invalid argument
    must be refused, anything else is an ``AssertionError``."""
    try:
        with alarm(), warnings.catch_warnings():
            warnings.simplefilter("error")  # nothing leaks from inside
            out = call()
    except DOCUMENTED as e:
        assert re.search(r"\b(" + "|".join(map(re.escape, names)) + r")\b", str(e)), str(e)
        return None
    except BaseException as e:  # noqa: BLE001
        raise AssertionError(f"undocumented {type(e).__name__}: {e}") from None
    assert valid, "an invalid argument was accepted"
    return out


@SETTINGS
@given(samples=COUNTS, seed=SEEDS, tolerance=st.one_of(positive(1e-12, 1e-6), st.just((2.0, False))))
def test_identify_base_parameters(samples, seed, tolerance):
    (n, n_ok), (sd, sd_ok), (tol, tol_ok) = samples, seed, tolerance
    enough = n_ok and n * N >= 30  # fewer equations than the regressor's 30 columns: refused
    base = outcome(
        lambda: identify.base_parameters(ARM, samples=n if n != 10**6 else 40, seed=sd, tolerance=tol),
        ("samples", "seed", "tolerance"),
        enough and sd_ok and tol_ok and tol <= 1.0,
    )
    if base is not None:
        assert base.count == 15  # the 3R arm's 15 base parameters, whatever the states


@SETTINGS
@given(noise=nonnegative(0.1), rate=positive(1.0, 200.0), duration=positive(0.5, 3.0), seed=SEEDS)
def test_identify_simulated_data(noise, rate, duration, seed):
    (nz, nz_ok), (r, r_ok), (d, d_ok), (sd, sd_ok) = noise, rate, duration, seed
    small = r_ok and d_ok and r * d <= 10**7  # more samples than 10⁷: refused, not allocated
    data = outcome(
        lambda: identify.simulate(ARM, noise=nz, rate=r, duration=d, seed=sd),
        ("noise", "rate", "duration", "seed"),
        nz_ok and small and sd_ok,
    )
    if data is not None:
        assert all(np.all(np.isfinite(x)) for x in (data.q, data.qd, data.qdd, data.tau)) and len(data.q) >= 1


@SETTINGS
@given(
    window=st.one_of(
        st.integers(-3, 15).map(lambda w: (w, w >= 3)), st.sampled_from([(None, False), (7.5, False), ("11", False)])
    ),
    order=st.one_of(st.integers(-2, 8).map(lambda k: (k, k >= 2)), st.sampled_from([(None, False), (2.5, False)])),
)
def test_identify_differentiate(window, order):
    (w, w_ok), (k, k_ok) = window, order
    valid = w_ok and k_ok and w % 2 == 1 and w > k
    t = np.arange(30) * 0.01
    q = np.sin(np.outer(t, [1.0, 2.0, 3.0]))
    out = outcome(lambda: identify.differentiate(t, q, window=w, order=k), ("window", "order"), valid)
    if out is not None:
        assert all(np.all(np.isfinite(x)) and x.shape == q.shape for x in out)


RANGES = [
    (None, True),
    ({"qd": 0.5}, True),
    ({"q": (-1.0, 1.0)}, True),
    ({"qd": np.nan}, False),
    ({"qx": 1.0}, False),
    ({"q": (1.0, -1.0)}, False),
    ({"base_position": 1.0}, False),
    ({"qd": [0.1, 0.2, 0.3, 0.4]}, False),
    ({"qd": [0.1, 0.2]}, True),
]  # two values: (low, high)


@settings(max_examples=15, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(
    samples=COUNTS,
    chunk=st.one_of(
        st.integers(1, 50).map(lambda c: (c, True)),
        st.sampled_from([(0, False), (-1, False), (2.0, False), (None, False)]),
    ),
    seed=SEEDS,
    ranges=st.sampled_from(RANGES),
)
def test_sweep_arguments(samples, chunk, seed, ranges):
    (n, n_ok), (c, c_ok), (sd, sd_ok), (r, r_ok) = samples, chunk, seed, ranges
    n = 60 if n == 10**6 else n  # a big count that is valid: kept small here (the refusals are arithmetic)
    valid = n_ok and c_ok and sd_ok and r_ok and -(-n // c) <= 100_000 if n_ok and c_ok else False
    res = outcome(
        lambda: sweep(
            ARM, n, terms=("ID",), chunk=c, seed=sd, reduce=("max_abs_tau",), ranges=r, scheduler="synchronous"
        ),
        ("samples", "chunk", "seed", "ranges"),
        valid,
    )
    if res is not None:
        red = res.reductions["max_abs_tau"]
        assert np.all(np.isfinite(red["value"])) and red["skipped"] == 0


@SETTINGS
@given(value=st.one_of(st.floats(-1e3, 1e3), st.integers(-10, 10), st.sampled_from(BAD_SCALARS + (None, 1e300))))
def test_checks_return_canonical_values_or_name_the_argument(value):
    for check in (
        lambda: checks.number(value, "arg"),
        lambda: checks.count(value, "arg"),
        lambda: checks.seed(value, "arg"),
        lambda: checks.tolerance(value, "arg"),
        lambda: checks.rate(value, "arg"),
        lambda: checks.order(value, "arg"),
    ):
        try:
            out = check()
        except DOCUMENTED as e:
            assert str(e).startswith("arg "), str(e)
            continue
        assert isinstance(out, (int, float)) and math.isfinite(out)
