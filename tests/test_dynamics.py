"""Rigid-payload inverse dynamics (stewart_twin.platform.dynamics) against the MJCF model, finite
differences, the rigid body's kinetic energy and the MuJoCo twin's measured leg forces."""

import numpy as np
import pytest

from stewart_twin.core.frames import GRAVITY_MPS2, euler_to_matrix
from stewart_twin.platform.dynamics import (
    PAYLOAD,
    PayloadParams,
    leg_force_map,
    mass_matrix_and_weight,
)
from stewart_twin.platform.kinematics import lengths_and_jacobian
from stewart_twin.platform.twin import StewartTwin

G = GRAVITY_MPS2
RNG = np.random.default_rng(7)
POSES = np.column_stack(
    [RNG.uniform(-0.3, 0.3, (8, 3)), RNG.uniform(-0.3, 0.3, (8, 2)), RNG.uniform(-0.4, 0.4, 8)]
)
# held poses for the twin: neutral, a sway / heave / roll corner (legs near both rod ends,
# 6-10 kN per leg), pitched and yawed
HELD = np.array(
    [
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, -0.6, 0.2, 0.25, 0.0, 0.0],
        [0.1, 0.0, -0.1, 0.0, 0.15, 0.2],
    ]
)


@pytest.fixture(scope="module")
def twin():
    return StewartTwin()


def _com(q):
    """CoM in fixed aircraft axes (z down), from the rotation matrix directly."""
    return q[:3] + euler_to_matrix(q[3:]) @ np.array([0.0, 0.0, -PAYLOAD.com_height_m])


def test_payload_matches_the_model(twin):
    m = twin.model
    pf = m.body("platform")
    assert pf.mass[0] == pytest.approx(PAYLOAD.mass_kg)
    np.testing.assert_allclose(m.body_ipos[pf.id], [0.0, 0.0, PAYLOAD.com_height_m])
    np.testing.assert_allclose(m.body_inertia[pf.id], PAYLOAD.inertia_kgm2)
    np.testing.assert_allclose(
        twin.force_range_n, [[-PAYLOAD.leg_force_max_n, PAYLOAD.leg_force_max_n]] * 6
    )


def test_weight_is_the_gradient_of_the_potential_energy():
    h = 1e-6
    for q in POSES:
        _, g_q = mass_matrix_and_weight(q)
        grad = [
            (-PAYLOAD.mass_kg * G * (_com(q + h * e)[2] - _com(q - h * e)[2])) / (2 * h)
            for e in np.eye(6)
        ]
        np.testing.assert_allclose(g_q, grad, rtol=1e-7, atol=1e-4)
    # level: the weight acts on heave only, m g (z down, V = -m g z)
    _, g0 = mass_matrix_and_weight(np.zeros(6))
    np.testing.assert_allclose(g0, [0, 0, -PAYLOAD.mass_kg * G, 0, 0, 0], atol=1e-9)


def test_mass_matrix_gives_the_rigid_body_kinetic_energy():
    """0.5 qd^T M qd = 0.5 m |v_com|^2 + 0.5 w^T I w, with v_com and the body rate w taken by
    finite differences of the CoM and the rotation matrix along q + t qd."""
    h = 1e-6
    inertia = np.diag(PAYLOAD.inertia_kgm2)
    for q in POSES:
        qd = RNG.uniform(-1.0, 1.0, 6)
        m_q, _ = mass_matrix_and_weight(q)
        np.testing.assert_allclose(m_q, m_q.T, atol=1e-9)
        assert np.linalg.eigvalsh(m_q).min() > 0.0
        v = (_com(q + h * qd) - _com(q - h * qd)) / (2 * h)
        r = euler_to_matrix(q[3:])
        r_dot = (euler_to_matrix(q[3:] + h * qd[3:]) - euler_to_matrix(q[3:] - h * qd[3:])) / (
            2 * h
        )
        w_hat = r.T @ r_dot
        w = np.array([w_hat[2, 1], w_hat[0, 2], w_hat[1, 0]])
        expect = 0.5 * PAYLOAD.mass_kg * v @ v + 0.5 * w @ inertia @ w
        assert 0.5 * qd @ m_q @ qd == pytest.approx(expect, rel=1e-7)


def test_force_map_solves_the_virtual_work_balance():
    """J^T f = M qdd + G for the returned f, on a batch of poses."""
    _, jac = lengths_and_jacobian(POSES)
    f_map, f0 = leg_force_map(POSES, jac)
    m_q, g_q = mass_matrix_and_weight(POSES)
    qdd = RNG.uniform(-3.0, 3.0, (len(POSES), 6))
    f = np.einsum("kij,kj->ki", f_map, qdd) + f0
    lhs = np.einsum("kji,kj->ki", jac, f)
    np.testing.assert_allclose(lhs, np.einsum("kij,kj->ki", m_q, qdd) + g_q, rtol=1e-9, atol=1e-6)


