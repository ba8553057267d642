"""A :class:`~liescrew.api.robot.Robot`'s inertial parameters: ``π`` (ten per body, Pinocchio's order, from
:mod:`liescrew.algorithms.regressor`, then the armature of each joint that has one), a copy of the robot with other ones (checked as the URDF loader checks
them), a copy with other 6x6 inertias (its URDF links' inertias kept in step), and the regressor
``Y(q, q̇, q̈)`` with ``τ = Y π`` over leading batch axes.
"""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from liescrew.api._kernels import batch_last, batched
from liescrew.lie import inertia as spatial_inertia
from liescrew.multibody import batch

Array = NDArray[np.float64]


def bodies(robot) -> tuple[str, ...]:
    """The link naming each body of :func:`inertial_parameters`: ``(root,) + body_names`` for a floating robot."""
    return ((robot.root,) if robot.floating else ()) + tuple(robot.body_names)


def _tree(robot):
    """The robot whose joints carry the parameters: a mimic robot's full tree (its bodies and rotors are the tree's)."""
    return getattr(robot, "full", robot)


def rotors(robot) -> tuple[str, ...]:
    """The joints with an armature, in order: one entry of :func:`inertial_parameters` after the bodies' each."""
    from liescrew.algorithms.regressor import armature_joints

    tree = _tree(robot)
    return tuple(tree.joint_names[j] for j in armature_joints(tree))


def inertial_parameters(robot, friction: bool) -> Array:
    """``π`` ``(10 b + a,)``: ten per body (a floating robot's base first), then the armature of the ``a`` joints
    that have one (:func:`rotors`); with ``friction`` ``(b_1 … b_n, f_1 … f_n)`` follow."""
    from liescrew.algorithms.regressor import armature_joints, parameters_of

    I = np.concatenate([robot.base_inertia[None], robot.inertia]) if robot.floating else robot.inertia
    tree = _tree(robot)
    pi = np.concatenate([parameters_of(I).reshape(-1), tree.armature[list(armature_joints(tree))]])
    return np.concatenate([pi, robot.damping, robot.friction]) if friction else pi


def with_inertial_parameters(robot, pi: ArrayLike):
    """A copy of ``robot`` with the parameters ``π`` (``(10 b + a,)`` or ``(10 b + a + 2 n,)``, as
    :func:`inertial_parameters`), each body's checked, each armature and friction coefficient ≥ 0."""
    from liescrew.algorithms.regressor import inertia_of, physical_problem

    n, names, arm = len(robot.damping), robot.parameter_bodies, rotors(robot)
    nb, na = len(names), len(arm)
    p = 10 * nb + na
    x = np.asarray(pi, dtype=float)
    if x.shape not in ((p,), (p + 2 * n,)):
        base = " (the floating base first)" if robot.floating else ""
        rotor = f", then the armature of {', '.join(map(repr, arm))}" if arm else ""
        raise ValueError(
            f"the inertial parameters of {robot.name!r} must have shape ({p},) (10 per body{base}{rotor}) or "
            f"({p + 2 * n},) (with friction), got {x.shape}"
        )
    if not np.all(np.isfinite(x)):
        raise ValueError("the inertial parameters must be finite, got NaN or inf")
    body = x[: 10 * nb].reshape(nb, 10)
    for i in range(nb):
        problem = physical_problem(body[i])
        if problem:
            what = "the floating base" if robot.floating and i == 0 else f"joint {robot.joint_names[i - nb + n]!r}"
            raise ValueError(f"body {names[i]!r} ({what}): {problem}")
    I = inertia_of(body)
    new = robot.with_inertia(I[nb - n :], I[0] if robot.floating else None)
    if na:  # by name: a mimic robot's rotors are its tree's joints
        new = new.with_armature(dict(zip(arm, x[10 * nb : p].tolist())))
    if x.shape == (p + 2 * n,):
        if np.any(x[p:] < 0):
            raise ValueError("friction coefficients (damping, Coulomb) must be non-negative")
        new = new.with_friction(damping=x[p : p + n], friction=x[p + n :])
    return new


def warn_inertia_with(owner: str) -> None:
    """The ``DeprecationWarning`` of ``<owner>.inertia_with``, this release's old name of ``with_inertia`` (named
    like the other copies since issue 31; removed in the next release). At the line that called it."""
    warnings.warn(
        f"{owner}.inertia_with is deprecated and is removed in the next release: use {owner}.with_inertia (the same "
        "arguments), named like the other copies (with_gravity, with_armature, with_inertial_parameters)",
        DeprecationWarning,
        stacklevel=3,
    )


def with_inertia(robot, inertia: ArrayLike, base_inertia: ArrayLike | None):
    """A copy of ``robot`` with the bodies' inertias ``(n, 6, 6)`` (and a floating base's ``(6, 6)``); each on
    its own link as ``(m, c, J_c)``, the links welded to it emptied."""
    I = np.asarray(inertia, dtype=float)
    moved = [(body, link, I[body]) for body, link in enumerate(robot.body_names)]
    extra = {}
    if base_inertia is not None:
        if not robot.floating:
            raise ValueError(f"{robot.name!r} has a fixed base: it has no base_inertia to set")
        extra["base_inertia"] = np.asarray(base_inertia, dtype=float)
        if extra["base_inertia"].shape != (6, 6):
            raise ValueError(f"base_inertia must have shape (6, 6), got {extra['base_inertia'].shape}")
        moved.append((-1, robot.root, extra["base_inertia"]))
    links = dict(robot.link_inertias)
    emptied = {body for body, _, _ in moved}
    for link, (body, _) in robot.frames.items():
        if body in emptied and link in links:
            links[link] = (0.0, np.zeros(3), np.zeros((3, 3)))
    for _, link, Ii in moved:
        m, c, J_c = spatial_inertia.at_com(Ii)  # the parallel-axis move back to the centre of mass
        links[link] = (float(m), c, J_c)
    return replace(robot, inertia=I, link_inertias=links, **extra)


def regressor(robot, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, friction: bool) -> Array:
    """``Y``, ``(..., nv, 10 b + a)`` (the ``a`` columns of the joints with an armature after the bodies'), with
    friction's ``2 n`` columns ``diag(q̇)``, ``diag(sign q̇)`` on the joints'
    rows when ``friction``."""
    from liescrew.algorithms import regressor as _regressor

    n, nv, p = robot.dof, robot.nv, 10 * len(robot.parameter_bodies) + len(rotors(robot))
    chunk = max(64, batch.MATRIX_WORK // max(p * nv, 1))
    Y = batched(robot, batch_last(_regressor.regressor, robot), (nv, p), chunk, q=q, qd=qd, qdd=qdd)
    if not friction:
        return Y
    lead = Y.shape[:-2]
    qd = np.broadcast_to(np.asarray(qd, dtype=float), lead + (nv,))[..., nv - n :]
    eye = np.eye(nv)[:, nv - n :]  # the joints' rows: a free base has no friction
    return np.concatenate([Y, qd[..., None, :] * eye, np.sign(qd)[..., None, :] * eye], axis=-1)
