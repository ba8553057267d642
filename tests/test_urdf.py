"""Loading robots: what the model holds, and a clear error for everything wrong in a URDF."""

from __future__ import annotations

import numpy as np
import pytest

from liescrew import Robot, URDFError, URDFWarning, inertia, robots, se3, so3

INERTIAL = """<inertial><origin xyz="0.1 0 0" rpy="0 0 0"/><mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>"""


def two_link(
    joint2: str = "",
    link2: str = INERTIAL,
    type1: str = "revolute",
    extra: str = "",
    axis1: str = '<axis xyz="0 0 1"/>',
    name_attr: str = 'name="two"',
) -> str:
    return f"""<?xml version="1.0"?>
<robot {name_attr}>
  <link name="base"/>
  <link name="a">{INERTIAL}</link>
  <link name="b">{link2}</link>
  <joint name="ja" type="{type1}"><parent link="base"/><child link="a"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>{axis1}<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="jb" type="revolute"><parent link="a"/><child link="b"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>{joint2}</joint>
  {extra}
</robot>
"""


def load_text(tmp_path, text: str, name: str = "robot.urdf") -> Robot:
    path = tmp_path / name
    path.write_text(text)
    return Robot.from_urdf(path)


def raises(tmp_path, text: str, *fragments: str, kind=URDFError):
    path = tmp_path / "bad.urdf"
    path.write_text(text)
    with pytest.raises(kind) as info:
        Robot.from_urdf(path)
    msg = str(info.value)
    for f in fragments:
        assert f in msg, f"{f!r} not in {msg!r}"
    assert "bad.urdf" in msg
    return msg


# ---------------------------------------------------------------------------- what a robot holds
def test_3r_arm(arm3r):
    assert arm3r.dof == 3
    assert arm3r.joint_names == ("joint1", "joint2", "joint3")
    np.testing.assert_allclose(arm3r.screw[0], [0, 0, 1, 0, 0, 0])
    np.testing.assert_allclose(arm3r.screw[1], [0, 1, 0, 0, 0, 0])
    assert arm3r.total_mass == pytest.approx(3.0 + 2.0 + 1.2 + 0.3)  # tool merged into link3
    with pytest.raises(ValueError):
        arm3r.screw[0, 0] = 5.0  # immutable
    with pytest.raises(AttributeError):
        arm3r.name = "other"


def test_fixed_joint_merges_inertia_with_ad_transform(tmp_path):
    welded = """<link name="c">{inertial}</link>
  <joint name="jc" type="fixed"><parent link="b"/><child link="c"/><origin xyz="0.2 0.1 0" rpy="0.3 0.2 0.1"/></joint>
  """.format(inertial=INERTIAL)
    r = load_text(tmp_path, two_link(extra=welded))
    plain = load_text(tmp_path, two_link(), "plain.urdf")
    assert r.dof == 2
    # the welded link's inertia, moved into b's frame: I^b = Ad_{H_b^c}ᵀ I^c Ad_{H_b^c} (rpy: R = Rz Ry Rx)
    rpy = np.array([0.3, 0.2, 0.1])
    Rz, Ry, Rx = so3.exp([0, 0, rpy[2]]), so3.exp([0, rpy[1], 0]), so3.exp([rpy[0], 0, 0])
    H_c_b = se3.from_rp(Rz @ Ry @ Rx, [0.2, 0.1, 0])
    I_c = inertia.spatial(1.0, [0.1, 0, 0], 0.01 * np.eye(3))
    expected = plain.inertia[1] + inertia.transform(I_c, se3.inv(H_c_b))
    np.testing.assert_allclose(r.inertia[1], expected, atol=1e-14)
    assert r.frames["c"][0] == 1
    np.testing.assert_allclose(r.frames["c"][1], H_c_b, atol=1e-15)


def test_axis_is_normalised_and_prismatic_screw(tmp_path):
    r = load_text(tmp_path, two_link(type1="prismatic", axis1='<axis xyz="0 0 2"/>'))
    np.testing.assert_allclose(r.screw[0], [0, 0, 0, 0, 0, 1])
    assert r.joint_types == ("prismatic", "revolute")


def test_default_axis_is_x(tmp_path):
    r = load_text(tmp_path, two_link(axis1=""))
    np.testing.assert_allclose(r.screw[0], [1, 0, 0, 0, 0, 0])