@pytest.mark.parametrize("k", range(len(HELD)))
def test_static_forces_match_the_twin_holding_a_pose(twin, k):
    """The twin settled at a pose (servo plus the model's static feed-forward): its actuator
    forces are the model's within the weight of the legs, which the model leaves out (4.7 % at
    neutral, tests/test_twin.py)."""
    pose = HELD[k]
    lengths, jac = lengths_and_jacobian(pose)
    _, f_static = leg_force_map(pose, jac)
    twin.reset()
    twin.set_leg_commands(lengths, np.zeros(6))
    twin.step(1500)  # move there
    twin.set_leg_commands(lengths, np.zeros(6), force_ff_n=f_static)
    r = twin.step(1500)
    assert np.max(np.abs(r.leg_vel_mps)) < 1e-5
    np.testing.assert_allclose(r.leg_lengths_m, lengths, atol=2e-4)
    rel = np.abs(r.actuator_force_n - f_static) / np.abs(f_static).max()
    assert rel.max() < 0.06


def test_forces_of_a_moving_payload_match_the_twin(twin):
    """Six-axis 1 Hz sine with the model's forces fed forward: the twin's actuator forces are the
    model's (weight plus ``M qdd``) to the legs' own mass and inertia, which the model leaves out;
    dropping ``M qdd`` misses them by the whole dynamic part (11 kN)."""
    w = 2 * np.pi
    amp = np.array([0.1, 0.1, 0.06, 0.06, 0.06, 0.06])
    phase = np.arange(6) * 0.5

    def traj(t):
        s = np.sin(w * t + phase)
        return amp * (s - np.sin(phase)), amp * w * np.cos(w * t + phase), -amp * w * w * s

    def model(t):
        pose, _, acc = traj(t)
        lengths, jac = lengths_and_jacobian(pose)
        f_map, f_static = leg_force_map(pose, jac)
        return lengths, jac, f_map @ acc + f_static, f_static

    twin.reset()
    err, dyn, meas = [], [], []
    for k in range(300):
        t = twin.read().t_s
        lengths, jac, f, _ = model(t)
        twin.set_leg_commands(lengths, jac @ traj(t)[1], force_ff_n=f)
        r = twin.step(10)
        _, _, f, f_static = model(r.t_s)
        if k >= 100:  # after the start-up transient (the sine starts at speed)
            err.append(r.actuator_force_n - f)
            dyn.append(f - f_static)
            meas.append(r.actuator_force_n)
    err, dyn = np.abs(err).max(), np.abs(dyn).max()
    assert dyn > 8000.0
    assert err < 0.15 * dyn
    assert np.abs(np.array(meas)).max() < 0.999 * PAYLOAD.leg_force_max_n


def test_payload_params_reject_bad_values():
    with pytest.raises(ValueError, match="PayloadParams.mass_kg"):
        PayloadParams(mass_kg=0.0)
    with pytest.raises(ValueError, match="PayloadParams.inertia_kgm2"):
        PayloadParams(inertia_kgm2=(1.0, -1.0, 1.0))
    with pytest.raises(ValueError, match="PayloadParams.leg_force_max_n"):
        PayloadParams(leg_force_max_n=float("nan"))


def test_force_map_elimination_matches_lapack() -> None:
    """The compiled 6 x 6 elimination gives LAPACK's J^-T [M | G] (and raises when singular)."""
    rng = np.random.default_rng(11)
    poses = rng.uniform(-1.0, 1.0, (40, 6)) * np.array([0.4, 0.4, 0.3, 0.3, 0.3, 0.4])
    _l, jac = lengths_and_jacobian(poses)
    f_map, f_static = leg_force_map(poses, jac)
    m_q, g_q = mass_matrix_and_weight(poses)
    for k in range(len(poses)):
        ref = np.linalg.solve(jac[k].T, np.column_stack([m_q[k], g_q[k]]))
        np.testing.assert_allclose(f_map[k], ref[:, :6], rtol=1e-11, atol=1e-8)
        np.testing.assert_allclose(f_static[k], ref[:, 6], rtol=1e-11, atol=1e-8)
    with pytest.raises(np.linalg.LinAlgError):
        leg_force_map(np.zeros((1, 6)), np.zeros((1, 6, 6)))
