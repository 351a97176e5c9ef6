"""`humar demo` end to end on a short session (16 s at 10 Hz, GIF at 2 fps): the scripted square
protocol is rendered, the fused pipeline labels it, both decoders drive the simulated robot for the
recognised and the true labels, and every output is written and valid; bad options are refused
before any work. ~15 s with the persistent compile cache (first run ~40 s)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from humar_jax import cli
from humar_jax.io.mot import read_mot
from humar_jax.io.trc import read_trc_world

ARGS = ["--duration-s", "16", "--rate-hz", "10", "--fps", "2", "--no-install", "--no-progress"]


@pytest.fixture(scope="module")
def demo_out(tmp_path_factory, augmenter_weights):
    out = tmp_path_factory.mktemp("demo")
    assert cli.main(["demo", "--out", str(out), *ARGS]) == 0
    return out


def test_demo_writes_valid_files(demo_out):
    import imageio.v2 as imageio
    from PIL import Image

    m = json.loads((demo_out / "demo_metrics.json").read_text())
    n = m["frames"]
    assert n == 160 and m["session"]["duration_s"] == pytest.approx(16.0)
    assert m["calibration_window"][0] == 0 and m["calibration_window"][1] == 15  # 1.5 s of the standing start
    # MuJoCo's offscreen rendering needs an EGL library (Mesa here; an H200 host had none): say so
    assert "error" not in m["robot"]["gif"], f"robot.gif was not rendered: {m['robot']['gif']['error']}"
    frames = list(imageio.get_reader(demo_out / "robot.gif"))
    assert len(frames) == m["robot"]["gif"]["frames"] == 32 and len(frames) > 1  # 16 s at 2 fps
    assert frames[0].shape[:2] == (302, 640)
    assert not np.array_equal(frames[0], frames[-1])  # the robot (or the person) moved
    for name, min_wh in (("timeline.png", (1200, 800)), ("board.png", (1000, 800)), ("stages.png", (1400, 900))):
        with Image.open(demo_out / name) as im:
            im.verify()
        with Image.open(demo_out / name) as im:
            assert im.size[0] >= min_wh[0] and im.size[1] >= min_wh[1], (name, im.size)
    report = (demo_out / "report.md").read_text()
    for heading in ("## Stage errors", "## Recognition", "## Robot", "## Timings"):
        assert heading in report
    trc, p, _ = read_trc_world(demo_out / "keypoints_3d.trc")
    assert p.shape == (n, 26, 3) and trc.rate_hz == 10
    _, p_all, _ = read_trc_world(demo_out / "markers_augmented.trc")
    assert p_all.shape == (n, 26 + 43, 3)
    columns, data, in_degrees = read_mot(demo_out / "angles.mot")
    assert in_degrees and data.shape == (n, 29) and columns[0] == "time"


def test_demo_metrics_tell_the_whole_story(demo_out):
    m = json.loads((demo_out / "demo_metrics.json").read_text())
    assert {"config", "subject", "session", "stages", "recognition", "robot", "timings_s"} <= set(m)
    assert [c["command"] for c in m["session"]["cues"]] == ["NONE", "PEN_DOWN", "RIGHT", "FORWARD", "LEFT", "BACKWARD",
                                                            "PAUSE", "PEN_UP"]
    # stage errors: a 30 cm baseline at ~3 m with a few px of detector noise (measured median 40 mm,
    # 98 % triangulated; whole-chain joint angles 17 deg; bounds = measured + ~25 %)
    s = m["stages"]
    assert s["triangulation"]["valid_fraction"] > 0.9 and 20.0 < s["triangulation"]["median_mm"] < 50.0
    assert s["ik_joint_angle_rmse_deg_mean"] < 21.0
    # recognition is reported per group, honestly: accuracies are fractions, per class present
    r = m["recognition"]
    for g in ("lower", "upper"):
        assert 0.0 <= r["groups"][g]["frame_acc"] <= 1.0 and 0.0 <= r["groups"][g]["voted_acc"] <= 1.0
        assert r["groups"][g]["frames"] == m["frames"]
    assert set(r["groups"]["lower"]["per_class"]) >= {"standing", "sitting down", "sitting"}
    assert set(r["groups"]["upper"]["per_class"]) >= {"left arm picking", "come sign two arms", "right arm picking",
                                                      "two arms picking", "stop sign"}
    # the fused step's own vote equals robot.decoders' vote buffer on the same 10 Hz frames
    assert all(r["fused_vote_equals_decoder_vote"].values())
    runs = m["robot"]["runs"]
    assert set(runs) == {"recognised/vote", "recognised/cusum", "true/vote", "true/cusum"}
    for k, d in runs.items():
        assert {"emitted", "latency_s", "late", "never_sent", "spurious", "square_drawn", "closure_mm"} <= set(d), k
    # a perfect recogniser: every side's command is sent and the square closes. What opens it is the
    # subject's reaction delays (SD 0.12 s per cue), each side lasting speed x their difference
    # (50 mm/s: 0.1 s = 5 mm); the decoders' latency is constant on clean labels and cancels. Measured
    # 5.1 mm closure, 4.5 mm corners for both decoders (seed 0); bounds 12 / 10 mm.
    for dec in ("vote", "cusum"):
        d = runs[f"true/{dec}"]
        assert d["square_drawn"] and d["spurious"] == 0, d
        assert d["closure_mm"] < 12.0 and d["corner_mm"] < 10.0, d
    # the CUSUM's latency on clean labels is lower than the paper's vote buffer (0.6 vs 1.3 s measured)
    assert runs["true/cusum"]["median_latency_s"] < runs["true/vote"]["median_latency_s"]
    # the rendered run (control.simulate) is the batched rollout's world (float64 vs float32 controller)
    assert m["robot"]["gif_vs_rollout_mm"] is not None, f"robot.gif was not rendered: {m['robot']['gif'].get('error')}"
    assert m["robot"]["gif_vs_rollout_mm"] < 0.5


@pytest.mark.parametrize("argv, expect", [
    (["--rate-hz", "25"], "--rate-hz must be a multiple of the recogniser's 10 Hz"),
    (["--rate-hz", "70"], "--rate-hz must be a frame rate in [10, 60] Hz"),
    (["--duration-s", "5"], "--duration-s must be in [12, 600]"),
    (["--fps", "0"], "--fps must be in [1, 30]"),
    (["--fps", "nan"], "--fps must be a finite number"),
    (["--seed", "-3"], "--seed must be a whole number"),
])
def test_bad_options_are_refused_before_any_work(tmp_path, capsys, argv, expect):
    from test_bad_input import refused

    refused(capsys, ["demo", "--out", tmp_path / "demo", *argv], outputs=[tmp_path / "demo"], expect=expect)
    assert not (tmp_path / "demo").exists()


def test_scripted_plan_follows_the_cues_with_the_grammar():
    """The scripted square: sitting down before sitting, standing up before walking, each upper-body
    action after the subject's reaction delay, seated gestures; bad cues refused."""
    from humar_jax.errors import ConfigError
    from humar_jax.robot.trials import square_protocol
    from humar_jax.synth import actions as A
    from humar_jax.synth import sessions as S

    cfg = S.SessionConfig(num_subjects=1, trials_per_subject=1, trial_duration_s=30.0)
    subj = dataclasses.replace(S.sample_subjects(cfg, 0)[0], height_m=1.72, mass_kg=70.0)
    cues = [(c.lower, c.upper, c.duration_s) for c in square_protocol()]
    plan = S.scripted_plan(subj, cues, seed=0)
    assert [g.kind for g in plan.lower] == [A.STANDING, A.SITTING_DOWN, A.SITTING, A.STANDING_UP, A.WALKING]
    assert [g.kind for g in plan.upper] == [A.IDLE, A.LEFT_ARM_PICKING, A.COME_TWO_ARMS, A.RIGHT_ARM_PICKING,
                                            A.TWO_ARMS_PICKING, A.STOP_SIGN, A.IDLE]
    onsets = np.r_[0.0, np.cumsum([c[2] for c in cues])]
    np.testing.assert_allclose(plan.cue_times_s, onsets[:-1])
    # every change starts 0.15-0.95 s after its cue (the reaction delay); gestures while seated
    for g, cue in zip(plan.upper[1:], range(2, 8)):
        assert 0.15 <= g.onset_s - onsets[cue] <= 0.95
    sit = next(g for g in plan.lower if g.kind == A.SITTING).onset_s
    up = next(g for g in plan.lower if g.kind == A.STANDING_UP).onset_s
    assert all(sit < g.onset_s < up for g in plan.upper[1:-1])
    again = S.scripted_plan(subj, cues, seed=0)  # seeded
    assert again.lower == plan.lower and again.upper == plan.upper and again.chair_height_m == plan.chair_height_m
    with pytest.raises(ConfigError, match="not a lower-body label"):
        S.scripted_plan(subj, [("stop sign", "idle", 2.0)], seed=0)
    with pytest.raises(ConfigError, match="duration must be > 0"):
        S.scripted_plan(subj, [("standing", "idle", 0.0)], seed=0)
