"""The shipped MJCF files, in the Menagerie manner: load alone, sane numbers, no warnings."""

from __future__ import annotations

import os

import mujoco
import numpy as np
import pytest

from ppfc_mj._resources import models_dir
from ppfc_mj.control.mixer import Mixer
from ppfc_mj.world.platform import PAPER_PLATFORM, REALISTIC_PLATFORM
from ppfc_mj.world.scene import build_scene
from ppfc_mj.world.state import InitialState

QUADROTOR = models_dir() / "quadrotor.xml"
ARENA = models_dir() / "arena.xml"


def load(path) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(path))


def assert_no_warnings(data: mujoco.MjData) -> None:
    counts = {mujoco.mjtWarning(i).name: int(w.number) for i, w in enumerate(data.warning)}
    assert not any(counts.values()), {k: v for k, v in counts.items() if v}


def step_with_noise(model: mujoco.MjModel, data: mujoco.MjData, seed: int, steps: int = 500):
    rng = np.random.default_rng(seed)
    base = data.ctrl.copy()
    for _ in range(steps):
        data.ctrl[:] = base + 0.1 * rng.standard_normal(model.nu)
        mujoco.mj_step(model, data)


def test_quadrotor_matches_table_1():
    m = load(QUADROTOR)
    assert m.opt.timestep == 0.001
    np.testing.assert_array_equal(m.opt.gravity, [0, 0, -9.8])
    base = m.body("base").id
    assert m.body_mass[base] == 1.0
    np.testing.assert_array_equal(m.body_inertia[base], [1.25, 1.25, 2.5])
    np.testing.assert_array_equal(m.body_ipos[base], 0.0)
    assert m.njnt == 1 and m.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    assert m.joint(0).name == "root"
    assert m.site("imu").id >= 0 and np.all(m.site("imu").pos == 0)


def test_rotors_on_an_x_with_alternating_spin():
    m = load(QUADROTOR)
    a = 0.1
    for k in range(4):
        ang = np.deg2rad(45 + 90 * k)
        np.testing.assert_allclose(
            m.site(f"rotor{k}").pos, [a * np.cos(ang), a * np.sin(ang), 0], atol=1e-7
        )
        act = m.actuator(f"thrust{k}")
        assert act.trntype == mujoco.mjtTrn.mjTRN_SITE
        assert m.site(act.trnid[0]).name == f"rotor{k}"
        np.testing.assert_allclose(act.gear, [0, 0, 1, 0, 0, 0.01 * (-1) ** k])
        assert not act.ctrllimited
    xy = m.site_pos[[m.site(f"rotor{k}").id for k in range(4)], :2]
    mixer = Mixer(xy[None], m.actuator_gear[None, :, 5], np.array([-np.inf]), np.array([np.inf]))
    assert np.linalg.matrix_rank(mixer.allocation[0]) == 4


def test_geom_classes_visual_massless_collision_cylinder():
    m = load(QUADROTOR)
    hull = m.geom("hull")
    assert hull.type == mujoco.mjtGeom.mjGEOM_CYLINDER
    np.testing.assert_allclose(hull.size[:2], [0.125, 0.02])
    assert hull.group == 3 and hull.contype and hull.conaffinity
    visual = [g for g in range(m.ngeom) if m.geom_group[g] == 2]
    assert len(visual) == 9  # hub, four arms, four rotor discs
    assert np.all(m.geom_contype[visual] == 0) and np.all(m.geom_conaffinity[visual] == 0)


def test_hover_keyframe_sums_to_weight():
    m = load(QUADROTOR)
    key = m.key("hover")
    weight = m.body_mass.sum() * -m.opt.gravity[2]
    assert key.ctrl.sum() == pytest.approx(weight, rel=1e-12)
    np.testing.assert_allclose(key.ctrl, weight / 4)


def test_hover_keyframe_hovers():
    m = load(QUADROTOR)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("hover").id)
    for _ in range(500):
        mujoco.mj_step(m, d)
    np.testing.assert_allclose(d.qpos[:3], 0.0, atol=1e-9)


def test_arena():
    m = load(ARENA)
    assert m.geom("floor").type == mujoco.mjtGeom.mjGEOM_PLANE
    assert m.camera("formation").mode == mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM
    assert m.vis.quality.shadowsize == 0 and m.vis.quality.offsamples == 0
    assert m.opt.timestep == 0.001
    np.testing.assert_array_equal(m.opt.gravity, [0, 0, -9.8])
    assert m.nlight >= 1


@pytest.mark.parametrize("path", [QUADROTOR, ARENA], ids=["quadrotor", "arena"])
def test_model_steps_without_warnings(path):
    m = load(path)
    d = mujoco.MjData(m)
    if m.nkey:
        mujoco.mj_resetDataKeyframe(m, d, 0)
    step_with_noise(m, d, seed=0)
    assert_no_warnings(d)


def test_composed_scene_steps_without_warnings():
    platforms = [PAPER_PLATFORM, REALISTIC_PLATFORM] * 2
    initial = [InitialState((0.5 * i, 0, 0.3), attitude=(0.1 * i, 0, 0)) for i in range(4)]
    scene = build_scene(platforms, initial, floor_collisions=True)
    scene.data.ctrl[:] = 2.45
    step_with_noise(scene.model, scene.data, seed=1)
    assert_no_warnings(scene.data)


def test_warning_check_can_fail(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo logs the warning to ./MUJOCO_LOG.TXT
    m = load(QUADROTOR)
    d = mujoco.MjData(m)
    d.ctrl[0] = np.nan
    mujoco.mj_step(m, d)
    with pytest.raises(AssertionError):
        assert_no_warnings(d)


def test_dm_control_parses_the_shipped_files():
    os.environ.setdefault("MUJOCO_GL", "egl")
    from dm_control import mjcf

    for path in (QUADROTOR, ARENA):
        model = mjcf.from_path(str(path))
        physics = mjcf.Physics.from_mjcf_model(model)
        assert physics.model.nbody == load(path).nbody