def test_massless_link_and_missing_mesh(tmp_path):
    mesh = '<visual><geometry><mesh filename="package://nowhere/missing.stl"/></geometry></visual>'
    r = load_text(tmp_path, two_link(link2=mesh))
    np.testing.assert_array_equal(r.inertia[1], np.zeros((6, 6)))


def test_mimic_joint_is_an_independent_coordinate(tmp_path):
    r = load_text(tmp_path, two_link(joint2='<mimic joint="ja" multiplier="2"/>'))
    assert r.dof == 2 and r.mimic_joints == ("jb",)


def test_only_fixed_joints_is_dof_zero(tmp_path):
    text = f"""<robot name="statue"><link name="base"/><link name="a">{INERTIAL}</link>
      <joint name="weld" type="fixed"><parent link="base"/><child link="a"/></joint></robot>"""
    r = load_text(tmp_path, text)
    assert r.dof == 0
    q = np.zeros((4, 0))
    assert r.mass_matrix(q).shape == (4, 0, 0)
    assert r.gravity_vector(q).shape == (4, 0)
    np.testing.assert_array_equal(r.potential_energy(q), np.zeros(4))
    assert r.forward_dynamics(q, q, q).shape == (4, 0)


def test_nameless_robot_is_named_after_its_file(tmp_path):
    r = load_text(tmp_path, two_link(name_attr=""), "nameless.urdf")
    assert r.name == "nameless" and r.dof == 2


def test_joint_order_is_depth_first_by_joint_name(tmp_path):
    text = f"""<robot name="tree"><link name="base"/>
      <link name="x">{INERTIAL}</link><link name="y">{INERTIAL}</link><link name="z">{INERTIAL}</link>
      <joint name="zz" type="revolute"><parent link="base"/><child link="x"/><axis xyz="1 0 0"/>
        <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
      <joint name="aa" type="continuous"><parent link="base"/><child link="y"/><axis xyz="0 1 0"/></joint>
      <joint name="mm" type="continuous"><parent link="y"/><child link="z"/><axis xyz="0 0 1"/></joint>
    </robot>"""
    r = load_text(tmp_path, text)
    assert r.joint_names == ("aa", "mm", "zz")
    assert list(r.parent) == [-1, 0, -1]


# ---------------------------------------------------------------------------- errors
def test_missing_file():
    with pytest.raises(FileNotFoundError, match="no/such/robot.urdf"):
        Robot.from_urdf("no/such/robot.urdf")


def test_malformed_xml(tmp_path):
    raises(tmp_path, two_link()[:-20], "malformed XML")


def test_not_a_robot(tmp_path):
    raises(tmp_path, "<sdf><model/></sdf>", "<sdf>", "<robot>")


def test_joint_with_missing_child_link(tmp_path):
    text = two_link().replace('<child link="b"/>', '<child link="ghost"/>')
    raises(tmp_path, text, "jb", "ghost")


def test_joint_with_missing_parent_link(tmp_path):
    text = two_link().replace('<parent link="a"/>', '<parent link="ghost"/>')
    raises(tmp_path, text, "jb", "ghost")


def test_more_than_one_root(tmp_path):
    raises(tmp_path, two_link(extra=f'<link name="island">{INERTIAL}</link>'), "more than one root", "island")


def test_loop_second_parent(tmp_path):
    loop = """<joint name="back" type="revolute"><parent link="b"/><child link="a"/><axis xyz="1 0 0"/>
      <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"""
    raises(tmp_path, two_link(extra=loop), "loop", "back", "'a'")


def test_loop_without_root(tmp_path):
    text = f"""<robot name="ring"><link name="a">{INERTIAL}</link><link name="b">{INERTIAL}</link>
      <joint name="ab" type="continuous"><parent link="a"/><child link="b"/></joint>
      <joint name="ba" type="continuous"><parent link="b"/><child link="a"/></joint></robot>"""
    raises(tmp_path, text, "loop")


@pytest.mark.parametrize("kind", ["floating", "planar", "spherical"])
def test_unsupported_joint_type(tmp_path, kind):
    raises(tmp_path, two_link(type1=kind), "ja", kind, "unsupported")


def test_zero_axis(tmp_path):
    raises(tmp_path, two_link(axis1='<axis xyz="0 0 0"/>'), "ja", "zero axis")


def test_negative_mass(tmp_path):
    raises(tmp_path, two_link(link2=INERTIAL.replace('value="1.0"', 'value="-2"')), "'b'", "negative")


