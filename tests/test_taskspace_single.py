"""The task methods' one-configuration shortcut (liescrew.api.policy._task_single): one ordinary configuration goes
straight into the generated kernel, its checks compiled with it. It must give the full path's answer, and decline
(``None``: the full path runs) for anything else — NaN, a non-unit quaternion, a singular task, redundant contacts,
bad arguments — so that the full path's errors and NaN rows still apply."""

from __future__ import annotations

import numpy as np
import pytest

from liescrew import Robot, robots
from liescrew.api import policy

FEET = ["FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT"]
LWA = "local_world_aligned"


def single(r, method, *args, **kwargs):
    """The shortcut's own answer (``None``: it declines), without the full path behind it."""
    fn = getattr(type(r), method)
    return policy._task_single(r, method, fn.__shortcut__, len(fn.__states__), args, kwargs)


def rel(a, b) -> float:
    a, b = np.asarray(a), np.asarray(b)
    return float(np.abs(a - b).max() / max(1.0, np.abs(b).max()))


def calls(link, other, contacts):
    """(method, arguments after the states, states used) of every task method with a shortcut."""
    return [
        ("frame_velocity", (link, "world"), "qv"),
        ("frame_velocity", (other, LWA), "qv"),
        ("frame_acceleration", (link, "local", "classical"), "qva"),
        ("frame_acceleration", (other, LWA), "qva"),
        ("jacobian_derivative", (link, "local"), "qv"),
        ("frame_bias_acceleration", (link, LWA), "qv"),
        ("frame_bias_acceleration", (other, "world"), "qv"),
        ("operational_space_inertia", (link, LWA), "q"),
        ("operational_space_inertia", ([link, other], "world", 1e-3), "q"),
        ("dynamically_consistent_inverse", (link, "local"), "q"),
        ("operational_space_bias", (link, LWA), "qv"),
        ("operational_space_gravity", (link, "world"), "q"),
        ("constrained_forward_dynamics", (contacts,), "qva"),
        ("constrained_forward_dynamics", (contacts[:1], (0.0, 20.0)), "qva"),
        ("constrained_forward_dynamics", ([(other, "point", "world")],), "qva"),
        ("constrained_forward_dynamics", ([(link, "frame", "local")], (0.0, 5.0), 1e-8), "qva"),
    ]


CASES = {
    "panda": (
        False,
        "panda_hand",
        "panda_link5",
        [("panda_leftfinger", "point", "local"), ("panda_link5", "point", LWA)],
    ),
    "solo12": (True, "FL_FOOT", "HR_FOOT", [(f, "point", "local") for f in FEET]),
}


@pytest.fixture(scope="module", params=list(CASES))
def case(request):
    floating, link, other, contacts = CASES[request.param]
    path = robots.find(request.param)
    g = Robot.from_urdf(path, floating=floating, backend="generic")
    c = Robot.from_urdf(path, floating=floating, backend="compiled")
    rng = np.random.default_rng(7)
    q = np.stack([g.random_configuration(int(s)) for s in rng.integers(0, 10**6, 3)])
    v, a = rng.normal(size=(3, g.nv)), rng.normal(size=(3, g.nv))
    return g, c, calls(link, other, contacts), (q, v, a)


def states(which, q, v, a, k):
    return [{"q": q, "v": v, "a": a}[s][k] for s in which]


def flat(x):
    return np.concatenate([np.ravel(y) for y in x]) if isinstance(x, tuple) else np.ravel(x)


def test_the_shortcut_gives_the_full_paths_answer(case):
    g, c, cs, (q, v, a) = case
    for method, args, which in cs:
        for k in range(q.shape[0]):
            xs = states(which, q, v, a, k)
            got = single(c, method, *xs, *args)
            assert got is not None, (method, args)  # an ordinary configuration: the shortcut answers
            ref = getattr(g, method)(*xs, *args)
            # the stacked, damped 12-D task is ill-conditioned (Λ ~ 1/ε): rounding differs between the two paths
            tol = 1e-10 if method == "operational_space_inertia" and len(args) > 2 else 1e-12
            assert rel(flat(got), flat(ref)) <= tol, (method, args)
            # the same generated kernel through the full path (the method's body): the same numbers
            body = getattr(type(c), method).__wrapped__(c, *xs, *args)
            assert rel(flat(got), flat(body)) <= 1e-13, (method, args)
            assert np.shape(got[0] if isinstance(got, tuple) else got) == np.shape(
                ref[0] if isinstance(ref, tuple) else ref
            )
            # the public method (which takes the shortcut) agrees too, and a second call leaves the first's answer
            pub = getattr(c, method)(*xs, *args)
            assert rel(flat(pub), flat(got)) == 0.0, (method, args)
            kept = flat(pub).copy()
            getattr(c, method)(*states(which, q, v, a, (k + 1) % q.shape[0]), *args)
            np.testing.assert_array_equal(flat(pub), kept)


