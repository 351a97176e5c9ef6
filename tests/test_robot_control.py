"""The drawing controller in C MuJoCo physics: each command moves the ink as closed-form geometry says,
the contact force stays bounded (and equals the pen spring's, a closed form), PEN_UP lifts and wipes,
the workspace edges hold, a scripted square closes; the command mapping and its JSON loader; the
control law's JAX path agrees with its NumPy path."""

from __future__ import annotations

import dataclasses
import functools
import json

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from humar_jax.errors import ConfigError, InputFileError
from humar_jax.robot import commands as C
from humar_jax.robot import control, ink, scene
from humar_jax.synth.actions import LABEL_NAMES

SEG_S = 2.0  # each side of the square
DOWN_S = 1.0  # PEN_DOWN before drawing
FORCE_BOUND_N = 10.0  # the stated bound on the pen-board normal force
CONTACT_WITHIN_S = 0.6  # PEN_DOWN touches the board within this (hover 20 mm at 50 mm/s: 0.4 s + lag)
SQUARE = [("PEN_DOWN", DOWN_S), ("RIGHT", SEG_S), ("FORWARD", SEG_S), ("LEFT", SEG_S), ("BACKWARD", SEG_S),
          ("PAUSE", 0.6), ("PEN_UP", 0.8)]


@pytest.fixture(scope="module")
def model():
    return scene.load_model()


@pytest.fixture(scope="module")
def square(model):
    seq = C.scripted_commands(SQUARE, model.opt.timestep)
    return control.simulate(model, seq)


def _at(r, t_s):
    return int(np.searchsorted(r.t_s, t_s - 1e-9))


def _segment_bounds(name):
    t = 0.0
    for cmd, dur in SQUARE:
        if cmd == name:
            return t, t + dur
        t += dur
    raise KeyError(name)


def test_pen_down_touches_within_time_and_stays(square):
    k = int(np.argmax(square.in_contact))
    assert square.in_contact.any() and square.t_s[k] < CONTACT_WITHIN_S, f"first contact at {square.t_s[k]:.3f} s"
    t_up = _segment_bounds("PEN_UP")[0]
    drawing = (square.t_s > CONTACT_WITHIN_S) & (square.t_s < t_up)
    assert square.in_contact[drawing].all(), f"lost contact on {(~square.in_contact[drawing]).sum()} steps"


def test_contact_force_bounded_and_equal_to_spring(model, square):
    cfg = scene.default_config()
    weight_n = float(model.body("pen").mass[0]) * -float(model.opt.gravity[2])  # the board's normal is +z
    assert square.force_n.max() < FORCE_BOUND_N
    # at rest (end of the PAUSE) the pen is in equilibrium: contact = spring + weight (closed form)
    t0, t1 = _segment_bounds("PAUSE")
    rest = (square.t_s > t1 - 0.2) & (square.t_s < t1)
    spring = cfg.pen_preload_n + cfg.pen_spring_n_m * square.pen_in_m[rest] + weight_n
    np.testing.assert_allclose(square.force_n[rest], spring, atol=0.05)
    assert 1.5 < square.force_n[rest].mean() < 5.0


@pytest.mark.parametrize("name, axis, sign", [("RIGHT", 0, 1), ("FORWARD", 1, 1), ("LEFT", 0, -1), ("BACKWARD", 1, -1)])
def test_each_command_moves_the_ink(square, name, axis, sign):
    speed = control.default_config().speed_m_s
    t0, t1 = _segment_bounds(name)
    p = square.p_board_tip_m
    d = p[_at(square, t1)] - p[_at(square, t0)]
    assert sign * d[axis] == pytest.approx(speed * SEG_S, abs=3e-3), f"{name}: moved {d[:2]} m"
    assert abs(d[1 - axis]) < 1.5e-3, f"{name}: drifted {d[1 - axis]:.4f} m across"
    # steady speed over the segment's second half, by a straight-line fit to the ink
    sel = (square.t_s > t0 + SEG_S / 2) & (square.t_s < t1)
    v = np.polyfit(square.t_s[sel], p[sel, axis], 1)[0]
    assert sign * v == pytest.approx(speed, rel=0.02)


