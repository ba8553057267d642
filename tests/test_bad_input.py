"""Bad input gets a clear error naming what is wrong; odd but loadable input loads with a warning (issue 12)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from liescrew import Robot, URDFError, URDFWarning, robots, se3, so3

INERTIAL = """<inertial><origin xyz="0.1 0 0" rpy="0 0 0"/><mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>"""


def urdf(
    inertial_b: str = INERTIAL,
    joint_b: str = "",
    origin_b: str = '<origin xyz="0.3 0 0" rpy="0 0 0"/>',
    axis_b: str = '<axis xyz="0 1 0"/>',
    limit_b: str = '<limit lower="-1" upper="1" effort="1" velocity="1"/>',
    type_b: str = "revolute",
) -> str:
    return f"""<?xml version="1.0"?>
<robot name="two">
  <link name="base"/>
  <link name="a">{INERTIAL}</link>
  <link name="b">{inertial_b}</link>
  <joint name="ja" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="jb" type="{type_b}"><parent link="a"/><child link="b"/>{origin_b}{axis_b}{limit_b}{joint_b}</joint>
</robot>
"""


def refused(tmp_path, text: str, *fragments: str) -> str:
    path = tmp_path / "broken.urdf"
    path.write_text(text)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a refused file must not also warn its way through
        with pytest.raises(URDFError) as info:
            Robot.from_urdf(path)
    msg = str(info.value)
    assert "broken.urdf" in msg, msg
    for f in fragments:
        assert f in msg, f"{f!r} not in {msg!r}"
    # the same text given as a string is refused the same way, labelled as a string
    with pytest.raises(URDFError) as info:
        Robot.from_urdf_string(text)
    assert "URDF string" in str(info.value)
    return msg


# ---------------------------------------------------------------------------- numbers in a URDF
BAD_VALUES = ["nan", "NaN", "inf", "-inf", "1e999", "heavy", "0x10", ""]


@pytest.mark.parametrize("value", BAD_VALUES)
@pytest.mark.parametrize(
    "where, make, fragments",
    [
        ("mass", lambda v: urdf(INERTIAL.replace('value="1.0"', f'value="{v}"')), ("link 'b'", "<mass>", "value")),
        ("ixx", lambda v: urdf(INERTIAL.replace('ixx="0.01"', f'ixx="{v}"')), ("link 'b'", "<inertia>", "ixx")),
        ("iyz", lambda v: urdf(INERTIAL.replace('iyz="0"', f'iyz="{v}"')), ("link 'b'", "<inertia>", "iyz")),
        (
            "inertial xyz",
            lambda v: urdf(INERTIAL.replace('xyz="0.1 0 0"', f'xyz="0.1 {v} 0"')),
            ("link 'b'", "<inertial> <origin>", "xyz"),
        ),
        ("joint xyz", lambda v: urdf(origin_b=f'<origin xyz="0.3 {v} 0"/>'), ("joint 'jb'", "<origin>", "xyz")),
        ("joint rpy", lambda v: urdf(origin_b=f'<origin rpy="{v} 0 0"/>'), ("joint 'jb'", "<origin>", "rpy")),
        ("axis", lambda v: urdf(axis_b=f'<axis xyz="0 {v} 1"/>'), ("joint 'jb'", "<axis>", "xyz")),
        (
            "lower",
            lambda v: urdf(limit_b=f'<limit lower="{v}" upper="1" effort="1" velocity="1"/>'),
            ("joint 'jb'", "<limit>", "lower"),
        ),
        (
            "upper",
            lambda v: urdf(limit_b=f'<limit lower="-1" upper="{v}" effort="1" velocity="1"/>'),
            ("joint 'jb'", "<limit>", "upper"),
        ),
        (
            "effort",
            lambda v: urdf(limit_b=f'<limit lower="-1" upper="1" effort="{v}" velocity="1"/>'),
            ("joint 'jb'", "<limit>", "effort"),
        ),
        (
            "velocity",
            lambda v: urdf(limit_b=f'<limit lower="-1" upper="1" effort="1" velocity="{v}"/>'),
            ("joint 'jb'", "<limit>", "velocity"),
        ),
        ("damping", lambda v: urdf(joint_b=f'<dynamics damping="{v}"/>'), ("joint 'jb'", "<dynamics>", "damping")),
        ("friction", lambda v: urdf(joint_b=f'<dynamics friction="{v}"/>'), ("joint 'jb'", "<dynamics>", "friction")),
        (
            "mimic",
            lambda v: urdf(joint_b=f'<mimic joint="ja" multiplier="{v}"/>'),
            ("joint 'jb'", "<mimic>", "multiplier"),
        ),
    ],
)
def test_a_bad_number_is_refused_naming_file_element_and_attribute(tmp_path, value, where, make, fragments):
    refused(tmp_path, make(value), *fragments)


@pytest.mark.parametrize("axis, got", [("0 1", 2), ("1", 1), ("0 0 1 0", 4)])
def test_an_axis_needs_three_components(tmp_path, axis, got):
    refused(tmp_path, urdf(axis_b=f'<axis xyz="{axis}"/>'), "joint 'jb'", "<axis>", "expected 3 numbers", f"got {got}")


def test_an_origin_needs_three_components(tmp_path):
    refused(tmp_path, urdf(origin_b='<origin xyz="0.3 0"/>'), "joint 'jb'", "xyz", "expected 3 numbers")


def test_lower_limit_above_upper(tmp_path):
    refused(
        tmp_path, urdf(limit_b='<limit lower="1" upper="-1" effort="1" velocity="1"/>'), "jb", "lower=1", "upper=-1"
    )
    # a continuous joint's limits are not used: no complaint
    Robot.from_urdf_string(urdf(type_b="continuous", limit_b='<limit lower="1" upper="-1" effort="1" velocity="1"/>'))


@pytest.mark.parametrize("attr", ["damping", "friction"])
def test_negative_damping_or_friction(tmp_path, attr):
    refused(tmp_path, urdf(joint_b=f'<dynamics {attr}="-0.1"/>'), "jb", f"negative {attr}")


def test_mimic_without_joint(tmp_path):
    refused(tmp_path, urdf(joint_b='<mimic multiplier="1"/>'), "jb", "<mimic>", "joint=")


def test_good_numbers_still_load():
    r = Robot.from_urdf_string(urdf(joint_b='<dynamics damping="0.5" friction="0.2"/>'))
    assert r.damping.tolist() == [0.0, 0.5] and r.friction.tolist() == [0.0, 0.2]
    assert r.lower.tolist() == [-1.0, -1.0]


# ---------------------------------------------------------------------------- physically impossible inertias
def inertia(ixx, iyy, izz, ixy=0.0, mass=1.0) -> str:
    return (
        f'<inertial><mass value="{mass}"/><inertia ixx="{ixx}" ixy="{ixy}" ixz="0" iyy="{iyy}" iyz="0" '
        f'izz="{izz}"/></inertial>'
    )


def test_triangle_inequality_warns_with_link_and_numbers_then_strict_refuses():
    text = urdf(inertia(0.001, 0.001, 0.01))
    with pytest.warns(URDFWarning, match=r"link 'b'.*triangle inequality.*0\.001 \+ 0\.001 < 0\.01"):
        r = Robot.from_urdf_string(text, name="tri")
    # used as written, never replaced
    np.testing.assert_allclose(r.link_inertias["b"][2], np.diag([0.001, 0.001, 0.01]))
    with pytest.raises(URDFError, match=r"'tri'.*link 'b'.*triangle inequality"):
        Robot.from_urdf_string(text, name="tri", strict=True)


def test_zero_mass_with_inertia_warns_then_strict_refuses():
    text = urdf(inertia(0.01, 0.01, 0.01, mass=0.0))
    with pytest.warns(URDFWarning, match=r"link 'b' \(mass 0 kg\) has zero mass but a non-zero rotational inertia"):
        Robot.from_urdf_string(text)
    with pytest.raises(URDFError, match="zero mass"):
        Robot.from_urdf_string(text, strict=True)


@pytest.mark.parametrize(
    "moments", [(1.0, 1.0, 2.0), (0.5, 0.5, 0.0), (0.0, 0.0, 0.0), (1e-12, 2e-12, 3e-12), (1 / 3, 1 / 3, 2 / 3)]
)
def test_physical_inertias_do_not_warn(moments):
    # the edge cases: a flat plate (I₃ = I₁ + I₂), a rod, a point mass, a tiny body, rounding in the file
    text = urdf(inertia(*(f"{m:.6g}" for m in moments)))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Robot.from_urdf_string(text, strict=True)


def test_non_psd_link_welded_to_the_base_warns_and_loads():
    text = f"""<robot name="w"><link name="base"/>
      <link name="antenna">{inertia(0.01, 0.01, 0.01, ixy=0.5, mass=1e-6)}</link>
      <link name="a">{INERTIAL}</link>
      <joint name="weld" type="fixed"><parent link="base"/><child link="antenna"/></joint>
      <joint name="ja" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/>
        <limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"""
    with pytest.warns(URDFWarning, match="'antenna'.*not positive semidefinite.*welded to the fixed base"):
        r = Robot.from_urdf_string(text)
    assert r.dof == 1
    with pytest.raises(URDFError, match="antenna"):
        Robot.from_urdf_string(text, strict=True)


@pytest.mark.parametrize("name", ["tiago", "tiago_dual", "tiago_no_hand", "romeo_laas_small"])
def test_example_robot_data_robots_with_harmless_defects_load(name):
    path = robots.example_robots()[name]
    with pytest.warns(URDFWarning, match="not positive semidefinite"):
        r = Robot.from_urdf(path)
    assert r.dof > 10
    with pytest.raises(URDFError, match="not positive semidefinite"):
        Robot.from_urdf(path, strict=True)


# ---------------------------------------------------------------------------- from a string, xacro, paths
def test_from_urdf_string_matches_from_urdf(tmp_path):
    path = robots.find("3r")
    a, b = Robot.from_urdf(path), Robot.from_urdf_string(path.read_text())
    q = np.array([0.3, -0.2, 0.5])
    np.testing.assert_array_equal(a.mass_matrix(q), b.mass_matrix(q))
    assert b.urdf_path is None and b.name == a.name
    assert Robot.from_urdf_string(path.read_bytes(), name="mine").name == "mine"


def test_urdf_text_where_a_path_is_expected():
    with pytest.raises(URDFError, match="from_urdf_string"):
        Robot.from_urdf(robots.find("3r").read_text())


def test_a_path_where_text_is_expected():
    with pytest.raises(URDFError, match=r"from_urdf\(path\)"):
        Robot.from_urdf_string(str(robots.find("3r")))


@pytest.mark.parametrize("bad", [None, 3, ["a.urdf"]])
def test_path_of_the_wrong_type(bad):
    with pytest.raises(TypeError, match="path"):
        Robot.from_urdf(bad)


def test_empty_string_and_folder(tmp_path):
    with pytest.raises(URDFError, match="empty"):
        Robot.from_urdf_string("  ")
    with pytest.raises(URDFError, match="folder"):
        Robot.from_urdf(tmp_path)


XACRO = (
    """<?xml version="1.0"?>