def test_a_strided_row_and_keyword_arguments(case):
    g, c, cs, (q, v, a) = case
    qT = np.asfortranarray(q)  # q[0] is then a strided row
    assert not qT[0].flags.c_contiguous
    link = cs[0][1][0]
    got = single(c, "operational_space_inertia", qT[0], link, frame=LWA)
    assert got is not None
    assert rel(got, g.operational_space_inertia(q[0], link, frame=LWA)) <= 1e-12


@pytest.mark.parametrize("bad", ["nan", "inf"])
def test_the_shortcut_declines_a_non_finite_state_and_the_full_path_answers(case, bad):
    g, c, cs, (q, v, a) = case
    for method, args, which in cs:
        for s in range(len(which)):
            xs = [np.array(x) for x in states(which, q, v, a, 0)]
            xs[s][-1] = float(bad)
            assert single(c, method, *xs, *args) is None, (method, args, which[s])
            try:
                ref = getattr(g, method)(*xs, *args)
            except Exception as e:  # noqa: BLE001
                with pytest.raises(type(e)):
                    getattr(c, method)(*xs, *args)
                continue
            got = getattr(c, method)(*xs, *args)
            np.testing.assert_array_equal(np.isnan(flat(got)), np.isnan(flat(ref)))


def test_the_shortcut_declines_a_non_unit_quaternion():
    g = Robot.from_urdf(robots.find("solo12"), floating=True, backend="generic")
    c = g.with_backend("compiled")
    q, v = g.neutral(), np.full(g.nv, 0.1)
    q[3:7] *= 1.5
    assert single(c, "frame_bias_acceleration", q, v, "FL_FOOT", LWA) is None
    assert single(c, "operational_space_inertia", q, "FL_FOOT", LWA) is None
    try:
        ref = g.frame_bias_acceleration(q, v, "FL_FOOT", LWA)
    except Exception as e:  # noqa: BLE001
        with pytest.raises(type(e)):
            c.frame_bias_acceleration(q, v, "FL_FOOT", LWA)
    else:
        np.testing.assert_allclose(c.frame_bias_acceleration(q, v, "FL_FOOT", LWA), ref, atol=1e-12)


def test_the_shortcut_declines_singular_tasks_and_redundant_contacts(arm3r):
    c, g = arm3r.with_backend("compiled"), arm3r.with_backend("generic")
    tip = c.body_names[-1]
    q = np.zeros(3)  # stretched out: the tool's 6-D task is singular
    assert single(c, "operational_space_inertia", q, tip, "world") is None
    with pytest.raises(np.linalg.LinAlgError, match="singular"):
        c.operational_space_inertia(q, tip, "world")
    damped = single(c, "operational_space_inertia", np.array([0.3, -0.4, 0.5]), tip, "world", 1e-3)
    assert damped is not None
    qs, vs, t = np.array([0.3, -0.4, 0.5]), np.array([0.2, 0.1, -0.3]), np.zeros(3)
    twice = [("tool", "point", "world")] * 2  # the tool point: regular once (link3's origin is not)
    assert single(c, "constrained_forward_dynamics", qs, vs, t, twice) is None  # d_j ≈ 0: redundant
    assert single(c, "constrained_forward_dynamics", qs, vs, t, twice[:1]) is not None
    got, ref = c.constrained_forward_dynamics(qs, vs, t, twice), g.constrained_forward_dynamics(qs, vs, t, twice)
    assert rel(got[0], ref[0]) <= 1e-9 and rel(got[1], ref[1]) <= 1e-9
    # a tolerance that calls the (regular) single contact redundant: declined, as the full path solves it again
    once = twice[:1]
    assert single(c, "constrained_forward_dynamics", qs, vs, t, once, (0.0, 0.0), 0.999999) is None
    got = c.constrained_forward_dynamics(qs, vs, t, once, rtol=0.999999)
    ref = g.constrained_forward_dynamics(qs, vs, t, once, rtol=0.999999)
    assert rel(got[0], ref[0]) <= 1e-9 and rel(got[1], ref[1]) <= 1e-9


