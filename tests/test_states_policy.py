"""The states policy (README, "Errors"): a non-finite entry in q, q̇, q̈ or τ gives NaN in that configuration's
row only; singular M is decided per configuration, relative to its own scale, and named with its batch index."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest

from liescrew import Robot, robots

METHODS = ("recursive", "lagrange")


@pytest.fixture(scope="module")
def ur5() -> Robot:
    return Robot.from_urdf(robots.find("ur5_robot"))


def calls(r: Robot):
    """Every state-taking method, as ``f(q, qd, x) -> (B, ...)`` (``x`` is q̈ or τ)."""
    link = "tool0" if "tool0" in r.frames else sorted(r.frames)[-1]
    W = {link: np.arange(6.0)}
    out = {
        "friction_torque": lambda q, qd, x: r.friction_torque(qd, smoothing=0.1),
        "jacobian": lambda q, qd, x: r.jacobian(q, link, frame="local"),
        "link_pose": lambda q, qd, x: r.link_pose(q, link),
        "external_torque": lambda q, qd, x: r.external_torque(q, qd, wrenches=W, friction=True),
        "christoffel_symbols": lambda q, qd, x: r.christoffel_symbols(q),
        "mass_matrix_derivative": lambda q, qd, x: r.mass_matrix_derivative(q),
        "potential_energy": lambda q, qd, x: r.potential_energy(q),
    }
    for m in METHODS:
        out |= {
            f"mass_matrix:{m}": lambda q, qd, x, m=m: r.mass_matrix(q, method=m),
            f"coriolis_matrix:{m}": lambda q, qd, x, m=m: r.coriolis_matrix(q, qd, method=m),
            f"gravity_vector:{m}": lambda q, qd, x, m=m: r.gravity_vector(q, method=m),
            f"kinetic_energy:{m}": lambda q, qd, x, m=m: r.kinetic_energy(q, qd, method=m),
            f"inverse_dynamics:{m}": lambda q, qd, x, m=m: r.inverse_dynamics(q, qd, x, method=m),
            f"forward_dynamics:{m}": lambda q, qd, x, m=m: r.forward_dynamics(q, qd, x, method=m),
            f"forward_dynamics_parts:{m}": lambda q, qd, x, m=m: r.forward_dynamics(
                q, qd, x, method=m, wrenches=W, friction=True
            ),
        }
    return out


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("arg", [0, 1, 2])
def test_a_non_finite_entry_spoils_its_row_only(ur5, bad, arg):
    rng = np.random.default_rng(1)
    B, n = 5, ur5.dof
    good = [rng.uniform(-2, 2, (B, n)), rng.normal(size=(B, n)), rng.normal(size=(B, n))]
    spoilt = [x.copy() for x in good]
    spoilt[arg][2, 3] = bad
    keep = np.array([0, 1, 3, 4])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no RuntimeWarning from inside a kernel either
        for name, f in calls(ur5).items():
            uses = {
                "friction_torque": (1,),
                "jacobian": (0,),
                "link_pose": (0,),
                "christoffel_symbols": (0,),
                "mass_matrix_derivative": (0,),
                "potential_energy": (0,),
                "external_torque": (0, 1),
            }
            base = name.split(":")[0]
            used = uses.get(
                base,
                {"mass_matrix": (0,), "gravity_vector": (0,), "coriolis_matrix": (0, 1), "kinetic_energy": (0, 1)}.get(
                    base, (0, 1, 2)
                ),
            )
            out = np.asarray(f(*spoilt))
            ref = np.asarray(f(*(x[keep] for x in good)))
            if arg in used:
                assert np.isnan(out[2]).all(), name
                np.testing.assert_allclose(out[keep], ref, rtol=1e-13, atol=1e-13, err_msg=name)
            else:
                assert np.isfinite(out).all(), name


def test_every_row_bad_is_all_nan_not_an_error(ur5):
    q = np.full((3, ur5.dof), np.nan)
    for m in METHODS:
        assert np.isnan(ur5.forward_dynamics(q, q, q, method=m)).all()
        assert np.isnan(ur5.mass_matrix(q, method=m)).all() and ur5.mass_matrix(q, method=m).shape == (3, 6, 6)


def test_one_configuration_returns_the_same_types(ur5):
    q = np.zeros(ur5.dof)
    K, P = ur5.kinetic_energy(q, q), ur5.potential_energy(q)
    assert type(K) is type(P) is np.float64
    assert type(ur5.potential_energy(np.full(ur5.dof, np.nan))) is np.float64
    assert ur5.kinetic_energy(np.zeros((2, ur5.dof)), np.zeros((2, ur5.dof))).shape == (2,)


# ---------------------------------------------------------------------------- singular M, per configuration
ROD = """<robot name="rod"><link name="base"/><link name="a"/>
  <link name="rod"><inertial><mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0"/></inertial></link>
  <joint name="j1" type="continuous"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/></joint>
  <joint name="j2" type="continuous"><parent link="a"/><child link="rod"/><axis xyz="1 0 0"/></joint></robot>"""


def test_singular_only_where_it_is_and_named_with_its_index():
    # a rod along z turned about x by j2: j1 (about z) moves no inertia exactly when j2 = 0
    r = Robot.from_urdf_string(ROD)
    q = np.array([[0.0, 0.5], [0.3, 1.0], [0.7, 0.0], [0.0, 2.0]])
    z = np.zeros_like(q)
    for m in METHODS:
        with pytest.raises(np.linalg.LinAlgError, match=r"at configuration 2 of the batch: joint 'j1' moves no mass"):
            r.forward_dynamics(q, z, z, method=m)
        ok = r.forward_dynamics(q[[0, 1, 3]], z[:3], np.ones((3, 2)), method=m)
        # M = diag(0.1 sin² q2, 0.1): q̈ = τ / M_ii
        np.testing.assert_allclose(
            ok, 1.0 / np.array([[0.1 * np.sin(x) ** 2, 0.1] for x in q[[0, 1, 3], 1]]), rtol=1e-12
        )
        with pytest.raises(np.linalg.LinAlgError, match=r"at configuration \(1, 0\) of the batch"):
            r.forward_dynamics(q.reshape(2, 2, 2), z.reshape(2, 2, 2), z.reshape(2, 2, 2), method=m)
        with pytest.raises(np.linalg.LinAlgError, match=r"M\(q\) is singular: joint 'j1'"):
            r.forward_dynamics(q[2], z[2], z[2], method=m)


@pytest.mark.parametrize("scale", [1e-12, 1e-6, 1e6])
def test_singularity_is_relative_to_the_scale_of_M(ur5, scale):
    # the same arm at any mass scale: q̈ under gravity does not depend on it, and it is never called singular
    tiny = dataclasses.replace(ur5, inertia=ur5.inertia * scale)
    rng = np.random.default_rng(3)
    q, qd = rng.uniform(-2, 2, (8, 6)), rng.normal(size=(8, 6))
    tau = rng.normal(size=(8, 6))
    for m in METHODS:
        ref = ur5.forward_dynamics(q, qd, tau, method=m)
        np.testing.assert_allclose(tiny.forward_dynamics(q, qd, tau * scale, method=m), ref, rtol=1e-8, atol=1e-8)


def test_icub_has_a_truly_singular_configuration_that_is_named():
    # found at random: κ(M) = 5.6e18 there (neck_roll's articulated inertia 2.6e-15 of its scale)
    import warnings as w

    from liescrew.tools import validate as V

    with w.catch_warnings():
        w.simplefilter("ignore")
        r = Robot.from_urdf(robots.example_robots()["icub"])
    q, qd, _ = V.random_states(r, 301, 1)
    with pytest.raises(np.linalg.LinAlgError, match="configuration 179 of the batch.*'neck_roll'"):
        r.forward_dynamics(q, qd, np.zeros_like(q))
    keep = np.arange(301) != 179
    assert np.isfinite(r.forward_dynamics(q[keep], qd[keep], np.zeros_like(q[keep]))).all()


def test_every_array_reachable_from_a_robot_is_read_only(arm3r):
    before = arm3r.link_pose(np.zeros(3), "tool").copy()
    with pytest.raises(ValueError):
        arm3r.frames["tool"][1][0, 3] = 5.0
    with pytest.raises(TypeError):
        arm3r.frames["tool"] = (0, np.eye(4))
    with pytest.raises(ValueError):
        arm3r.link_inertias["link1"][2][0, 0] = 1.0
    with pytest.raises(TypeError):
        arm3r.urdf_joints[0]["name"] = "x"
    np.testing.assert_array_equal(arm3r.link_pose(np.zeros(3), "tool"), before)

    def walk(x, path, seen):
        if id(x) in seen:
            return
        seen.add(id(x))
        if isinstance(x, np.ndarray):
            assert not x.flags.writeable, path
        elif isinstance(x, (dict, list)):
            raise AssertionError(f"{path} is a mutable {type(x).__name__}")
        elif isinstance(x, tuple):
            for i, v in enumerate(x):
                walk(v, f"{path}[{i}]", seen)
        elif hasattr(x, "items"):
            for k, v in x.items():
                walk(v, f"{path}[{k!r}]", seen)
        elif hasattr(x, "__dataclass_fields__"):
            for f in x.__dataclass_fields__:
                walk(getattr(x, f), f"{path}.{f}", seen)

    for r in (arm3r, arm3r.with_armature([0.1, 0.0, 0.0]), arm3r.with_gravity((0, 0, -1))):
        walk(r, "robot", set())


# a chain whose last body is massless: its joint moves no mass at every configuration
MASSLESS_TIP = """<robot name="tip"><link name="base"/>
  <link name="a"><inertial><origin xyz="0.1 0 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01"
    iyz="0" izz="0.01"/></inertial></link>
  <link name="b"><inertial><origin xyz="0.1 0 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01"
    iyz="0" izz="0.01"/></inertial></link>
  <link name="c"/>
  <joint name="ja" type="continuous"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/></joint>
  <joint name="jb" type="continuous"><parent link="a"/><child link="b"/><origin xyz="0.3 0 0"/><axis xyz="0 1 0"/></joint>
  <joint name="jc" type="continuous"><parent link="b"/><child link="c"/><origin xyz="0.3 0 0"/><axis xyz="1 0 0"/></joint>