<robot name="x" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:property name="l" value="0.3"/>
  <link name="base"/><link name="a">"""
    + INERTIAL
    + """</link>
  <joint name="ja" type="revolute"><parent link="base"/><child link="a"/><origin xyz="${l} 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>
"""
)


def test_xacro_is_expanded_or_refused_with_a_how_to(tmp_path):
    path = tmp_path / "arm.urdf.xacro"
    path.write_text(XACRO)
    try:
        import xacro  # noqa: F401
    except ImportError:
        with pytest.raises(URDFError, match=r"xacro.*pip install xacro.*xacro .*arm\.urdf\.xacro > arm\.urdf"):
            Robot.from_urdf(path)
    else:
        r = Robot.from_urdf(path)
        assert r.dof == 1 and r.origin[0, 0, 3] == pytest.approx(0.3)
    # xacro macros in a file named .urdf, or in a string: never a silent 0-dof robot
    plain = tmp_path / "arm.urdf"
    plain.write_text(XACRO)
    for load in (lambda: Robot.from_urdf(plain), lambda: Robot.from_urdf_string(XACRO)):
        try:
            r = load()
        except URDFError as e:
            assert "xacro" in str(e)
        else:
            assert r.dof == 1


# ---------------------------------------------------------------------------- parameters set through the API
@pytest.mark.parametrize(
    "g, kind, frag",
    [
        ((0, 0, np.nan), ValueError, "finite"),
        ((0, 0, np.inf), ValueError, "finite"),
        ((0, 9.81), ValueError, "(3,)"),
        (None, TypeError, "None"),
        ("down", TypeError, "gravity"),
        ([[0, 0, -9.81]], ValueError, "(3,)"),
    ],
)
def test_gravity_checked(arm3r, g, kind, frag):
    with pytest.raises(kind, match="gravity") as info:
        arm3r.with_gravity(g)
    assert frag in str(info.value)
    with pytest.raises(kind, match="gravity"):
        Robot.from_urdf(robots.find("3r"), gravity=g)


@pytest.mark.parametrize(
    "kw, kind, frag",
    [
        (dict(damping={"joint1": np.nan}), ValueError, "damping['joint1'] must be finite"),
        (dict(damping={"joint1": -1.0}), ValueError, "≥ 0"),
        (dict(friction=[1.0, np.inf, 0.0]), ValueError, "friction must be finite"),
        (dict(friction=[1.0, -1.0, 0.0]), ValueError, "joint 'joint2'"),
        (dict(damping={"joint1": None}), TypeError, "damping['joint1'] must be a number"),
        (dict(damping={"joint_1": 1.0}), ValueError, "did you mean 'joint1'"),
        (dict(damping=[1.0, 2.0]), ValueError, "(3,)"),
        (dict(damping="0.1"), TypeError, "mapping"),
    ],
)
def test_with_friction_checked(arm3r, kw, kind, frag):
    with pytest.raises(kind) as info:
        arm3r.with_friction(**kw)
    assert frag in str(info.value)


@pytest.mark.parametrize(
    "eps, kind", [(-0.1, ValueError), (0.0, ValueError), (np.nan, ValueError), (np.inf, ValueError), ("0.1", TypeError)]
)
def test_friction_smoothing_checked(arm3r, eps, kind):
    z = np.zeros(3)
    with pytest.raises(kind, match="smoothing"):
        arm3r.friction_torque(np.ones(3), smoothing=eps)
    with pytest.raises(kind, match="friction_smoothing"):
        arm3r.inverse_dynamics(z, z, z, friction=True, friction_smoothing=eps)


def test_wrenches_checked(arm3r):
    z = np.zeros(3)
    W = np.arange(6.0)
    with pytest.raises(TypeError, match="mapping.*list of pairs"):
        arm3r.inverse_dynamics(z, z, z, wrenches=[("tool", W)])
    with pytest.raises(ValueError, match=r"wrenches\['tool'\] must be finite"):
        arm3r.inverse_dynamics(z, z, z, wrenches={"tool": np.full(6, np.nan)})
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 6\)"):
        arm3r.inverse_dynamics(z, z, z, wrenches={"tool": np.ones(3)})
    with pytest.raises(TypeError, match=r"wrenches\['tool'\]"):
        arm3r.inverse_dynamics(z, z, z, wrenches={"tool": "up"})
    with pytest.raises(ValueError, match=r"no link named 'tol'; closest: 'tool'"):
        arm3r.inverse_dynamics(z, z, z, wrenches={"tol": W})
    with pytest.raises(
        ValueError,
        match=r"wrench_frame must be one of 'world', 'local', 'local_world_aligned'.*"
        r"did you mean 'world'",
    ):
        arm3r.inverse_dynamics(z, z, z, wrenches={"tool": W}, wrench_frame="wrld")


@pytest.mark.parametrize(
    "fn, kind, frag",
    [
        (lambda t, q, qd: None, TypeError, "returned None"),
        (lambda t, q, qd: np.zeros(2), ValueError, "shape (3,)"),
        (lambda t, q, qd: "x", TypeError, "numbers"),
        (lambda t, q, qd: np.full(3, np.nan), ValueError, "non-finite"),
        (3.0, TypeError, "function"),
    ],
)
def test_torque_other_checked(arm3r, fn, kind, frag):
    z = np.zeros(3)
    with pytest.raises(kind, match="torque_other") as info:
        arm3r.inverse_dynamics(z, z, z, torque_other=fn)
    assert frag in str(info.value)


def test_jacobian_frame_and_link_typos(arm3r):
    q = np.zeros(3)
    with pytest.raises(ValueError, match="frame must be one of 'world', 'local', 'local_world_aligned'"):
        arm3r.jacobian(q, "tool", frame="locall")
    with pytest.raises(ValueError, match=r"no link named 'link_3'; closest: 'link3'"):
        arm3r.jacobian(q, "link_3")
    with pytest.raises(ValueError, match="closest: 'tool'"):
        arm3r.link_pose(q, "Tool")


# ---------------------------------------------------------------------------- primitives' shapes
@pytest.mark.parametrize(
    "fn, arg, frag",
    [
        (so3.hat, np.zeros(2), r"so3.hat: w must have shape \(\.\.\., 3\), got \(2,\)"),
        (so3.exp, np.zeros((4, 2)), r"so3.exp: w must have shape \(\.\.\., 3\), got \(4, 2\)"),
        (so3.vee, np.zeros((3, 2)), r"so3.vee: W must have shape \(\.\.\., 3, 3\)"),
        (so3.log, np.zeros(9), r"so3.log: R must have shape \(\.\.\., 3, 3\), got \(9,\)"),
        (se3.exp, np.zeros(3), r"se3.exp: T must have shape \(\.\.\., 6\)"),
        (se3.inv, np.eye(3), r"se3.inv: H must have shape \(\.\.\., 4, 4\)"),
        (se3.Ad, np.eye(3), r"se3.Ad: H"),
        (se3.ad, np.zeros(5), r"se3.ad: T"),
        (se3.log, 1.0, r"se3.log: H must have shape \(\.\.\., 4, 4\), got \(\)"),
    ],
)
def test_primitive_shape_errors_name_the_expected_shape(fn, arg, frag):
    with pytest.raises(ValueError, match=frag):
        fn(arg)


def test_primitives_still_batch():
    w = np.random.default_rng(0).normal(size=(2, 5, 3))
    assert so3.hat(w).shape == (2, 5, 3, 3)
    np.testing.assert_allclose(so3.vee(so3.hat(w)), w)
    assert se3.exp(np.zeros((4, 6))).shape == (4, 4, 4)


def test_xacro_without_the_package_is_refused_with_a_how_to(tmp_path, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "xacro", None)  # as if not installed
    path = tmp_path / "arm.urdf.xacro"
    path.write_text(XACRO)
    with pytest.raises(URDFError, match=r"xacro.*pip install xacro.*xacro .*arm\.urdf\.xacro > arm\.urdf"):
        Robot.from_urdf(path)
    plain = tmp_path / "arm.urdf"
    plain.write_text(XACRO)
    with pytest.raises(URDFError, match="xacro"):
        Robot.from_urdf(plain)
    with pytest.raises(URDFError, match="uses xacro macros"):
        Robot.from_urdf_string(XACRO)


# ---------------------------------------------------------------------------- the structural checks (each can fail)
def test_duplicate_link_and_joint_names(tmp_path):
    text = urdf()
    refused(tmp_path, text.replace('<link name="b">', '<link name="a">', 1), "link 'a' is defined twice")
    refused(tmp_path, text.replace('joint name="jb"', 'joint name="ja"'), "joint 'ja' is defined twice")


def test_mass_missing_its_value(tmp_path):
    refused(tmp_path, urdf(INERTIAL.replace('<mass value="1.0"/>', "<mass/>")), "link 'b'", "<mass>", "'value'")


# ---------------------------------------------------------------------------- issue 30: URDFs from the field
def strict_refused(tmp_path, text: str, *fragments: str) -> str:
    """``refused`` for what loads with a warning and ``strict=True`` refuses."""
    path = tmp_path / "odd.urdf"
    path.write_text(text)
    with pytest.raises(URDFError) as info:
        Robot.from_urdf(path, strict=True)
    msg = str(info.value)
    for f in ("odd.urdf",) + fragments:
        assert f in msg, f"{f!r} not in {msg!r}"
    return msg


def test_inertial_without_mass_or_inertia_warns_naming_the_link_then_strict_refuses(tmp_path):
    # as Pinocchio (urdfdom) reads them: no <inertia> is a point mass, no <mass> a massless link
    no_mass = INERTIAL.replace('<mass value="1.0"/>', "")
    no_inertia = INERTIAL.split("<inertia ")[0] + "</inertial>"
    for inertial, what, meaning in ((no_mass, "<mass>", "massless"), (no_inertia, "<inertia>", "point mass")):
        with pytest.warns(URDFWarning, match=f"'odd'.*link 'b' has an <inertial> without {what}: .*{meaning}"):
            r = Robot.from_urdf_string(urdf(inertial), name="odd")
        assert r.link_inertias["b"][0] == (0.0 if what == "<mass>" else 1.0)
        strict_refused(tmp_path, urdf(inertial), "link 'b'", f"without {what}", "strict=True")
    # what stays refused: a <mass> without its value, a partly written <inertia> (a typo, not a point mass)
    refused(tmp_path, urdf(INERTIAL.replace('ixy="0" ', "")), "link 'b'", "<inertia>", "'ixy'")


def test_an_undeclared_prefix_is_named_with_the_declaration_to_add(tmp_path):
    text = urdf(joint_b="<mycad:color value='red'/>")
    with pytest.warns(URDFWarning, match=r"prefix 'mycad:' \(on 1 element, first <mycad:color> at line 10\).*ignored"):
        Robot.from_urdf_string(text)
    strict_refused(tmp_path, text, "'mycad:'", 'xmlns:mycad="<any URI>"', "line 10")
    # a declaration holds inside its element only: used outside it, the prefix is still undeclared
    scoped = text.replace('<link name="a">', '<link name="a" xmlns:mycad="urn:cad">')
    with pytest.warns(URDFWarning, match="'mycad:'"):
        Robot.from_urdf_string(scoped)
    declared = text.replace('<robot name="two">', '<robot name="two" xmlns:mycad="urn:cad">')
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Robot.from_urdf_string(declared, strict=True)


def test_an_undeclared_prefix_does_not_hide_what_else_is_malformed(tmp_path):
    # the file's other defect is named (its line), not the prefix
    text = urdf(joint_b="<drake:x/>").replace("</joint>\n</robot>", "</jointt>\n</robot>")
    msg = refused(tmp_path, text, "malformed XML", "mismatched tag", "line 10")
    assert "prefix" not in msg.split("broken.urdf")[1]


def test_an_undeclared_xacro_prefix_is_a_xacro_file():
    text = urdf().replace("</robot>", '<xacro:property name="l" value="0.3"/></robot>')
    with pytest.raises(URDFError, match="uses xacro macros"):
        Robot.from_urdf_string(text)


def test_an_undeclared_prefix_liescrew_cannot_declare_is_refused_naming_it():
    # UTF-16 text: the declaration cannot be added in place, so the fix is named instead
    text = '<?xml version="1.0" encoding="UTF-16"?>\n<robot name="t"><link name="base"/><drake:x/></robot>'
    with pytest.raises(URDFError, match=r"URDF string.*prefix 'drake:'.*<robot xmlns:drake=\"http://drake\.mit\.edu\""):
        Robot.from_urdf_string(text.encode("utf-16"))