def test_the_shortcut_declines_bad_arguments_and_the_full_path_raises(arm3r):
    c, g = arm3r.with_backend("compiled"), arm3r.with_backend("generic")
    tip = c.body_names[-1]
    q, v = np.array([0.3, -0.4, 0.5]), np.array([0.2, 0.1, -0.3])
    bad = [
        ("frame_bias_acceleration", (q, v, "no_such_link")),
        ("frame_bias_acceleration", (q, v, tip, "sideways")),
        ("frame_acceleration", (q, v, v, tip, "world", "nonsense")),
        ("operational_space_inertia", (q, [])),
        ("operational_space_inertia", (q, tip, "world", -1.0)),
        ("constrained_forward_dynamics", (q, v, v, [(tip, "edge", "world")])),
        ("constrained_forward_dynamics", (q, v, v, [(tip, "point", "world")], (0.0, -1.0))),
        ("constrained_forward_dynamics", (q, v, v, [(tip, "point", "world")], (0.0, 0.0), 2.0)),
        ("operational_space_inertia", (q[:2], tip)),  # the wrong size of q
        ("frame_velocity", (list(q), v, tip)),  # not an array: the full path converts it (no error)
    ]
    for method, args in bad:
        n = len(getattr(type(c), method).__states__)
        assert single(c, method, *args) is None, (method, args)
        try:
            ref = getattr(g, method)(*args)
        except Exception as e:  # noqa: BLE001
            with pytest.raises(type(e)):
                getattr(c, method)(*args)
        else:
            assert n and rel(flat(getattr(c, method)(*args)), flat(ref)) <= 1e-12
    # a Kp > 0 position term (the references are an input of the kernel) has no shortcut, but answers
    held = [(tip, "point", "world", np.array([0.5, 0.0, 0.2]))]
    assert single(c, "constrained_forward_dynamics", q, v, v, held, (100.0, 20.0)) is None
    got, ref = (r.constrained_forward_dynamics(q, v, v, held, (100.0, 20.0)) for r in (c, g))
    assert rel(got[0], ref[0]) <= 1e-9


def test_the_generic_backend_declines(arm3r):
    g = arm3r.with_backend("generic")
    tip = g.body_names[-1]
    assert single(g, "frame_bias_acceleration", np.zeros(3), np.ones(3), tip) is None


def test_the_shortcut_on_numba(arm3r):
    """The numba tier's ``{name}_single`` with the checks compiled into it (one kernel of each kind)."""
    r, g = arm3r.with_backend("numba"), arm3r.with_backend("generic")
    tip = r.body_names[-1]
    q, v, t = np.array([0.3, -0.4, 0.5]), np.array([0.2, 0.1, -0.3]), np.array([0.1, 0.0, -0.2])
    got = single(r, "frame_bias_acceleration", q, v, tip, LWA)
    assert got is not None and rel(got, g.frame_bias_acceleration(q, v, tip, LWA)) <= 1e-12
    got = single(r, "operational_space_inertia", q, tip, "world", 1e-3)
    assert got is not None and rel(got, g.operational_space_inertia(q, tip, "world", 1e-3)) <= 1e-12
    once, twice = [("tool", "point", "world")], [("tool", "point", "world")] * 2
    got, ref = single(r, "constrained_forward_dynamics", q, v, t, once), g.constrained_forward_dynamics(q, v, t, once)
    assert got is not None and rel(flat(got), flat(ref)) <= 1e-12
    assert single(r, "constrained_forward_dynamics", q, v, t, twice) is None
    assert single(r, "operational_space_inertia", np.zeros(3), tip, "world") is None
    nan = q.copy()
    nan[1] = np.nan
    assert single(r, "constrained_forward_dynamics", nan, v, t, once) is None
    assert single(r, "frame_bias_acceleration", nan, v, tip, LWA) is None
