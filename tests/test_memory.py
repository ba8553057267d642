"""Large batches are computed in chunks: memory stays near the size of the output."""

from __future__ import annotations

import tracemalloc

import numpy as np

from liescrew import Robot, robots


def test_mass_matrix_of_a_million_panda_configurations_needs_little_more_than_its_output():
    robot = Robot.from_urdf(robots.find("panda"))
    B, n = 1_000_000, robot.dof
    q = np.random.default_rng(0).uniform(-2.0, 2.0, (B, n))
    robot.mass_matrix(q[:10])  # warm up outside the measurement
    tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        base = tracemalloc.get_traced_memory()[0]
        M = robot.mass_matrix(q)
        peak = tracemalloc.get_traced_memory()[1] - base
    finally:
        tracemalloc.stop()
    output = M.nbytes
    assert M.shape == (B, n, n)
    extra = peak - output
    print(f"\nM of 10⁶ Panda configurations: {extra / 2**20:.1f} MiB beyond its {output / 2**20:.0f} MiB output")
    # the README says 18 MiB: the working set of one chunk, not of the whole batch (~10x the output)
    assert extra < 32 * 2**20, f"peak {peak / 2**20:.0f} MiB for an output of {output / 2**20:.0f} MiB"
    np.testing.assert_allclose(M[123_456], robot.mass_matrix(q[123_456]), atol=1e-13)