def test_inertia_not_positive_semidefinite(tmp_path):
    # a moving body whose inertia makes M(q) indefinite (negative about its own joint's axis) is refused
    bad = INERTIAL.replace('iyy="0.01"', 'iyy="-0.5"')
    raises(tmp_path, two_link(link2=bad), "'b'", "positive semidefinite", "indefinite")


def test_inertia_not_positive_semidefinite_that_leaves_M_positive_warns(tmp_path):
    # eigenvalue −0.49 along (1, −1, 0)/√2, but 'b' only ever turns about y (ja is fixed): M stays PD
    bad = INERTIAL.replace('ixy="0"', 'ixy="0.5"')
    path = tmp_path / "odd.urdf"
    path.write_text(two_link(link2=bad, type1="fixed"))
    with pytest.warns(URDFWarning, match=r"odd\.urdf.*'b'.*not positive semidefinite.*-0\.49"):
        r = Robot.from_urdf(path)
    assert r.dof == 1 and r.mass_matrix(np.zeros(1))[0, 0] == pytest.approx(0.01 + 1.0 * 0.1**2)
    with pytest.raises(URDFError, match="'b'.*not positive semidefinite"):
        Robot.from_urdf(path, strict=True)


@pytest.mark.parametrize("attr", ["ixx", "ixy", "ixz", "iyy", "iyz", "izz"])
def test_inertia_missing_an_attribute(tmp_path, attr):
    bad = INERTIAL.replace(f'{attr}="', 'unused="')
    raises(tmp_path, two_link(link2=bad), "'b'", attr)


def test_non_numeric_value(tmp_path):
    raises(tmp_path, two_link(link2=INERTIAL.replace('value="1.0"', 'value="heavy"')), "'b'", "heavy")


def test_singular_mass_matrix_names_the_joint(tmp_path):
    r = load_text(tmp_path, two_link(link2=""))  # joint jb moves a massless link
    q = np.zeros(2)
    for method in ("recursive", "lagrange"):
        with pytest.raises(np.linalg.LinAlgError, match="jb"):
            r.forward_dynamics(q, q, q, method=method)


def test_shape_errors(arm3r):
    with pytest.raises(ValueError, match=r"\(\.\.\., 3\)"):
        arm3r.mass_matrix(np.zeros(4))
    with pytest.raises(ValueError, match="qd"):
        arm3r.coriolis_matrix(np.zeros(3), np.zeros(2))
    with pytest.raises(ValueError, match="leading batch axes"):
        arm3r.inverse_dynamics(np.zeros((2, 3)), np.zeros((5, 3)), np.zeros(3))
    with pytest.raises(ValueError, match="method"):
        arm3r.mass_matrix(np.zeros(3), method="magic")


def test_unknown_robot_name_lists_known_ones():
    with pytest.raises(FileNotFoundError) as info:
        robots.find("no_such_robot")
    assert "3r" in str(info.value) and "ur5_robot" in str(info.value)


# ---------------------------------------------------------------------------- issue 30: URDFs from the field
# Each form that other robot packages write and Pinocchio reads: loads with one URDFWarning naming what it is
# (and what was done), agrees with Pinocchio on every term, and strict=True refuses it naming what to write.
FIELD_LINK = """<inertial><origin xyz="{c}" rpy="0.1 0.2 0.3"/><mass value="{m}"/>
      <inertia ixx="0.02" ixy="0.001" ixz="0" iyy="0.03" iyz="0.002" izz="0.04"/></inertial>"""
DRAKE = {  # where Drake's files put their own elements and attributes
    "collision": """<collision><geometry><mesh filename="b.obj" drake:declare_convex=""/></geometry>
      <drake:proximity_properties><drake:mu_dynamic value="0.5"/></drake:proximity_properties></collision>""",
    "robot": """<drake:collision_filter_group name="fingers"><drake:member link="b"/>
      <drake:ignored_collision_filter_group name="fingers"/></drake:collision_filter_group>
      <drake:joint name="extra" type="planar"><parent link="base"/><child link="c"/></drake:joint>
      <gazebo reference="b"><gazebo:plugin filename="x.so"/></gazebo>""",
}


