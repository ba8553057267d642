"""The rigid body of section 6.1: Ṗ = ad_Tᵀ P + W, integrated on SE(3) by RKMK4; the Dzhanibekov effect."""

from __future__ import annotations

import numpy as np
import pytest

from liescrew import se3
from liescrew.tools import rigid_body

MOMENTS = np.array([1.0, 2.0, 3.0]) * 0.01
BODY = rigid_body.RigidBody.from_principal(0.2, MOMENTS)


def spin(omega):
    return np.concatenate([np.asarray(omega, dtype=float), np.zeros(3)])


def test_gyroscopic_term_does_no_work():
    rng = np.random.default_rng(0)
    body = rigid_body.RigidBody.from_principal(1.3, [0.1, 0.2, 0.25], com=[0.1, -0.2, 0.05])
    T = rng.normal(size=(100, 6)) * 3
    power = np.einsum("bi,bi->b", body.gyroscopic(T), T)
    scale = np.einsum("bi,bi->b", np.abs(body.momentum(T)), np.abs(T))
    assert np.abs(power).max() <= 1e-14 * scale.max()


def test_spin_about_the_largest_and_smallest_axes_stays_put():
    for axis in (0, 2):
        w0 = np.full(3, 1e-3)
        w0[axis] = 5.0
        traj = rigid_body.simulate(BODY, np.eye(4), spin(w0), t_final=5.0, dt=5e-3)
        assert np.abs(traj.T[:, :3] - w0).max() < 0.02, axis


def test_spin_about_the_intermediate_axis_flips_with_the_closed_form_period():
    w0 = np.array([1e-2, 5.0, 1e-2])  # spin about the intermediate axis, perturbed by 0.2 %
    traj = rigid_body.simulate(BODY, np.eye(4), spin(w0), t_final=14.0, dt=2e-3)
    w2 = traj.T[:, 1]
    assert w2.min() < -4.9 and w2.max() > 4.9  # it really flips, all the way over
    s = np.signbit(w2)
    k = np.nonzero(s[1:] != s[:-1])[0]
    crossings = traj.t[k] - w2[k] * (traj.t[k + 1] - traj.t[k]) / (w2[k + 1] - w2[k])
    assert len(crossings) >= 3
    measured = 2.0 * np.mean(np.diff(crossings))
    closed = rigid_body.intermediate_axis_period(MOMENTS, w0)
    print(f"\nDzhanibekov: measured period {measured:.6f} s, closed form {closed:.6f} s")
    assert abs(measured - closed) / closed < 1e-9  # measured 9e-11 here; the README's run (dt = 1e-3, 30 s): 9e-10


def test_energy_and_inertial_momentum_are_conserved_and_the_pose_stays_in_se3():
    T0 = np.array([1e-3, 5.0, 1e-3, 0.3, -0.2, 0.1])
    traj = rigid_body.simulate(BODY, np.eye(4), T0, t_final=4.0, dt=2e-3)
    K = traj.kinetic
    Pw = traj.momentum_world
    dK = np.abs(K - K[0]).max() / K[0]
    dP = np.abs(Pw - Pw[0]).max() / np.abs(Pw[0]).max()
    print(f"\nrigid body, RKMK4, dt = 2e-3, 4 s: kinetic energy drift {dK:.2e}, inertial momentum drift {dP:.2e}")
    assert dK < 1e-8 and dP < 1e-8
    R = traj.H[:, :3, :3]
    np.testing.assert_allclose(np.swapaxes(R, -1, -2) @ R, np.broadcast_to(np.eye(3), R.shape), atol=1e-12)
    np.testing.assert_array_equal(traj.H[:, 3], np.broadcast_to([0, 0, 0, 1.0], (len(traj.t), 4)))
    # the body frame moves: position changes
    assert np.linalg.norm(traj.H[-1, :3, 3]) > 0.1


def test_power_balance_under_an_applied_wrench():
    """ΔK = ∫ W·T dt (eq. 6.4)."""

    def wrench(t, H, T):
        return np.array([0.02 * np.sin(3 * t), 0.01, -0.01 * t, 0.5, -0.3 * np.cos(t), 0.2])

    traj = rigid_body.simulate(BODY, np.eye(4), spin([0.3, 1.0, -0.5]), t_final=2.0, dt=1e-3, wrench=wrench)
    power = np.array([wrench(t, H, T) @ T for t, H, T in zip(traj.t, traj.H, traj.T)])
    work = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * np.diff(traj.t))])
    dK = traj.kinetic - traj.kinetic[0]
    assert np.abs(dK).max() > 0.1
    assert np.abs(dK - work).max() <= 1e-6 * np.abs(dK).max()


def test_rkmk_step_is_fourth_order():
    T0 = np.array([0.5, 3.0, -0.4, 0.2, 0.1, -0.3])
    ref = rigid_body.simulate(BODY, np.eye(4), T0, 1.0, 1e-3).H[-1]
    errs = [np.abs(rigid_body.simulate(BODY, np.eye(4), T0, 1.0, h).H[-1] - ref).max() for h in (0.04, 0.02)]
    assert 12.0 < errs[0] / errs[1] < 20.0  # halving h divides the error by ~2⁴
    assert isinstance(se3.log(ref), np.ndarray)


@pytest.mark.parametrize(
    "mass, moments", [(0.0, MOMENTS), (0.2, np.zeros(3)), (0.2, [0.01, 0.02, 0.0])], ids=["massless", "point", "rod"]
)
def test_a_singular_inertia_is_named_as_a_robot_s_singular_mass_matrix(mass, moments):
    """``I⁻¹`` is formed as a robot's ``M⁻¹`` is (the ``Lᵀ D L`` and its one pivot check): a body with no mass or
    no rotational inertia about an axis raises ``LinAlgError`` saying so, never NumPy's ``Singular matrix``
    (nor a quiet inverse of a matrix singular to rounding)."""
    with pytest.raises(np.linalg.LinAlgError, match=r"'rigid body' has a singular LᵀDL pivot .*no mass or no rotation"):
        rigid_body.RigidBody.from_principal(mass, moments)