def test_square_closes(square):
    t_up = _segment_bounds("PEN_UP")[0]
    before = square.t_s < t_up
    strokes = ink.ink_strokes(square.p_board_tip_m[before], square.in_contact[before])
    assert len(strokes) == 1  # one unbroken line
    s = strokes[0]
    corner = s[0]
    gap = np.linalg.norm(s[-1] - corner)
    assert gap < 1e-3, f"the square does not close: {gap * 1e3:.2f} mm"
    side = control.default_config().speed_m_s * SEG_S
    np.testing.assert_allclose(s.max(0) - s.min(0), [side, side], atol=3e-3)


def test_pen_up_lifts_and_wipes(square):
    cfg = control.default_config()
    t_up = _segment_bounds("PEN_UP")[0]
    k = _at(square, t_up)
    assert square.wiped[k] and square.mode[k] == C.State.INIT
    assert not square.in_contact[k + int(0.2 / 0.002):].any()  # off the board within 0.2 s
    assert square.p_board_tip_m[-1, 2] > cfg.hover_height_m - 5e-3
    assert square.strokes == []  # the board was wiped


@pytest.mark.parametrize("command, axis, sign", [("RIGHT", 0, 1), ("BACKWARD", 1, -1)])
def test_workspace_edge_stops_the_pen(model, command, axis, sign):
    cfg = control.default_config()
    edge = cfg.workspace_board_m[1] if sign > 0 else cfg.workspace_board_m[2]
    start = np.zeros(2)
    start[axis] = edge - sign * 0.03  # 30 mm from the edge, 1.4 s at 50 mm/s would go 70 mm
    seq = C.scripted_commands([("PEN_DOWN", 0.8), (command, 1.4)], model.opt.timestep)
    r = control.simulate(model, seq, p_start_board_m=tuple(start))
    x = sign * r.p_board_tip_m[:, axis]
    assert x.max() < sign * edge + 1.5e-3
    assert x[-1] == pytest.approx(sign * edge, abs=2e-3)
    assert r.in_contact[-1] and r.mode[-1] == C.State[command]  # still in that state, held at the edge


def test_motion_ignored_with_pen_up(model):
    seq = C.scripted_commands([("RIGHT", 0.4), ("PAUSE", 0.2)], model.opt.timestep)
    r = control.simulate(model, seq)
    assert (r.mode == C.State.INIT).all() and not r.in_contact.any()
    assert np.abs(r.p_board_tip_m[:, :2] - r.p_board_tip_m[0, :2]).max() < 1e-3


def test_transition_table():
    T = C.transition_table()
    S, K = C.State, C.Command
    for s in S:
        assert T[s, K.NONE] == s and T[s, K.PEN_UP] == S.INIT and T[s, K.PEN_DOWN] == S.PEN_DOWN
        for k, target in [(K.RIGHT, S.RIGHT), (K.LEFT, S.LEFT), (K.FORWARD, S.FORWARD), (K.BACKWARD, S.BACKWARD),
                          (K.PAUSE, S.PAUSE)]:
            assert T[s, k] == (S.INIT if s == S.INIT else target)


def test_paper_mapping_uses_project_labels():
    cmap = C.default_command_map()
    assert set(C.PAPER_MAPPING) <= set(LABEL_NAMES)
    assert cmap.command_for("come sign two arms") == C.Command.FORWARD
    assert cmap.command_for("left arm picking") == C.Command.RIGHT
    assert cmap.command_for("walking") == C.Command.PEN_UP
    assert cmap.command_for("idle") == C.Command.NONE
    assert cmap.command_for(LABEL_NAMES.index("stop sign") + 1) == C.Command.PAUSE  # 1-based label id
    np.testing.assert_array_equal(cmap.commands(["sitting down", None, -1, "two arms picking"]),
                                  [C.Command.PEN_DOWN, 0, 0, C.Command.BACKWARD])


def test_label_stream_to_steps():
    cmap = C.default_command_map()
    frames = cmap.commands(["standing", "sitting down", "sitting down", "left arm picking"])  # 10 Hz
    steps = C.per_step(frames, 10.0, 0.002)
    assert steps.shape == (200,)
    np.testing.assert_array_equal(steps[[0, 49, 50, 149, 150, 199]], [0, 0, 1, 1, 3, 3])


