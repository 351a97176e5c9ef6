"""Augmenter input rate. References: at 60 Hz and with sub-steps, the float64 NumPy augmenter
(``test_augmenter_reference.numpy_augment``, itself checked against onnxruntime) on the frames, or
on the NumPy-interpolated 60 Hz frames; strides, missing frames and causality against the plain
run (one step per frame) on explicitly selected / interpolated frames; the plan against the
table in docs/augmenter.md and hand-computed values; the training rate of a trained checkpoint;
the refusal / warning far from the training rate (library and CLI)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from conftest import require
from test_augmenter_reference import numpy_augment

from humar_jax.augmenter import net as A
from humar_jax.cli import main as cli_main
from humar_jax.errors import HumarError
from humar_jax.io.trc import read_trc_world, write_trc
from humar_jax.skeletons import HALPE26

DEMO = "pose2sim_demo/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial/pose-3d/S00_P00_T01_BalancingTrial_0-100_filt_butterworth"
H, M = 1.72, 70.0


@pytest.fixture(scope="module")
def demo(shared_data, aug):
    trc, p, _ = read_trc_world(require(shared_data / f"{DEMO}.trc"))
    return trc, A.halpe26_from_named(trc.names, p, aug.parts)


def interpolated_60hz(kp: np.ndarray, k: int) -> np.ndarray:
    """The reference scheme in NumPy float64: per input frame ``k`` frames linearly interpolated
    from the previous frame (the first frame held) to the current one, the last equal to it."""
    kp = np.asarray(kp, np.float64)
    prev = np.concatenate([kp[:1], kp[:-1]])
    a = (np.arange(1, k + 1) / k)[None, :, None, None]
    return ((1 - a) * prev[:, None] + a * kp[:, None]).reshape(-1, *kp.shape[1:])


def test_plan_substeps_brings_the_lstm_near_60_hz():
    assert A.TRAINING_RATE_HZ == 60.0
    expected = {10: 6, 12: 5, 15: 4, 20: 3, 24: 3, 25: 2, 30: 2, 40: 2, 45: 2, 50: 1, 60: 1, 70: 1, 90: 1}
    assert {r: A.plan_substeps(r) for r in expected} == expected
    assert A.plan_rate(None) == (1, 1) and A.plan_rate(60.0) == (1, 1)
    assert {r: A.plan_rate(r) for r in (100, 120, 150, 240)} == {100: (1, 2), 120: (1, 2), 150: (1, 3), 240: (1, 4)}


def test_60_hz_runs_one_lstm_step_per_frame(aug, demo):
    """Reference: the float64 NumPy augmenter, one step per frame (independent of plan_rate)."""
    kp = demo[1][:30]
    ref = numpy_augment(aug, kp, H, M)
    np.testing.assert_allclose(A.augment_sequence(aug, kp, H, M, rate_hz=60.0), ref, atol=1e-5, rtol=0)
    state = A.init_state(aug, rate_hz=60.0)
    assert (state.substeps, state.stride, state.x_prev, state.phase) == (1, 1, None, None)
    for t in range(len(kp)):
        state, mk = A.step(aug, state, kp[t], H, M)
        np.testing.assert_allclose(np.asarray(mk), ref[t], atol=1e-5, rtol=0)


def _doc_rate_table() -> dict[float, tuple[int, int]]:
    """The rate table of docs/augmenter.md: ``| rate Hz | sub-steps | stride | ...``."""
    text = (Path(__file__).resolve().parents[1] / "docs" / "augmenter.md").read_text()
    block = text.split("<!-- plan_rate table -->")[1]
    rows = {}
    for line in block.strip().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if not line.startswith("|"):
            break
        if cells[0].replace(".", "").isdigit():
            rows[float(cells[0])] = (int(cells[1]), int(cells[2]))
    return rows


def test_docs_rate_table_is_what_plan_rate_does():
    table = _doc_rate_table()
    assert len(table) >= 10 and {47.0, 48.0, 95.0, 96.0} <= set(table)
    assert {r: A.plan_rate(r) for r in table} == table
    # the thresholds the docs state, from the range: sub-steps below 0.8 x 60, stride from 1.6 x 60
    assert A.plan_rate(47.9)[0] == 2 and A.plan_rate(48.0) == (1, 1) and A.plan_rate(95.9) == (1, 1)


@pytest.mark.parametrize(("rate_hz", "k"), [(10.0, 6), (25.0, 2)])
def test_substeps_equal_the_plain_step_on_interpolated_frames(aug, demo, rate_hz, k):
    kp = demo[1][::3][:16]  # 16 frames of real motion, labelled with the rate under test
    ref = numpy_augment(aug, interpolated_60hz(kp, k), H, M)[k - 1 :: k]
    ours = A.augment_sequence(aug, kp, H, M, rate_hz=rate_hz)
    np.testing.assert_allclose(ours, ref, atol=1e-5, rtol=0)
    state = A.init_state(aug, rate_hz=rate_hz)
    assert state.substeps == k
    for t in range(len(kp)):
        state, mk = A.step(aug, state, kp[t], H, M)
        np.testing.assert_allclose(np.asarray(mk), ref[t], atol=1e-5, rtol=0)
    assert np.abs(ours - A.augment_sequence(aug, kp, H, M)).max() > 1e-3  # it is not the plain run


def test_missing_frame_interpolates_from_the_last_valid_one(aug, demo):
    kp = demo[1][::3][:16].copy()
    kp[7, HALPE26.index("LKnee")] = np.nan  # lower part missing at frame 7, upper fine
    markers, valid = A.augment_sequence(aug, kp, H, M, return_valid=True, rate_hz=10.0)
    assert not valid[7, 0] and valid[7, 1] and np.isnan(markers[7, :35]).all()
    # lower: as if frame 7 never happened (frame 8 interpolates from frame 6)
    skipped = np.delete(kp, 7, axis=0)
    ref_lower = A.augment_sequence(aug, interpolated_60hz(skipped, 6).astype(np.float32), H, M)[5::6]
    np.testing.assert_allclose(np.delete(markers, 7, axis=0)[:, :35], ref_lower[:, :35], atol=2e-6, rtol=0)
    # upper: unaffected by the lower part's gap
    full = demo[1][::3][:16]
    ref_upper = A.augment_sequence(aug, interpolated_60hz(full, 6).astype(np.float32), H, M)[5::6]
    np.testing.assert_allclose(markers[:, 35:], ref_upper[:, 35:], atol=2e-6, rtol=0)


def test_adapted_step_is_causal(aug, demo):
    kp = demo[1][::3][:20]
    t0 = 12
    changed = kp.copy()
    changed[t0:, HALPE26.index("RKnee")] += [0.05, 0.0, 0.0]
    changed[t0:, HALPE26.index("RElbow")] += [0.0, 0.04, 0.0]
    a = A.augment_sequence(aug, kp, H, M, rate_hz=10.0)
    b = A.augment_sequence(aug, changed, H, M, rate_hz=10.0)
    np.testing.assert_array_equal(a[:t0], b[:t0])
    assert np.abs(a[t0] - b[t0]).max() > 1e-4


def test_far_rates_are_refused_unless_allowed(aug, demo, shared_data, augmenter_weights, tmp_path, capsys):
    kp = demo[1][:10]
    for kwargs in ({"rate_hz": 240.0, "substeps": 1}, {"rate_hz": 10.0, "substeps": 1}, {"rate_hz": 40.0, "substeps": 5}):
        with pytest.raises(HumarError, match="allow_rate_mismatch"):
            A.augment_sequence(aug, kp, H, M, **kwargs)
        with pytest.raises(A.AugmenterRateError):
            A.init_state(aug, **kwargs)
    with pytest.warns(A.AugmenterRateWarning, match="240 Hz"):
        out = A.augment_sequence(aug, kp, H, M, rate_hz=240.0, substeps=1, allow_rate_mismatch=True)
    np.testing.assert_array_equal(out, A.augment_sequence(aug, kp, H, M))  # k = 1: the plain run
    # the CLI takes the rate from the TRC's DataRate
    trc, p, _ = read_trc_world(require(shared_data / f"{DEMO}.trc"))
    fast = write_trc(tmp_path / "fast.trc", trc.names, p[:20], 240.0)
    slow = write_trc(tmp_path / "slow.trc", trc.names, p[::3][:16], 10.0)
    out = tmp_path / "out.trc"
    base = ["augment", "--height", str(H), "--mass", str(M), "--out", str(out), "--weights", str(augmenter_weights)]
    assert cli_main([*base, "--trc", str(fast), "--substeps", "1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and "--allow-rate-mismatch" in err and not out.exists()
    with pytest.warns(A.AugmenterRateWarning):
        assert cli_main([*base, "--trc", str(fast), "--substeps", "1", "--allow-rate-mismatch"]) == 0
    assert cli_main([*base, "--trc", str(fast)]) == 0
    assert "1 LSTM step per 4 frames" in capsys.readouterr().out
    assert cli_main([*base, "--trc", str(slow)]) == 0
    assert "6 LSTM step(s) per frame" in capsys.readouterr().out
    _, pw, _ = read_trc_world(out)
    expected = A.augment_sequence(aug, demo[1][::3][:16], H, M, rate_hz=10.0)
    np.testing.assert_allclose(pw[:, -43:], expected, atol=1e-5, rtol=0)
    assert cli_main([*base, "--trc", str(slow), "--substeps", "1"]) == 2  # forced: 10 Hz LSTM


def test_fast_input_commits_every_nth_frame_and_peeks_in_between(aug, demo):
    """240 Hz: one LSTM step kept every 4 frames; frame i's output is one step on frame i from the
    state after the kept frames before it (reference: the plain 60 Hz run on those frames + i)."""
    kp = demo[1][:14]
    ours = A.augment_sequence(aug, kp, H, M, rate_hz=240.0)
    state = A.init_state(aug, rate_hz=240.0)
    assert (state.substeps, state.stride) == (1, 4)
    for i in range(len(kp)):
        seq = np.concatenate([kp[0:i:4], kp[i : i + 1]])
        ref = A.augment_sequence(aug, seq, H, M)[-1]
        np.testing.assert_allclose(ours[i], ref, atol=1e-6, rtol=0)
        state, mk = A.step(aug, state, kp[i], H, M)
        np.testing.assert_allclose(np.asarray(mk), ref, atol=1e-6, rtol=0)
    changed = kp.copy()
    changed[9:, HALPE26.index("RKnee")] += [0.05, 0.0, 0.0]
    np.testing.assert_array_equal(A.augment_sequence(aug, changed, H, M, rate_hz=240.0)[:9], ours[:9])


def _walk_at(shared_data, tmp_path, rate_hz: float, step: int = 1, name: str | None = None):
    """OpenCap's walk (keypoints + markers in one TRC) relabelled at ``rate_hz`` (every ``step``-th frame)."""
    trc, p, up = read_trc_world(require(shared_data / "opencap_walk/walk.trc"))
    return write_trc(tmp_path / (name or f"walk_{rate_hz:g}.trc"), trc.names, p[::step], rate_hz, up=up, units=trc.units)


