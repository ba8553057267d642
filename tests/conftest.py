"""Shared fixtures: the robots the tests use, real and random (random ones are written as URDF files)."""

from __future__ import annotations

import numpy as np
import pytest

from liescrew import Robot, random_robot, robots

# Pinocchio is part of the test extra: a missing one is an install error, never a skip.
import pinocchio  # noqa: F401

STANDARD = dict(robots.STANDARD)  # label -> lookup name


@pytest.fixture(scope="session")
def random_files(tmp_path_factory):
    """``make(n, seed, tree=False, **kw) -> path`` writes a random robot's URDF once per session."""
    folder = tmp_path_factory.mktemp("random_robots")
    cache: dict = {}

    def make(n: int, seed: int, tree: bool = False, **kw) -> str:
        key = (n, seed, tree, tuple(sorted(kw.items())))
        if key not in cache:
            path = folder / f"{'tree' if tree else 'chain'}_{n}_{seed}_{len(cache)}.urdf"
            path.write_text(random_robot.random_urdf(n, seed, tree=tree, **kw))
            cache[key] = str(path)
        return cache[key]

    return make


@pytest.fixture(scope="session")
def arm3r() -> Robot:
    return Robot.from_urdf(robots.find("3r"))


def states(robot: Robot, batch: tuple[int, ...] = (), seed: int = 0):
    rng = np.random.default_rng(seed)
    shape = batch + (robot.dof,)
    return rng.uniform(-np.pi, np.pi, shape), rng.normal(size=shape), rng.normal(size=shape)