</robot>"""


def test_every_factorisation_of_M_names_the_joint_that_moves_no_mass():
    """ABA, Cholesky and the tree-sparse LᵀDL (M⁻¹, contacts) fail at the same joint — the massless tip 'jc', with
    its pivot 0 — never at the root, whose pivot is only the NaN the failure spreads to."""
    import warnings as w

    r = Robot.from_urdf_string(MASSLESS_TIP)
    q = np.zeros((4, 3))
    z = np.zeros_like(q)
    calls = {
        "forward_dynamics": lambda x, v: r.forward_dynamics(x, v, v),
        "forward_dynamics lagrange": lambda x, v: r.forward_dynamics(x, v, v, method="lagrange"),
        "inverse_mass_matrix": lambda x, v: r.inverse_mass_matrix(x),
        "constrained_forward_dynamics": lambda x, v: r.constrained_forward_dynamics(x, v, v, [("b", "point", "world")]),
    }
    with w.catch_warnings():
        w.simplefilter("ignore", RuntimeWarning)
        for what, f in calls.items():
            with pytest.raises(
                np.linalg.LinAlgError,
                match=r"at configuration 0 of the batch.*: joint 'jc' moves no mass \((\S+ pivot|articulated inertia) 0 ",
            ):
                f(q, z)
            with pytest.raises(np.linalg.LinAlgError, match=r"M\(q\) is singular.*: joint 'jc' moves no mass") as e:
                f(q[0], z[0])
            assert "nan" not in str(e.value), what


def test_a_chunked_solve_names_the_configuration_in_the_whole_batch():
    """inverse_mass_matrix runs in chunks of 16384 configurations for a 2-joint robot: a singular one at row 18000
    (the second chunk) is named 18000, and in a 2-D batch by its index there; forward_dynamics says the same."""
    r = Robot.from_urdf_string(ROD)
    q = np.full((20000, 2), 0.5)
    q[18000, 1] = 0.0  # j1 moves no mass where j2 = 0
    z = np.zeros_like(q)
    for f in (r.inverse_mass_matrix, lambda x: r.forward_dynamics(x, z.reshape(x.shape), z.reshape(x.shape))):
        with pytest.raises(np.linalg.LinAlgError, match=r"at configuration 18000 of the batch: joint 'j1'"):
            f(q)
        with pytest.raises(np.linalg.LinAlgError, match=r"at configuration \(90, 0\) of the batch: joint 'j1'"):
            f(q.reshape(100, 200, 2))
    q[19999, 1] = 0.0  # the first singular one is named, in the whole batch
    with pytest.raises(np.linalg.LinAlgError, match=r"at configuration 18000 of the batch"):
        r.inverse_mass_matrix(q)