def test_trained_model_adapts_to_its_own_training_rate(shared_data, augmenter_weights, tmp_path, capsys):
    from humar_jax.augmenter import train as T
    from humar_jax.errors import InputFileError

    h, m = 1.86, 83.0
    walk30 = _walk_at(shared_data, tmp_path, 30.0, step=2)
    pairs = T.pairs_from_trc([walk30], [walk30], h, m, marker_names=A.UPPER_RESPONSES)
    assert pairs.rate_hz == 30.0
    cfg = T.TrainConfig(num_layers=2, hidden=16, window=20, batch_size=4, epochs=1, steps_per_epoch=3)
    T.train(pairs, A.UPPER_FEATURES, cfg, checkpoint_dir=tmp_path / "ck", progress=False)
    assert json.loads((tmp_path / "ck" / "best.json").read_text())["training_rate_hz"] == 30.0
    model = T.load_trained(tmp_path / "ck")
    assert model.training_rate_hz == 30.0
    # k = 1 at its own rate, k = 3 at 10 Hz (a 60 Hz model would take 2 and 6)
    assert (A.init_state(model, rate_hz=30.0).substeps, A.init_state(model, rate_hz=10.0).substeps) == (1, 3)
    assert A.init_state(model).substeps == 1 and A.init_state(model).rate_hz == 30.0  # None = its rate
    kp = pairs.keypoints_world_m[0][::3][:12]  # 10 Hz input: 3 sub-steps = the NumPy net on interpolated frames
    ref = numpy_augment(model, interpolated_60hz(kp, 3), h, m)[2::3]
    np.testing.assert_allclose(A.augment_sequence(model, kp, h, m, rate_hz=10.0), ref, atol=1e-5, rtol=0)
    windowed = A.augment_windowed(model, kp, h, m, window=4, rate_hz=10.0)
    np.testing.assert_allclose(windowed[:4], ref[:4], atol=1e-5, rtol=0)  # full history while t < window
    # the CLI reads the model's rate too
    slow = _walk_at(shared_data, tmp_path, 10.0, step=6)
    out = tmp_path / "out.trc"
    assert cli_main(["augment", "--trc", str(slow), "--height", str(h), "--mass", str(m), "--out", str(out),
                     "--model", str(tmp_path / "ck")]) == 0
    assert "3 LSTM step(s) per frame" in capsys.readouterr().out
    # a checkpoint from before the key loads as 60 Hz
    meta = json.loads((tmp_path / "ck" / "last.json").read_text())
    del meta["training_rate_hz"]
    (tmp_path / "ck" / "last.json").write_text(json.dumps(meta))
    old = T.load_trained(tmp_path / "ck" / "last")
    assert old.training_rate_hz == 60.0 and A.init_state(old, rate_hz=30.0).substeps == 2
    # mixed rates across files are refused, naming both
    walk60 = _walk_at(shared_data, tmp_path, 60.0)
    with pytest.raises(InputFileError, match=r"walk_30.trc is 30 Hz but .*walk_60.trc is 60 Hz"):
        T.pairs_from_trc([walk30, walk60], [walk30, walk60], h, m, marker_names=A.UPPER_RESPONSES)
    with pytest.raises(InputFileError, match="DataRates"):
        T.pairs_from_trc([walk30], [_walk_at(shared_data, tmp_path, 60.0, step=2, name="m60.trc")], h, m,
                         marker_names=A.UPPER_RESPONSES)
