"""Batched drawing trials: the MJX and C MuJoCo backends agree on the same rollouts (state after N
steps, ink trace); the C backend reproduces control.simulate (the float64 NumPy loop); the label
streams inject the confusion matrix they are given; the command and square metrics on hand-built
command streams; the noise-free square closes."""

from __future__ import annotations

import numpy as np
import pytest

from humar_jax.errors import ConfigError
from humar_jax.robot import commands as C
from humar_jax.robot import control, decoders, rollouts, scene, trials

pytest.importorskip("mujoco.mjx")  # the mujoco-mjx package (conftest sets the CPU XLA flag)

K = C.Command
#: The stated agreement of the two backends (float32 MJX vs float64 C MuJoCo), 600 steps.
TIP_TOL_M = 1e-4
QPOS_TOL_RAD = 1e-4


@pytest.fixture(scope="module")
def model():
    return scene.load_model()


def _worlds(F=12):
    c = np.zeros((3, F), np.int32)
    c[:, 0] = K.PEN_DOWN  # touch-down takes ~0.4 s (20 mm at 50 mm/s)
    c[0, 6], c[1, 6], c[1, 9], c[2, 6], c[2, 8] = K.RIGHT, K.FORWARD, K.PAUSE, K.BACKWARD, K.PEN_UP
    return c


@pytest.fixture(scope="module")
def both(model):
    c = _worlds()
    return c, {be: rollouts.rollout(c, be, model=model, steps=600) for be in rollouts.BACKENDS}


def test_backends_agree(both):
    _, r = both
    a, b = r["c"], r["mjx"]
    assert a.p_board_tip_m.shape == b.p_board_tip_m.shape == (3, 120, 3)
    assert np.abs(a.p_board_tip_m - b.p_board_tip_m).max() < TIP_TOL_M
    assert np.abs(a.qpos - b.qpos).max() < QPOS_TOL_RAD
    np.testing.assert_array_equal(a.mode, b.mode)
    np.testing.assert_array_equal(a.wiped, b.wiped)
    np.testing.assert_array_equal(a.in_contact, b.in_contact)
    assert a.in_contact[:2, -1].all() and not a.in_contact[2, -1]  # drawing / lifted after PEN_UP
    for w in range(2):
        sa, sb = a.strokes(w), b.strokes(w)
        assert len(sa) == len(sb) == 1
        np.testing.assert_allclose(sa[0], sb[0], atol=TIP_TOL_M)
    # PEN_UP wiped world 2's line; what is left is the ~1 mm the pen moves while it lifts (~0.15 s)
    assert all(np.ptp(s, axis=0).max() < 3e-3 for s in b.strokes(2)) and len(a.strokes(2)) == len(b.strokes(2))
    # the commanded motion happened (0.6 s of RIGHT at 50 mm/s, minus the start-up lag)
    d = a.strokes(0)[0][-1] - a.strokes(0)[0][0]
    assert 0.02 < d[0] < 0.031 and abs(d[1]) < 1e-3


def test_c_backend_matches_simulate(model):
    """The batched C loop (float32 controller under jit) against control.simulate (float64 NumPy)."""
    cfg = rollouts.RolloutConfig(record_every_steps=1, p_start_board_m=(0.0, 0.0))
    c = _worlds()[:1]
    r = rollouts.rollout(c, "c", model=model, config=cfg, steps=500)
    per_step = np.zeros(500, np.int32)
    per_step[::50] = c[0, :10]  # each frame's command on its first 2 ms step
    ref = control.simulate(model, per_step, p_start_board_m=(0.0, 0.0))
    assert np.abs(r.p_board_tip_m[0] - ref.p_board_tip_m).max() < 2e-5
    np.testing.assert_array_equal(r.mode[0], ref.mode)


