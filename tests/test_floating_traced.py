"""The KERNEL RULE for the floating base: the kernels, base block included, run on tracer scalars
(:mod:`liescrew.codegen.tracer`) and the recorded straight-line program computes what the kernel computes."""

from __future__ import annotations

import numpy as np
import pytest

from liescrew import Robot, robots
from liescrew.algorithms import aba, coriolis, crba, rnea
from liescrew.codegen import tracer as codegen


def traced(robot, kernel, sizes, args):
    """Records ``kernel(robot, *inputs)`` on symbols, then runs the generated source on ``args``."""
    p = codegen.Program()
    names = [f"x{k}" for k in range(len(sizes))]
    ins = [p.inputs_array(name, (size,)) for name, size in zip(names, sizes)]
    out = codegen.flatten(kernel(robot, *ins))
    env = {"sqrt": np.sqrt, "sin": np.sin, "cos": np.cos}
    exec(p.source("f", names, out), env)
    return np.array(env["f"](*[list(a) for a in args]), dtype=float)


@pytest.mark.parametrize("name", ["quadrotor_base", "solo12"])
def test_floating_kernels_trace_to_straight_line_code(name):
    robot = Robot.from_urdf(robots.find(name), floating=True)
    rng = np.random.default_rng(0)
    q, v, a = robot.random_configuration(rng), rng.normal(size=robot.nv), rng.normal(size=robot.nv)
    col = lambda x: np.asarray(x, dtype=float)[:, None]  # noqa: E731  (batch last, B = 1)
    nq, nv = robot.nq, robot.nv
    cases = [
        (crba.crba, (nq,), (q,)),
        (coriolis.coriolis, (nq, nv), (q, v)),
        (rnea.rnea, (nq, nv, nv), (q, v, a)),
        (rnea.gravity, (nq,), (q,)),
        (lambda r, q, v, t: aba.articulated(r, q, v, t)[0], (nq, nv, nv), (q, v, a)),
    ]
    for kernel, sizes, args in cases:
        expect = np.asarray(kernel(robot, *map(col, args)))[..., 0].reshape(-1)
        np.testing.assert_allclose(traced(robot, kernel, sizes, args), expect, rtol=1e-12, atol=1e-12)