def field_robot(form: str = "", declare: str = "") -> str:
    """A three-joint tree (a revolute chain and a prismatic branch, a welded tool) with one of the field forms:
    ``"prefix"`` (Drake's and Gazebo's undeclared prefixes), ``"point_mass"`` (link b: no <inertia>),
    ``"no_mass"`` (the welded tool: no <mass>), ``"placeholder_limits"`` (ja and jb: [0, 0])."""
    b = FIELD_LINK.format(c="0.1 0.05 0.2", m=1.5)
    tool = FIELD_LINK.format(c="0.02 0 0.05", m=0.3)
    lim_a = lim_b = 'lower="-1.5" upper="1.5"'
    if form == "point_mass":
        b = b.split("<inertia ")[0] + "</inertial>"
    if form == "no_mass":
        tool = tool.replace('<mass value="0.3"/>', "")
    if form == "placeholder_limits":
        lim_a, lim_b = 'lower="0" upper="0"', 'lower="-0.0" upper="0.0"'
    drake = DRAKE if form == "prefix" else {"collision": "", "robot": ""}
    return f"""<?xml version="1.0"?>
<robot name="field"{declare}>
  <link name="base"/>
  <link name="a">{FIELD_LINK.format(c="0 0 0.15", m=2.0)}</link>
  <link name="b">{b}{drake["collision"]}</link>
  <link name="c">{FIELD_LINK.format(c="0.05 0 0", m=0.7)}</link>
  <link name="tool">{tool}</link>
  <joint name="ja" type="revolute"><parent link="base"/><child link="a"/><origin xyz="0 0 0.1"/>
    <axis xyz="0 0 1"/><limit {lim_a} effort="10" velocity="2"/></joint>
  <joint name="jb" type="revolute"><parent link="a"/><child link="b"/><origin xyz="0 0 0.3" rpy="0.2 0 0"/>
    <axis xyz="0 1 0"/><limit {lim_b} effort="10" velocity="2"/></joint>
  <joint name="jc" type="prismatic"><parent link="a"/><child link="c"/><origin xyz="0.1 0 0.2"/>
    <axis xyz="1 0 0"/><limit lower="-0.2" upper="0.2" effort="10" velocity="1"/></joint>
  <joint name="weld" type="fixed"><parent link="b"/><child link="tool"/><origin xyz="0 0.1 0.25"/></joint>
  {drake["robot"]}
</robot>
"""


FIELD_FORMS = {  # form: (what the warning names, what it says was done, what strict=True's error names)
    "prefix": (["'drake:'", "'gazebo:'"], "ignored", ['xmlns:drake="http://drake.mit.edu"', "xmlns:gazebo="]),
    "point_mass": (["link 'b'", "without <inertia>"], "point mass", ["link 'b'", "write the <inertia>"]),
    "no_mass": (["link 'tool'", "without <mass>"], "massless", ["link 'tool'", '<mass value="...">']),
    "placeholder_limits": (["joints 'ja', 'jb'", 'lower="0" upper="0"'], "no position limit", ["joints 'ja', 'jb'"]),
}


def _urdf_warnings(load) -> tuple[Robot, list[str]]:
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        robot = load()
    return robot, [str(w.message) for w in caught if issubclass(w.category, URDFWarning)]


@pytest.mark.parametrize("form", list(FIELD_FORMS))
def test_a_field_form_loads_with_one_warning_and_strict_refuses_it(tmp_path, form):
    names, done, fix = FIELD_FORMS[form]
    path = tmp_path / f"{form}.urdf"
    path.write_text(field_robot(form))
    robot, said = _urdf_warnings(lambda: Robot.from_urdf(path))
    assert len(said) == 1, said
    assert f"{form}.urdf" in said[0] and done in said[0] and "strict=True refuses" in said[0], said[0]
    for name in names:
        assert name in said[0], (name, said[0])
    assert robot.dof == 3
    with pytest.raises(URDFError) as info:
        Robot.from_urdf(path, strict=True)
    for name in [f"{form}.urdf"] + fix:
        assert name in str(info.value), (name, str(info.value))
    # from a string: the same robot and the same warning, labelled as a string
    again, said = _urdf_warnings(lambda: Robot.from_urdf_string(path.read_text()))
    assert len(said) == 1 and "URDF string" in said[0] and done in said[0]
    np.testing.assert_array_equal(again.inertia, robot.inertia)


@pytest.mark.parametrize("form", list(FIELD_FORMS))
def test_a_field_form_agrees_with_pinocchio(tmp_path, form):
    """Pinocchio (urdfdom) reads each form as it is: the same text, every term compared."""
    import pinocchio as pin

    from liescrew.tools import validate

    path = tmp_path / f"{form}.urdf"
    path.write_text(field_robot(form))
    pin.buildModelFromXML(path.read_text())  # Pinocchio reads the very text (no namespace declared)
    report = validate.compare(path, samples=4, seed=3, backend="generic", name=form)
    bad = {k: v for k, v in report.errors.items() if not v <= validate.TOLERANCE}
    assert not bad and report.passed, bad
    assert "qdd" in report.errors and len(report.warnings) == 1, (report.errors, report.warnings)