def test_command_map_from_json(tmp_path):
    p = tmp_path / "map.json"
    p.write_text(json.dumps({"mapping": {"two thumbs up": "pen_down", "walking": "PEN_UP"}}))
    cmap = C.load_command_map(p)
    assert cmap.as_dict() == {"two thumbs up": "PEN_DOWN", "walking": "PEN_UP"}
    assert cmap.command_for("sitting down") == C.Command.NONE
    p.write_text(json.dumps({"waving": "PEN_UP"}))
    with pytest.raises(ConfigError, match="unknown action label"):
        C.load_command_map(p)
    p.write_text(json.dumps({"walking": "JUMP"}))
    with pytest.raises(ConfigError, match="unknown command"):
        C.load_command_map(p)
    p.write_text("{not json")
    with pytest.raises(InputFileError, match="not valid JSON"):
        C.load_command_map(p)
    with pytest.raises(InputFileError, match="not found"):
        C.load_command_map(tmp_path / "missing.json")


def test_bad_inputs(model):
    with pytest.raises(ConfigError):
        control.simulate(model, np.array([1.5, 2.0]))
    with pytest.raises(ConfigError):
        control.simulate(model, np.array([9], np.int32))
    with pytest.raises(ConfigError, match="exceeds the board"):
        control.simulate(model, np.ones(3, np.int32), cfg=dataclasses.replace(
            control.default_config(), workspace_board_m=(-0.4, 0.4, -0.1, 0.1)))
    with pytest.raises(ConfigError, match="cannot reach"):
        control.start_posture(model, scene.default_config(), control.default_config(), p_start_board_m=(0.0, 2.0))
    with pytest.raises(ConfigError):
        C.scripted_commands([("RIGHT", -1.0)], 0.002)


def test_controller_step_jax_matches_numpy(model):
    """The same control law under jit with jax.numpy (float32) as with NumPy (float64)."""
    scfg, cfg = scene.default_config(), control.default_config()
    q0 = control.start_posture(model, scfg, cfg)
    consts = control.make_constants(model, scfg, cfg, q0)
    d = mujoco.MjData(model)
    rng = np.random.default_rng(1)
    step = jax.jit(functools.partial(control.controller_step, xp=jnp))
    for k in range(3):
        d.qpos[:7] = q0 + rng.normal(0, 0.05, 7)
        d.qvel[:7] = rng.normal(0, 0.2, 7)
        mujoco.mj_forward(model, d)
        obs = control.observe(model, d, model.site(scene.MOUNT_SITE).id)
        st = control.initial_state(consts, obs)
        st = dataclasses.replace(st, mode=np.int32(C.State.PAUSE), p_ref_board_m=st.p_ref_board_m + 0.005)
        cmd = [C.Command.RIGHT, C.Command.PEN_UP, C.Command.NONE][k]
        u_np, s_np = control.controller_step(consts, st, int(cmd), obs)
        u_j, s_j = step(consts, st, jnp.int32(cmd), control.Observation(*map(jnp.asarray, obs)))
        np.testing.assert_allclose(np.asarray(u_j), u_np, atol=1e-3 * (1 + np.abs(u_np).max()))
        assert int(s_j.mode) == int(s_np.mode) and bool(s_j.wiped) == bool(s_np.wiped)
        np.testing.assert_allclose(np.asarray(s_j.p_ref_board_m), s_np.p_ref_board_m, atol=1e-6)


def test_vertical_board_directions():
    """A board standing up, facing the robot: right = -y_world, forward = up (+z_world), normal = -x_world
    (the frame by construction); RIGHT then FORWARD move the pen tip that way in the world."""
    scfg = dataclasses.replace(scene.default_config(), p_world_board_m=(0.75, 0.0, 0.55),
                               quat_world_board=(0.5, 0.5, -0.5, -0.5))
    np.testing.assert_allclose(scene.R_world_board(scfg), np.column_stack([[0, -1, 0], [0, 0, 1], [-1, 0, 0]]),
                               atol=1e-12)
    m = scene.load_model(scfg)
    seq = C.scripted_commands([("PEN_DOWN", 0.8), ("RIGHT", 1.0), ("FORWARD", 1.0)], m.opt.timestep)
    r = control.simulate(m, seq, scfg)
    p = r.p_world_tip_m
    speed = control.default_config().speed_m_s
    a, b, c = (_at(r, t) for t in (0.8, 1.8, 2.79))
    np.testing.assert_allclose(p[b] - p[a], [0, -speed, 0], atol=2e-3)
    np.testing.assert_allclose(p[c] - p[b], [0, 0, speed * 0.99], atol=2e-3)
    assert r.in_contact[a:].all() and r.force_n.max() < FORCE_BOUND_N