def test_label_streams_inject_the_confusion():
    conf_l = np.eye(7) * 80 + 20 / 6 * (1 - np.eye(7))  # 80 % right, errors spread evenly
    conf_u = np.eye(10) * 90 + 10 / 9 * (1 - np.eye(10))
    true = np.repeat(np.arange(7), 200)
    for burst in (1.0, 4.0):
        noise = trials.RecognitionNoise(tuple(map(tuple, conf_l)), tuple(map(tuple, conf_u)),
                                        mean_error_burst_frames=burst)
        p, lab = trials.synthesize_probs(1, 8, true, noise, "lower")
        p, lab = np.asarray(p), np.asarray(lab)
        assert p.shape == (8, true.size, 7)
        np.testing.assert_allclose(p.sum(-1), 1.0, atol=1e-5)
        np.testing.assert_array_equal(p.argmax(-1), lab)
        wrong = lab != true
        assert wrong.mean() == pytest.approx(0.2, abs=0.03)
        runs = np.diff(np.r_[0, wrong.ravel().astype(int), 0])
        mean_run = wrong.sum() / (runs == 1).sum()
        assert mean_run == pytest.approx(burst / 0.8 if burst > 1 else 1.25, rel=0.2)  # runs of wrong frames
    p2, _ = trials.synthesize_probs(1, 8, true, noise, "lower")
    np.testing.assert_array_equal(np.asarray(p2), p)  # seeded


def test_command_metrics_hand_built():
    proto = (trials.Cue("standing", "idle", 1.0), trials.Cue("sitting down", "idle", 2.0),
             trials.Cue("sitting", "left arm picking", 2.0))
    c = np.zeros((2, 50), np.int32)
    c[0, 13], c[0, 34] = K.PEN_DOWN, K.RIGHT  # 0.3 s and 0.4 s after the onsets (frames 10, 30)
    c[1, 5], c[1, 12], c[1, 40] = K.PEN_UP, K.PEN_DOWN, K.LEFT  # two spurious, RIGHT missed
    m = trials.command_metrics(c, proto)
    np.testing.assert_allclose(m["latency_s"][0], [0.3, 0.4])
    assert m["latency_s"][1, 0] == pytest.approx(0.2) and np.isnan(m["latency_s"][1, 1])
    np.testing.assert_array_equal(m["spurious"], [0, 2])
    assert m["spurious_per_min"][1] == pytest.approx(2 / (5.0 / 60))
    np.testing.assert_array_equal(m["missed"], [0, 1])


def test_noise_free_square_closes(model):
    proto = trials.square_protocol(side_s=2.0, rest_s=0.5, pen_down_s=1.5, stop_s=1.0, pen_up_s=1.0)
    lo, up, _, _ = trials.protocol_frames(proto)
    eye_l, eye_u = np.eye(7, dtype=np.float32), np.eye(10, dtype=np.float32)
    tl, tu = trials.command_tables()
    cfg = decoders.CusumConfig()
    c = np.asarray(trials.decode_commands(cfg, cfg, eye_l[lo] * 0.9 + 0.01, eye_u[up] * 0.9 + 0.01, tl, tu))[None]
    met = trials.command_metrics(c, proto)
    np.testing.assert_allclose(met["latency_s"], 0.2)  # ceil(5 / 2) frames, every cue
    assert met["spurious"][0] == 0
    r = rollouts.rollout(c, "c", model=model, config=rollouts.RolloutConfig(record_every_steps=10))
    sq = rollouts.square_metrics(r, c, side_m=0.05 * 2.0)
    assert sq["closure_m"][0] < 2e-3 and sq["corner_m"][0] < 3e-3
    # FORWARD 0.5 s late, the rest on time: RIGHT 25 mm longer, FORWARD 25 mm shorter: open by 25 sqrt(2) mm
    late = c.copy()
    f = int(np.flatnonzero(c[0] == K.FORWARD)[0])
    late[0, f], late[0, f + 5] = K.NONE, K.FORWARD
    r2 = rollouts.rollout(late, "c", model=model, config=rollouts.RolloutConfig(record_every_steps=10))
    sq2 = rollouts.square_metrics(r2, late, side_m=0.1)
    assert sq2["closure_m"][0] == pytest.approx(0.025 * np.sqrt(2), abs=3e-3)


def test_bad_inputs(model):
    with pytest.raises(ConfigError, match="backend"):
        rollouts.rollout(_worlds(), "gpu", model=model)
    with pytest.raises(ConfigError, match="Command codes"):
        rollouts.rollout(np.full((1, 3), 0.5), "c", model=model)
    with pytest.raises(ConfigError, match="multiple"):
        rollouts.rollout(_worlds(), "c", model=model, steps=7)
    with pytest.raises(ConfigError, match="lower-body"):
        trials.Cue("stop sign", "idle", 1.0)
    with pytest.raises(ConfigError, match="two commands"):
        trials.cue_commands((trials.Cue("walking", "stop sign", 1.0),))
