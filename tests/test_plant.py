"""The plant against theory: hover, known wrench -> known motion, state read-out, truth wrenches,
contacts, rotor limits and lag. Also the attitude conventions of ppfc_mj.rotation."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from ppfc_mj import rotation
from ppfc_mj.sim.parts import mixer_for
from ppfc_mj.world.effects import Truth, build_effects
from ppfc_mj.world.plant import Plant
from ppfc_mj.world.platform import PAPER_PLATFORM, REALISTIC_PLATFORM
from ppfc_mj.world.scene import build_scene
from ppfc_mj.world.state import InitialState

G = 9.8
NO_TRUTH = {"linear_drag": 0.0, "angular_drag": 0.0, "force": (), "torque": ()}


def make_plant(states, platform=PAPER_PLATFORM, truth=NO_TRUTH, **kwargs) -> Plant:
    """A plant with the truth effects of a scenario ``truth`` block (a plain mapping)."""
    scene = build_scene([platform] * len(states), states, **kwargs)
    effects = build_effects(truth, scene.mass, scene.inertia)
    return Plant(scene, Truth(effects, scene.n_drones))


def fly(plant: Plant, wrench: np.ndarray, steps: int) -> None:
    thrusts = mixer_for(plant.scene).wrench_to_thrusts(np.atleast_2d(wrench))
    for _ in range(steps):
        plant.set_thrusts(thrusts)
        plant.step()


# --- rotation conventions ---------------------------------------------------------------------


def rx(a):
    return np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])


def ry(a):
    return np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])


def rz(a):
    return np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])


def test_rotation_conventions_against_mujoco():
    rng = np.random.default_rng(0)
    euler = rng.uniform([-3, -1.5, -3], [3, 1.5, 3], size=(200, 3))
    quat = rotation.euler_zyx_to_quat_wxyz(euler)
    mats = rotation.quat_wxyz_to_matrix(quat)
    np.testing.assert_allclose(rotation.euler_zyx_to_matrix(euler), mats, atol=1e-12)
    for e, q, r in zip(euler[:20], quat, mats, strict=False):
        np.testing.assert_allclose(rz(e[2]) @ ry(e[1]) @ rx(e[0]), r, atol=1e-12)
        ref = np.empty(9)
        mujoco.mju_quat2Mat(ref, q)
        np.testing.assert_allclose(ref.reshape(3, 3), r, atol=1e-12)
    np.testing.assert_allclose(rotation.quat_wxyz_to_euler_zyx(quat), euler, atol=1e-9)
    np.testing.assert_allclose(rotation.quat_wxyz_to_euler_zyx(-quat), euler, atol=1e-9)
    np.testing.assert_allclose(rotation.matrix_to_euler_zyx(mats), euler, atol=1e-9)
    assert rotation.quat_wxyz_to_matrix(quat.reshape(10, 20, 4)).shape == (10, 20, 3, 3)


def test_euler_rate_matrix_and_shortcut_agree():
    rng = np.random.default_rng(1)
    euler = rng.uniform(-1.2, 1.2, size=(50, 3))
    omega = rng.normal(size=(50, 3))
    t = rotation.euler_rate_matrix(euler)
    phi, theta = euler[0, 0], euler[0, 1]
    expected = [
        [1, np.sin(phi) * np.tan(theta), np.cos(phi) * np.tan(theta)],
        [0, np.cos(phi), -np.sin(phi)],
        [0, np.sin(phi) / np.cos(theta), np.cos(phi) / np.cos(theta)],
    ]
    np.testing.assert_allclose(t[0], expected, atol=1e-12)
    np.testing.assert_allclose(
        rotation.body_rates_to_euler_rates(euler, omega), np.einsum("nij,nj->ni", t, omega)
    )


# --- known wrench in, known motion out ---------------------------------------------------------


def test_hover_holds_position_for_two_seconds():
    plant = make_plant([InitialState((0.0, 0.0, 1.0)), InitialState((1.0, -2.0, 3.0))])
    start = plant.read().position.copy()
    thrust = np.full((2, 4), PAPER_PLATFORM.mass * G / 4)
    drift = 0.0
    for _ in range(2000):
        plant.set_thrusts(thrust)
        plant.step()
        drift = max(drift, np.abs(plant.read().position - start).max())
    assert plant.time == pytest.approx(2.0)
    assert drift < 1e-3


@pytest.mark.parametrize("axis, inertia", [(0, 1.25), (1, 1.25), (2, 2.5)])
def test_unit_torque_gives_inverse_inertia_acceleration(axis, inertia):
    plant = make_plant([InitialState((0.0, 0.0, 5.0))])
    wrench = np.array([G, 0.0, 0.0, 0.0])
    wrench[1 + axis] = 1.0  # 1 N m about body axis
    steps = 50
    fly(plant, wrench, steps)
    omega = plant.read().body_rate[0]
    alpha = omega / (steps * plant.scene.model.opt.timestep)
    assert alpha[axis] == pytest.approx(1.0 / inertia, rel=0.01)
    assert np.abs(np.delete(alpha, axis)).max() < 1e-3 * alpha[axis]


def test_thrust_step_gives_vertical_acceleration():
    plant = make_plant([InitialState((0.0, 0.0, 1.0))])
    u1 = 15.0
    steps = 100
    fly(plant, np.array([u1, 0.0, 0.0, 0.0]), steps)
    accel = plant.read().velocity[0] / (steps * 0.001)
    assert accel[2] == pytest.approx(u1 / PAPER_PLATFORM.mass - G, rel=0.01)
    np.testing.assert_allclose(accel[:2], 0.0, atol=1e-9)
    np.testing.assert_allclose(plant.rotor_thrusts(), u1 / 4)


# --- state read-out ------------------------------------------------------------------------------


def angles_from_xmat(xmat: np.ndarray) -> np.ndarray:
    r = xmat.reshape(3, 3)
    return np.array(
        [np.arctan2(r[2, 1], r[2, 2]), -np.arcsin(r[2, 0]), np.arctan2(r[1, 0], r[0, 0])]
    )


def test_euler_angles_and_rates_along_a_tumbling_trajectory():
    state = InitialState((0, 0, 10), attitude=(0.3, -0.2, 0.5), body_rates=(1.2, 0.4, -0.8))
    plant = make_plant([state])
    m, d = plant.scene.model, plant.scene.data
    # RK4 keeps qpos and qvel consistent to O(dt^4), so a central difference of the angles is the
    # true Euler rate to O(dt^2). (Semi-implicit Euler, the default, offsets them by O(dt).)
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    body = plant.scene.body_ids[0]
    dt = m.opt.timestep
    euler, rates = [], []
    for _ in range(1500):
        plant.step()
        s = plant.read()
        mujoco.mj_forward(m, d)  # refresh xmat for the independent read-out
        np.testing.assert_allclose(s.rotation[0], d.xmat[body].reshape(3, 3), atol=1e-12)
        np.testing.assert_allclose(s.euler[0], angles_from_xmat(d.xmat[body]), atol=1e-9)
        np.testing.assert_allclose(s.position[0], d.xpos[body], atol=1e-12)
        euler.append(s.euler[0].copy())
        rates.append(s.euler_rate[0].copy())
    euler = np.unwrap(np.array(euler), axis=0)
    rates = np.array(rates)
    assert np.ptp(euler, axis=0).min() > 0.5  # it really tumbles
    assert np.abs(euler[:, 1]).max() < 1.0  # away from the Euler singularity
    fd = (euler[2:] - euler[:-2]) / (2 * dt)
    np.testing.assert_allclose(rates[1:-1], fd, atol=1e-5)


def test_read_uses_qpos_not_stale_kinematics():
    state = InitialState((0, 0, 10), body_rates=(3.0, 0.0, 0.0))
    plant = make_plant([state])
    m, d = plant.scene.model, plant.scene.data
    plant.step()
    stale = angles_from_xmat(d.xmat[plant.scene.body_ids[0]])
    s = plant.read()
    mujoco.mj_kinematics(m, d)
    fresh = angles_from_xmat(d.xmat[plant.scene.body_ids[0]])
    np.testing.assert_allclose(s.euler[0], fresh, atol=1e-12)
    assert abs(stale[0] - fresh[0]) > 1e-3  # xmat after mj_step is one step old


# --- truth model ---------------------------------------------------------------------------------


def test_truth_wrenches_match_the_formulas():
    truth = {
        "linear_drag": 0.05,
        "angular_drag": 0.02,
        "force": (
            {"amplitude": (0.1, 0.2, 0.3)},
            {"amplitude": (0.05, 0.0, -0.1), "frequency": (3.0, 2.0, 0.5), "phase": (0.1, 0, 1)},
        ),
        "torque": (
            {"amplitude": (0.1, -0.1, 0.2), "frequency": (1.0, 2.0, 3.0), "phase": (0.0, 0.5, 1.0)},
        ),
    }
    states = [
        InitialState(
            (0, 0, 5),
            velocity=(1.0, -0.5, 0.2),
            attitude=(0.3, -0.2, 1.0),
            body_rates=(0.4, 0.3, -0.6),
        ),
        InitialState((2, 0, 5), velocity=(0.0, 0.3, -1.0), attitude=(-0.1, 0.4, -2.0)),
    ]
    plant = make_plant(states, truth=truth)
    m, d = plant.scene.model, plant.scene.data
    scene = plant.scene
    hover = np.full((2, 4), G / 4)
    for k in range(5):
        for _ in range(97):
            plant.apply_truth(plant.time)
            plant.set_thrusts(hover)
            plant.step()
        t = plant.time
        plant.apply_truth(t)
        v = d.qvel.reshape(2, 6)[:, :3]
        omega = d.qvel.reshape(2, 6)[:, 3:]
        mujoco.mj_kinematics(m, d)
        r = d.xmat[scene.body_ids].reshape(2, 3, 3)
        euler = np.array([angles_from_xmat(x) for x in d.xmat[scene.body_ids]])
        phi, th = euler[:, 0], euler[:, 1]
        p, q, w = omega.T
        xi_dot = np.stack(
            [
                p + (q * np.sin(phi) + w * np.cos(phi)) * np.tan(th),
                q * np.cos(phi) - w * np.sin(phi),
                (q * np.sin(phi) + w * np.cos(phi)) / np.cos(th),
            ],
            axis=1,
        )
        d_f = np.array([0.1, 0.2, 0.3]) * np.sin(t) + np.array([0.05, 0.0, -0.1]) * np.sin(
            np.array([3.0, 2.0, 0.5]) * t + np.array([0.1, 0, 1])
        )
        d_t = np.array([0.1, -0.1, 0.2]) * np.sin(np.array([1.0, 2.0, 3.0]) * t + [0.0, 0.5, 1.0])
        force = -1.0 * 0.05 * v + d_f
        torque = -np.array([1.25, 1.25, 2.5]) * 0.02 * xi_dot + d_t
        np.testing.assert_allclose(plant.force_world, force, atol=1e-12, err_msg=f"sample {k}")
        np.testing.assert_allclose(plant.torque_body, torque, atol=1e-12, err_msg=f"sample {k}")
        xfrc = d.xfrc_applied[scene.body_ids]
        np.testing.assert_allclose(xfrc[:, :3], force, atol=1e-12)
        np.testing.assert_allclose(xfrc[:, 3:], np.einsum("nij,nj->ni", r, torque), atol=1e-12)
    # And MuJoCo applies them: linear acceleration = (thrust + force) / m + g.
    plant.set_thrusts(hover)
    mujoco.mj_forward(m, d)
    r = d.xmat[scene.body_ids].reshape(2, 3, 3)
    expected = (r[:, :, 2] * G + plant.force_world) / 1.0 + [0, 0, -G]
    np.testing.assert_allclose(d.qacc.reshape(2, 6)[:, :3], expected, atol=1e-9)


def test_default_truth_is_the_papers():
    from ppfc_mj.scenario.schema import TruthConfig

    truth = TruthConfig().model_dump()
    assert (truth["linear_drag"], truth["angular_drag"]) == (0.01, 0.012)
    paper = {"amplitude": (0.1, 0.1, 0.1), "frequency": (1, 1, 1), "phase": (0, 0, 0)}
    assert truth["force"] == (paper,) and truth["torque"] == (paper,)
    effects = build_effects(truth, np.array([2.0]), np.array([[1.25, 1.25, 2.5]]))
    combined = Truth(effects, 1)
    np.testing.assert_allclose(combined.damping_force, [[-0.02] * 3])  # -m c_f
    np.testing.assert_allclose(combined.damping_torque, [[-0.015, -0.015, -0.03]])  # -I c_t
    t = np.array([0.0, 0.5, 2.0])
    np.testing.assert_allclose(combined.exogenous(t)[:, 0], 0.1 * np.sin(t)[:, None] * np.ones(6))


# --- contacts --------------------------------------------------------------------------------


def test_two_drones_flown_into_each_other_register_a_contact():
    states = [
        InitialState((-0.3, 0.0, 2.0), velocity=(1.5, 0.0, 0.0)),
        InitialState((0.3, 0.0, 2.0), velocity=(-1.5, 0.0, 0.0)),
        InitialState((0.0, 3.0, 2.0)),
    ]
    plant = make_plant(states)
    hover = np.full((3, 4), G / 4)
    assert plant.drone_contacts().shape == (0, 2)
    first = None
    seen = set()
    for k in range(300):
        plant.set_thrusts(hover)
        plant.step()
        pairs = plant.drone_contacts()
        assert pairs.dtype.kind == "i" and pairs.shape[1] == 2
        seen |= {tuple(p) for p in pairs.tolist()}
        if first is None and len(pairs):
            first = k
    assert seen == {(0, 1)}
    # Hulls of radius 0.125 m meet at 0.25 m: 0.35 m gap closing at 3 m/s.
    assert first * 0.001 == pytest.approx(0.35 / 3.0, abs=0.003)


# --- realistic rotors ----------------------------------------------------------------------------


def test_realistic_ctrlrange_is_enforced():
    plant = make_plant([InitialState((0, 0, 100))], platform=REALISTIC_PLATFORM)
    for command, expected in ((10.0, 6.0), (-3.0, 0.0)):
        for _ in range(400):  # > 13 motor time constants
            plant.set_thrusts(np.full((1, 4), command))
            plant.step()
        np.testing.assert_allclose(plant.rotor_thrusts(), expected, atol=1e-5)


def test_motor_lag_reaches_63_percent_at_tau():
    plant = make_plant([InitialState((0, 0, 100))], platform=REALISTIC_PLATFORM)
    tau = REALISTIC_PLATFORM.motor_time_constant
    hover = REALISTIC_PLATFORM.mass * 9.8 / 4
    # Lagged motors start spinning at hover thrust; the measured thrust reports that state.
    assert np.allclose(plant.measured_thrusts(), hover)
    command = 4.0
    times, forces = [], []
    for _ in range(100):
        plant.set_thrusts(np.full((1, 4), command))
        plant.step()
        times.append(plant.time)
        forces.append(plant.rotor_thrusts()[0, 0])
    forces = np.array(forces)
    target = hover + (1 - np.exp(-1)) * (command - hover)
    crossing = times[int(np.argmax(forces >= target - 1e-9))]
    assert crossing == pytest.approx(tau, rel=0.02)
    at_tau = forces[int(round(tau / 0.001)) - 1]
    assert at_tau == pytest.approx(target, rel=0.02)
    assert np.all(np.diff(forces) > 0) and forces[-1] < command


def test_set_thrusts_rejects_bad_input():
    plant = make_plant([InitialState((0, 0, 1)), InitialState((1, 0, 1))])
    with pytest.raises(ValueError, match="shape"):
        plant.set_thrusts(np.zeros((1, 4)))
    bad = np.zeros((2, 4))
    bad[1, 2] = np.nan
    with pytest.raises(ValueError, match=r"drones \[1\]"):
        plant.set_thrusts(bad)