def test_what_each_field_form_means(tmp_path):
    plain = Robot.from_urdf_string(field_robot())
    # undeclared prefixes: their elements are ignored, so the robot is the one with them declared
    declared = Robot.from_urdf_string(
        field_robot("prefix", ' xmlns:drake="http://drake.mit.edu" xmlns:gazebo="urn:gazebo"')
    )
    undeclared, _ = _urdf_warnings(lambda: Robot.from_urdf_string(field_robot("prefix")))
    for r in (declared, undeclared):
        assert r.joint_names == plain.joint_names
        np.testing.assert_array_equal(r.inertia, plain.inertia)
    # no <inertia>: the mass at the <inertial> origin, zero rotational inertia
    point, _ = _urdf_warnings(lambda: Robot.from_urdf_string(field_robot("point_mass")))
    m, c, J = point.link_inertias["b"]
    assert m == 1.5 and np.allclose(c, [0.1, 0.05, 0.2]) and not J.any()
    zero = '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>'
    written = (
        field_robot()
        .replace(FIELD_LINK.format(c="0.1 0.05 0.2", m=1.5), "")
        .replace(
            '<link name="b">',
            f'<link name="b"><inertial><origin xyz="0.1 0.05 0.2"/><mass value="1.5"/>{zero}</inertial>',
        )
    )
    np.testing.assert_allclose(point.inertia, Robot.from_urdf_string(written).inertia, rtol=0, atol=1e-15)
    # no <mass>: a massless link, its <inertia> ignored (the tool is welded to b: b's inertia is its own)
    light, _ = _urdf_warnings(lambda: Robot.from_urdf_string(field_robot("no_mass")))
    assert light.link_inertias["tool"][0] == 0.0 and not light.link_inertias["tool"][2].any()
    assert light.total_mass == pytest.approx(plain.total_mass - 0.3)
    # [0, 0] limits: no position limit, for every consumer of the model
    free, _ = _urdf_warnings(lambda: Robot.from_urdf_string(field_robot("placeholder_limits")))
    assert np.isnan(free.lower[:2]).all() and np.isnan(free.upper[:2]).all()
    assert free.lower[2] == -0.2 and free.upper[2] == 0.2
    assert [(j["lower"], j["upper"]) for j in free.urdf_joints if j["name"] in ("ja", "jb")] == [(None, None)] * 2


def test_placeholder_limits_are_said_at_load_not_in_simulation():
    """example-robot-data's double pendulum writes <limit lower="0" upper="0"> on both joints: one warning at
    load naming them, and the simulation (which stops or warns at URDF limits) sees joints without limits."""
    from liescrew.tools.simulate import JointLimitWarning, simulate

    robot, said = _urdf_warnings(lambda: Robot.from_urdf(robots.find("double_pendulum")))
    assert len(said) == 1 and "joints 'joint1', 'joint2'" in said[0] and "no position limit" in said[0], said
    assert np.isnan(robot.lower).all() and np.isnan(robot.upper).all()
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        traj = simulate(robot, np.array([0.5, -0.3]), np.zeros(2), 0.05, 1e-3)
    assert np.abs(traj.q).max() > 0.1  # the joints are away from 0 throughout
    assert not [w for w in caught if issubclass(w.category, JointLimitWarning)]
    simulate(robot, np.array([0.5, -0.3]), np.zeros(2), 0.05, 1e-3, limits="error")  # nothing to leave
    with pytest.raises(URDFError, match=r"double_pendulum\.urdf.*joints 'joint1', 'joint2'.*real limits"):
        Robot.from_urdf(robots.find("double_pendulum"), strict=True)


def test_simulate_on_the_command_line_says_the_placeholder_limits_once_at_load(capsys):
    from liescrew import cli

    assert cli.main(["simulate", "double_pendulum", "--t", "0.05", "--quiet"]) == 0
    err = [x for x in capsys.readouterr().err.splitlines() if x.strip()]
    assert len(err) == 1 and "joints 'joint1', 'joint2'" in err[0] and "placeholder limits" in err[0], err
    assert not any("left its URDF limits" in x for x in err)
    assert cli.main(["simulate", "double_pendulum", "--t", "0.05", "--quiet", "--strict"]) == 2
    assert "real limits" in capsys.readouterr().err
