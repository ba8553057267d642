"""Lists the joints (name, type, axis, parent, child, limits, damping, friction), the links (mass, centre of mass,
inertia), the total mass and the dof."""

from __future__ import annotations

import argparse

from liescrew.cli import options as O
from liescrew.cli.output import num, nums, plain, table
from liescrew.errors import URDFError

HELP = "a URDF's joints, links, masses and dof"


def add_options(p) -> None:
    """The options of ``liescrew info`` (its description: this module's docstring)."""
    O.urdf_argument(p)
    O.robot_options(p, "info")
    p.set_defaults(func=command)


def command(args: argparse.Namespace) -> int:
    import numpy as np

    try:
        robot = O.robot(args, floating=args.floating)
    except (FileNotFoundError, URDFError) as e:
        return O.fail("info", e)
    fmt = lambda x: "—" if x is None else num(x, ".4g")  # noqa: E731
    joints = len(robot.urdf_joints) + (1 if robot.base_joint else 0)
    print(f"{robot.name}: {robot.dof} dof, root link {robot.root!r}, {joints} joints, {len(robot.link_inertias)} links")
    if robot.floating:
        print(
            f"floating base: the root link {robot.root!r} is a free body of mass "
            f"{num(robot.base_inertia[5, 5])} kg"
            + (f" (the URDF's floating joint {robot.base_joint!r} from 'world')" if robot.base_joint else "")
            + f"; q has 7 + {robot.dof} = {robot.nq} values (p, quaternion w x y z, joints), velocities "
            f"6 + {robot.dof} = {robot.nv} (base body twist ω, v, joint rates)"
        )
    print(
        f"total mass {num(sum(m for m, _, _ in robot.link_inertias.values()))} kg "
        f"(moving: {num(robot.total_mass)} kg); gravity {plain(robot.gravity)}"
    )
    print("\njoints (depth-first; q follows the moving ones in this order):")
    rows = []
    if robot.base_joint:  # the URDF's floating joint: the free base, six coordinates of its own
        rows.append([robot.base_joint, "floating", "—", "world", robot.root] + ["—"] * 6)
    for j in robot.urdf_joints:
        axis = "—" if j["axis"] is None else "(" + nums(j["axis"], ".3g") + ")"
        rows.append(
            [j["name"], j["type"] + (" mimic" if j["mimic"] else ""), axis, j["parent"], j["child"]]
            + [fmt(j[k]) for k in ("lower", "upper", "velocity", "effort", "damping", "friction")]
        )
    table(
        ["name", "type", "axis", "parent", "child", "lower", "upper", "velocity", "effort", "damping", "friction"],
        rows,
        right_from=5,
    )
    print("\nlinks (centre of mass in the link frame; rotational inertia at the centre of mass, link axes):")
    rows = []
    for name, (m, c, J) in robot.link_inertias.items():
        J = np.asarray(J)
        rows.append(
            [
                name,
                num(m, ".4g"),
                "(" + nums(np.asarray(c), ".4g") + ")",
                nums((J[0, 0], J[1, 1], J[2, 2], J[0, 1], J[0, 2], J[1, 2]), ".4g", " "),
            ]
        )
    table(["name", "mass", "centre of mass", "inertia (ixx iyy izz ixy ixz iyz)"], rows, right=(1,))
    if robot.mimic_joints:
        print(
            f"\n<mimic> is ignored: {', '.join(robot.mimic_joints)} are independent coordinates (as Pinocchio's "
            "default); Robot.from_urdf(path, mimic=True) makes them follow their joint"
        )
    status = robot._compiled.status(robot)
    cached = [k for k, v in status.items() if k != "folder" and v]
    print(
        f"\nbackend {robot.backend!r} (LIESCREW_BACKEND or from_urdf(backend=...)); generated code cached for "
        f"{', '.join(cached) if cached else 'no kernel yet'} in {status['folder']}"
    )
    return 0
