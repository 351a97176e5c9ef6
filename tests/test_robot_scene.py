"""The packaged iiwa 14 + pen + board scene against Menagerie's own MJCF (C MuJoCo on both), the
scene config, the pen/board contact and the ink strokes."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest
from conftest import require

from humar_jax.errors import ConfigError, InputFileError
from humar_jax.paths import shared_data_dir
from humar_jax.robot import control, ink, scene

N_CONFIGS = 64


@pytest.fixture(scope="module")
def ours() -> mujoco.MjModel:
    return scene.load_model()


@pytest.fixture(scope="module")
def menagerie() -> mujoco.MjModel:
    return scene.load_menagerie_model(require(scene.menagerie_scene_path(shared_data_dir())))


def _random_q(model: mujoco.MjModel, n: int, seed: int = 0) -> np.ndarray:
    lo, hi = model.jnt_range[:7, 0], model.jnt_range[:7, 1]
    rng = np.random.default_rng(seed)
    q = rng.uniform(lo, hi, size=(n, 7))
    q[0], q[1] = lo, hi  # the range ends too
    return q


def _rot_angle(Ra: np.ndarray, Rb: np.ndarray) -> float:
    """The angle (rad) of the rotation between two (3, 3) rotation matrices, accurate near zero."""
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, (Ra.T @ Rb).ravel())
    return float(2 * np.arctan2(np.linalg.norm(quat[1:]), abs(quat[0])))


def test_forward_kinematics_match_menagerie(ours, menagerie):
    da, db = mujoco.MjData(ours), mujoco.MjData(menagerie)
    worst_p, worst_r = 0.0, 0.0
    for q in _random_q(menagerie, N_CONFIGS):
        da.qpos[:] = 0.0
        da.qpos[:7] = q
        db.qpos[:] = q
        mujoco.mj_kinematics(ours, da)
        mujoco.mj_kinematics(menagerie, db)
        poses = [(da.xpos[ours.body(b).id], da.xmat[ours.body(b).id], db.xpos[menagerie.body(b).id],
                  db.xmat[menagerie.body(b).id]) for b in scene.LINK_BODIES]
        sa, sb = ours.site(scene.FLANGE_SITE).id, menagerie.site(scene.FLANGE_SITE).id
        poses.append((da.site_xpos[sa], da.site_xmat[sa], db.site_xpos[sb], db.site_xmat[sb]))
        for pa, Ra, pb, Rb in poses:
            worst_p = max(worst_p, float(np.abs(pa - pb).max()))
            worst_r = max(worst_r, abs(_rot_angle(Ra.reshape(3, 3), Rb.reshape(3, 3))))
    assert worst_p < 1e-6, f"link/flange position differs from Menagerie by {worst_p:.3g} m"
    assert worst_r < 1e-6, f"link/flange orientation differs from Menagerie by {worst_r:.3g} rad"


def test_joints_inertias_and_torque_limits_match_menagerie(ours, menagerie):
    for j in scene.JOINTS:
        a, b = ours.joint(j), menagerie.joint(j)
        np.testing.assert_allclose(a.axis, b.axis, atol=1e-12)
        np.testing.assert_allclose(a.pos, b.pos, atol=1e-12)
        np.testing.assert_allclose(a.range, b.range, atol=1e-12)
        assert bool(ours.jnt_limited[a.id]) and bool(menagerie.jnt_limited[b.id])
    for name in scene.LINK_BODIES[:-1]:  # "attachment" carries our pen holder (Menagerie's is massless)
        a, b = ours.body(name), menagerie.body(name)
        assert a.mass[0] == pytest.approx(b.mass[0], abs=1e-12), name
        np.testing.assert_allclose(a.ipos, b.ipos, atol=1e-12)

        def tensor(body):
            R = np.zeros(9)
            mujoco.mju_quat2Mat(R, body.iquat)
            R = R.reshape(3, 3)
            return R @ np.diag(body.inertia) @ R.T

        np.testing.assert_allclose(tensor(a), tensor(b), atol=1e-12, err_msg=name)
    for j in scene.JOINTS:
        np.testing.assert_allclose(ours.actuator(j).ctrlrange, menagerie.actuator(j).ctrlrange)


def test_packaged_model_needs_no_data(monkeypatch, tmp_path):
    monkeypatch.setenv("HUMAR_SHARED_DATA", str(tmp_path / "nowhere"))
    m = scene.load_model()
    assert m.nmesh == 0 and not np.any(m.geom_type == mujoco.mjtGeom.mjGEOM_MESH)
    assert m.nu == 7 and m.nv == 8  # 7 torque motors + the pen's passive slide
    with pytest.raises(InputFileError, match="kuka_iiwa_14"):
        scene.load_menagerie_model()


def test_only_pen_tip_and_board_collide(ours):
    collide = [ours.geom(g).name for g in range(ours.ngeom) if ours.geom_contype[g] or ours.geom_conaffinity[g]]
    assert sorted(collide) == sorted([scene.TIP_GEOM, scene.BOARD_GEOM])


def test_scene_config_moves_board_and_pen():
    cfg = dataclasses.replace(scene.default_config(), p_world_board_m=(0.5, 0.1, 0.3),
                              size_board_m=(0.4, 0.3), pen_length_m=0.15, quat_world_board=(1.0, 0.0, 0.0, 0.0))
    m = scene.load_model(cfg)
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    g = m.geom(scene.BOARD_GEOM).id
    np.testing.assert_allclose(m.geom_size[g], [0.2, 0.15, cfg.thickness_board_m / 2])
    top = d.geom_xpos[g] + d.geom_xmat[g].reshape(3, 3)[:, 2] * m.geom_size[g, 2]
    np.testing.assert_allclose(top, cfg.p_world_board_m, atol=1e-12)  # the board frame is on the surface
    f, t = m.site(scene.FLANGE_SITE).id, m.site(scene.TIP_SITE).id
    Rf = d.site_xmat[f].reshape(3, 3)
    np.testing.assert_allclose(d.site_xpos[t], d.site_xpos[f] + 0.15 * Rf[:, 2], atol=1e-12)
    np.testing.assert_allclose(scene.board_from_world(np.array([0.5, 0.1, 0.31]), cfg), [0, 0, 0.01], atol=1e-12)


def test_default_board_frame():
    R = scene.R_world_board(scene.default_config())
    np.testing.assert_allclose(R, [[0, 1, 0], [-1, 0, 0], [0, 0, 1]], atol=1e-12)  # x=-y_w, y=+x_w, z=up


@pytest.mark.parametrize("kw", [dict(quat_world_board=(1.0, 0.0, 0.0, 0.1)), dict(pen_length_m=120.0),
                                dict(size_board_m=(600, 500)), dict(tip_radius_m=0.02)])
def test_bad_scene_config(kw):
    with pytest.raises(ConfigError):
        dataclasses.replace(scene.default_config(), **kw)


@pytest.mark.parametrize("h_m, touching", [(-0.001, True), (0.003, False)])
def test_pen_board_contact_matches_geometry(ours, h_m, touching):
    """The tip sphere's pole is the tip site: it touches the board exactly when the site is below the
    surface (closed form), and the contact pushes the pen away from the board (positive normal force)."""
    cfg = scene.default_config()
    R = scene.R_world_board(cfg)
    target = np.asarray(cfg.p_world_board_m) + R @ np.array([0.03, -0.02, h_m])
    q = control.solve_tip_ik(ours, target, -R[:, 2], np.asarray(control.default_config().q_seed_rad))
    d = mujoco.MjData(ours)
    d.qpos[:7] = q
    mujoco.mj_forward(ours, d)
    ids = scene.scene_ids(ours)
    in_contact, force = scene.pen_board_contact(ours, d, ids)
    assert in_contact == touching
    assert (force > 0) == touching
    h = scene.board_from_world(d.site_xpos[ids["tip_site"]], cfg)[2]
    assert h == pytest.approx(h_m, abs=1e-6)


def test_ink_strokes_runs_and_wipe():
    T = 12
    p = np.c_[np.arange(T) * 0.01, np.zeros(T), np.zeros(T)]
    contact = np.array([0, 1, 1, 1, 0, 0, 1, 1, 0, 1, 1, 1], bool)
    strokes = ink.ink_strokes(p, contact)
    assert [len(s) for s in strokes] == [3, 2, 3]
    np.testing.assert_allclose(strokes[1], [[0.06, 0], [0.07, 0]])
    wiped = np.zeros(T, bool)
    wiped[7] = True  # the wipe removes what was drawn before sample 7
    assert [len(s) for s in ink.ink_strokes(p, contact, wiped)] == [1, 3]
    assert [len(s) for s in ink.ink_strokes(p, contact, min_points=3)] == [3, 3]
    assert ink.ink_strokes(p, np.zeros(T, bool)) == []
    np.testing.assert_array_equal(ink.contact_from_height([0.001, 0.0005, -0.002]), [False, True, True])
    with pytest.raises(ConfigError):
        ink.ink_strokes(p[:, :1], contact)
    with pytest.raises(ConfigError):
        ink.ink_strokes(p, contact[:-1])
