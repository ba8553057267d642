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
