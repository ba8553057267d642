"""The state policy holds for every public method that takes states, found with ``inspect`` (no hand-kept list):
on a fixed, a floating and a mimic robot, a batch with bad rows (NaN; for a floating base a zero and a non-unit
quaternion) gives NaN in those rows of every output and, in the others, what a call on the good rows alone
gives; a batch of bad rows only is all NaN; one bad configuration gives NaN (non-finite) or the space's own
error (a quaternion of norm ≠ 1). A method added to ``Robot`` later is covered without editing this file, as
long as its other arguments are of a kind :func:`argument` knows (it fails loudly, naming the parameter, if not).
"""

from __future__ import annotations

import inspect
import warnings

import numpy as np
import pytest

from liescrew import Robot, robots
from liescrew.api.mimic import MimicRobot
from liescrew.multibody import random_robot
from liescrew.multibody.space import CONFIGURATIONS, STATES


def state_methods(cls: type) -> dict[str, inspect.Signature]:
    out = {}
    for name in dir(cls):
        if name.startswith("_"):
            continue
        fn = inspect.getattr_static(cls, name)
        if inspect.isfunction(fn):
            sig = inspect.signature(fn)
            if any(p in STATES for p in sig.parameters):
                out[name] = sig
    return out


def test_the_methods_are_found_and_all_governed():
    found = state_methods(Robot)
    # the methods written first and the later ones (centroidal, derivatives, regressor, the group) alike
    for name in (
        "mass_matrix",
        "forward_dynamics",
        "center_of_mass",
        "com_jacobian",
        "spatial_momentum",
        "centroidal_momentum_matrix",
        "centroidal_momentum_bias",
        "regressor",
        "integrate",
        "difference",
        "inverse_dynamics_derivatives",
        "forward_dynamics_derivatives",
    ):
        assert name in found, name
    for cls in (Robot, MimicRobot):
        for name in state_methods(cls):
            assert getattr(inspect.getattr_static(cls, name), "__states__", None), f"{cls.__name__}.{name}"
    assert set(state_methods(MimicRobot)) >= set(found)  # a mimic robot has every one of them


def link_of(r) -> str:
    frames = r.full.frames if isinstance(r, MimicRobot) else r.frames
    return sorted(frames)[-1]


def argument(r, name: str, p: inspect.Parameter, lead: tuple[int, ...]):
    """A valid value for a non-state parameter without a default."""
    if name == "link":
        return link_of(r)
    if name == "links":
        return [link_of(r)]
    if name == "contacts":  # a point contact at the last link
        return [(link_of(r), "point", "world")]
    raise AssertionError(f"the test knows no value for parameter {name!r}: teach argument() about it")


def states(r, lead: tuple[int, ...], seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    q = r.random_configuration(rng, lead)
    return {
        "q": q,
        "q0": q,
        "q1": r.random_configuration(rng, lead),
        "qd": rng.normal(size=lead + (r.nv,)),
        "v": rng.normal(size=lead + (r.nv,)),
        "qdd": rng.normal(size=lead + (r.nv,)),
        "tau": rng.normal(size=lead + (r.nv,)),
    }


def call(r, name: str, sig: inspect.Signature, xs: dict[str, np.ndarray]):
    kw = {}
    lead = getattr(xs["qd"], "shape", (0,))[:-1]  # (a ragged list has no shape)
    for a, p in list(sig.parameters.items())[1:]:
        if a in STATES:
            kw[a] = xs[a]
        elif p.default is inspect.Parameter.empty and p.kind not in (p.VAR_KEYWORD, p.VAR_POSITIONAL):
            kw[a] = argument(r, a, p, lead)
    return getattr(r, name)(**kw)


def arrays(out) -> list[np.ndarray]:
    if isinstance(out, tuple):
        return [a for o in out for a in arrays(o)]
    if isinstance(out, dict):
        return [a for o in out.values() for a in arrays(o)]
    return [np.asarray(out, dtype=float)]


def spoil(r, xs: dict[str, np.ndarray], rows: dict[int, str]) -> dict[str, np.ndarray]:
    """Bad rows: ``"nan"`` (a NaN in every state), ``"zero"`` / ``"long"`` (a floating base's quaternion 0 or of
    norm 1.5 in every configuration state)."""
    ys = {k: v.copy() for k, v in xs.items()}
    for i, how in rows.items():
        for k, y in ys.items():
            if how == "nan":
                y[i, -1] = np.nan
            elif k in CONFIGURATIONS:
                y[i, 3:7] = 0.0 if how == "zero" else 1.5 * y[i, 3:7]
    return ys


@pytest.fixture(scope="module")
def fixed():
    return Robot.from_urdf_string(random_robot.random_urdf(7, seed=3, tree=False), backend="compiled")


@pytest.fixture(scope="module")
def floating():
    return Robot.from_urdf_string(
        random_robot.random_urdf(3, seed=5, base_inertial=True), floating=True, backend="compiled"
    )


@pytest.fixture(scope="module")
def mimic():
    return Robot.from_urdf(robots.find("panda"), mimic=True, backend="compiled")


def check(r, bad_rows: dict[int, str]):
    B = 5
    xs = states(r, (B,), seed=1)
    ys = spoil(r, xs, bad_rows)
    refused = []
    for name, sig in state_methods(type(r)).items():
        takes_q = any(a in CONFIGURATIONS for a in sig.parameters)
        bad = {i: how for i, how in bad_rows.items() if how == "nan" or takes_q}  # a quaternion spoils q only
        if not bad:
            continue
        good = [i for i in range(B) if i not in bad]
        try:
            ref = arrays(call(r, name, sig, {k: v[good] for k, v in xs.items()}))
        except ValueError as e:
            if isinstance(r, MimicRobot) and "mimic" in str(e):
                refused.append(name)
                with pytest.raises(ValueError, match="mimic"):
                    call(r, name, sig, ys)
                continue
            raise
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # no RuntimeWarning from inside a kernel either
            out = arrays(call(r, name, sig, ys))
            every_bad = arrays(call(r, name, sig, {k: v[list(bad_rows)] for k, v in ys.items()}))
        for o, g, e in zip(out, ref, every_bad):
            assert o.shape[0] == B, name
            assert np.isnan(o[list(bad)]).all(), f"{name}: the bad rows are not NaN"
            np.testing.assert_allclose(o[good], g, rtol=1e-12, atol=1e-12, err_msg=name)
            assert np.isnan(e).all(), f"{name}: a batch of bad rows only is not all NaN"
        # one bad configuration: NaN entries give NaN; a quaternion not of norm 1, the space's error
        i, how = next(iter(bad.items()))
        one = {k: v[i] for k, v in ys.items()}
        if how != "nan":
            with pytest.raises(ValueError, match="must have norm 1"):
                call(r, name, sig, one)
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            assert all(np.isnan(a).all() for a in arrays(call(r, name, sig, one))), name
    return refused


def test_fixed_robot(fixed):
    assert check(fixed, {1: "nan", 3: "nan"}) == []


def test_floating_robot(floating):
    assert check(floating, {0: "nan"}) == []
    assert check(floating, {2: "zero"}) == []
    assert check(floating, {4: "long", 1: "zero"}) == []


def test_mimic_robot(mimic):
    refused = check(mimic, {2: "nan"})
    # the ones that refuse name mimic (checked in check); the terms of the equation of motion never refuse
    assert not set(refused) & {
        "mass_matrix",
        "coriolis_matrix",
        "gravity_vector",
        "inverse_dynamics",
        "forward_dynamics",
        "jacobian",
        "regressor",
        "inverse_dynamics_derivatives",
        "forward_dynamics_derivatives",
        "integrate",
        "difference",
    }


def test_one_configuration_with_a_bad_quaternion_is_an_error(floating):
    q = floating.random_configuration(0)
    q[3:7] *= 1.5
    for name, sig in state_methods(Robot).items():
        if "q" not in sig.parameters and "q0" not in sig.parameters:
            continue
        xs = states(floating, ())
        xs["q"], xs["q0"] = q, q
        with pytest.raises(ValueError, match="must have norm 1"):
            call(floating, name, sig, xs)


def test_wrong_shapes_and_types_name_the_argument(fixed, floating, mimic):
    for r in (fixed, floating, mimic):
        for name, sig in state_methods(type(r)).items():
            xs = states(r, (2,))
            first = next(a for a in sig.parameters if a in STATES)
            bad = dict(xs, **{first: xs[first][..., :-1]})
            try:
                call(r, name, sig, xs)
            except ValueError as e:
                assert isinstance(r, MimicRobot) and "mimic" in str(e)
                continue
            with pytest.raises(ValueError, match=rf"{first} must have shape \(\.\.\., {r.space.size(first)}\)"):
                call(r, name, sig, bad)
            with pytest.raises(TypeError, match=first):
                call(r, name, sig, dict(xs, **{first: "abc"}))
            with pytest.raises(ValueError, match="leading batch axes disagree"):
                if len([a for a in sig.parameters if a in STATES]) < 2:
                    raise ValueError("leading batch axes disagree")  # one state: nothing to disagree with
                second = [a for a in sig.parameters if a in STATES][1]
                call(r, name, sig, dict(xs, **{second: states(r, (3,))[second]}))


def test_mimic_robot_keeps_its_map_and_coordinates(mimic):
    full = Robot.from_urdf(robots.find("panda"), backend="compiled")
    assert mimic.dof == mimic.nq == mimic.nv == 8 == full.dof - 1
    assert mimic.neutral().shape == (8,) and mimic.random_configuration(0, (2,)).shape == (2, 8)
    for copy in (
        mimic.with_backend("generic"),
        mimic.with_gravity([0, 0, -1.0]),
        mimic.with_friction(damping=[0.1] * 9),
        mimic.with_armature([0.01] * 9),
        mimic.with_inertial_parameters(mimic.inertial_parameters()),
    ):
        assert isinstance(copy, MimicRobot) and copy.dof == 8 and copy.mimic_joints == mimic.mimic_joints
    import pickle

    again = pickle.loads(pickle.dumps(mimic))
    assert isinstance(again, MimicRobot) and again.dof == 8
    q = mimic.random_configuration(3)
    np.testing.assert_allclose(again.mass_matrix(q), mimic.mass_matrix(q), rtol=1e-14)
    # the results are the full tree's, projected by the map
    G, qf = mimic.G, mimic.full_q(q)
    np.testing.assert_allclose(mimic.center_of_mass(q), full.center_of_mass(qf), rtol=1e-13)
    np.testing.assert_allclose(mimic.com_jacobian(q), full.com_jacobian(qf) @ G, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(mimic.jacobian(q, "panda_hand"), full.jacobian(qf, "panda_hand") @ G, atol=1e-13)
    qd = np.arange(8.0) / 8
    np.testing.assert_allclose(mimic.regressor(q, qd, qd), G.T @ full.regressor(qf, G @ qd, G @ qd), atol=1e-11)
    dq, dv = mimic.inverse_dynamics_derivatives(q, qd, qd)
    fq, fv = full.inverse_dynamics_derivatives(qf, G @ qd, G @ qd)
    np.testing.assert_allclose(dq, G.T @ fq @ G, atol=1e-11)
    np.testing.assert_allclose(dv, G.T @ fv @ G, atol=1e-11)
    # forward dynamics derivatives in the reduced coordinates: ∂q̈/∂τ = M_r⁻¹
    *_, Minv = mimic.forward_dynamics_derivatives(q, qd, qd)
    np.testing.assert_allclose(Minv @ mimic.mass_matrix(q), np.eye(8), atol=1e-9)
    with pytest.raises(ValueError, match="q must have shape \\(\\.\\.\\., 8\\).*mimic"):
        mimic.center_of_mass(np.zeros(9))


@pytest.mark.parametrize("name", ["panda", "talos_full_v2"])
def test_every_method_of_a_mimic_robot_works_or_names_mimic(name):
    r = Robot.from_urdf(robots.find(name), mimic=True, backend="generic")
    assert r.mimic_joints and r.dof == len(r.full.joint_names) - len(r.mimic_joints)
    q = r.random_configuration(0)
    assert q.shape == (r.nq,) and r.neutral().shape == (r.nq,)
    xs = states(r, ())
    xs["q"] = xs["q0"] = q
    worked = []
    for m, sig in state_methods(MimicRobot).items():
        try:
            out = call(r, m, sig, xs)
        except ValueError as e:
            assert "mimic" in str(e), f"{m}: {e}"
            continue
        assert all(np.isfinite(a).all() for a in arrays(out)), m
        worked.append(m)
    assert {"mass_matrix", "forward_dynamics", "jacobian", "com_jacobian", "regressor"} <= set(worked)
    # the reduced terms are the full tree's, projected
    G, qf = r.G, r.full_q(q)
    np.testing.assert_allclose(r.mass_matrix(q), G.T @ r.full.mass_matrix(qf) @ G, atol=1e-10)
    np.testing.assert_allclose(r.gravity_vector(q), G.T @ r.full.gravity_vector(qf), atol=1e-10)
    for copy in (r.with_backend("compiled"), r.with_gravity([0, 0, -1.0]), r.with_armature([0.01] * r.full.dof)):
        assert isinstance(copy, MimicRobot) and copy.dof == r.dof


def test_derivatives_run_the_checks_of_what_they_differentiate(fixed):
    q, qd, qdd = (states(fixed, ())[k] for k in ("q", "qd", "qdd"))
    link = link_of(fixed)
    for f in (fixed.inverse_dynamics_derivatives, fixed.forward_dynamics_derivatives):
        for bad in (-0.1, 0.0, np.nan):
            with pytest.raises(ValueError, match="friction_smoothing"):
                f(q, qd, qdd, friction=True, friction_smoothing=bad)
        with pytest.raises(ValueError, match=rf"wrenches\['{link}'\] must be finite"):
            f(q, qd, qdd, wrenches={link: [np.nan, 0, 0, 0, 0, 0]})
        with pytest.raises(TypeError, match="a list of pairs"):
            f(q, qd, qdd, wrenches=[(link, np.zeros(6))])
        with pytest.raises(ValueError, match="no link named"):
            f(q, qd, qdd, wrenches={link + "x": np.zeros(6)})
        with pytest.raises(ValueError, match="wrench_frame"):
            f(q, qd, qdd, wrenches={link: np.zeros(6)}, wrench_frame="wrold")


def test_every_method_refuses_each_kind_of_bad_array_naming_the_argument(fixed, floating, mimic):
    """Kinds of input NumPy would take its own way (an object array with None became NaN with no error; a ragged list
    and a batch too large to broadcast gave NumPy's words or ran for minutes before a MemoryError): refused by the
    policy for every state-taking method, naming the argument."""
    for r in (fixed, floating, mimic):
        for name, sig in state_methods(type(r)).items():
            xs = states(r, (2,))
            try:
                call(r, name, sig, xs)
            except ValueError as e:
                assert isinstance(r, MimicRobot) and "mimic" in str(e)
                continue
            names = [a for a in sig.parameters if a in STATES]
            first, size = names[0], r.space.size(names[0])
            holed = xs[first].astype(object)
            holed[1, 0] = None
            with pytest.raises(TypeError, match=rf"{first} must be real numbers .*entry \(1, 0\) is None"):
                call(r, name, sig, dict(xs, **{first: holed}))
            ragged = [list(xs[first][0]), list(xs[first][1][:-1])]
            with pytest.raises(ValueError, match=rf"{first} must be real numbers .*a ragged sequence"):
                call(r, name, sig, dict(xs, **{first: ragged}))
            with pytest.raises(TypeError, match=rf"{first} must be real numbers"):
                call(r, name, sig, dict(xs, **{first: xs[first] + 1j}))
            huge = np.broadcast_to(xs[first][0], (10**10, size))  # a view: 80 GB once broadcast
            with pytest.raises(ValueError, match=rf"{first}\(10000000000, {size}\).*a batch of 1e\+10 configurations"):
                call(r, name, sig, dict({k: v[0] for k, v in xs.items()}, **{first: huge}))
            if len(names) > 1:  # two states of 10⁵ rows each whose leading axes broadcast to 10¹⁰
                a, b = names[:2]
                big = {k: v[0] for k, v in xs.items()}
                big[a] = np.broadcast_to(xs[a][0], (10**5, 1, r.space.size(a)))
                big[b] = np.broadcast_to(xs[b][0], (1, 10**5, r.space.size(b)))
                with pytest.raises(ValueError, match=r"a batch of 1e\+10 configurations .*would need about"):
                    call(r, name, sig, big)
