"""Augmenter input rate: sub-steps at rates below the 60 Hz training rate against the plain 60 Hz
step over an explicitly interpolated sequence (NumPy float64 interpolation), exactness at 60 Hz,
causality, and the refusal / warning far from the training rate (library and CLI)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import require

from humar_jax.augmenter import net as A
from humar_jax.cli import main as cli_main
from humar_jax.errors import HumarError
from humar_jax.io.trc import read_trc_world, write_trc
from humar_jax.skeletons import HALPE26

DEMO = "pose2sim_demo/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial/pose-3d/S00_P00_T01_BalancingTrial_0-100_filt_butterworth"
H, M = 1.72, 70.0


@pytest.fixture(scope="module")
def aug(augmenter_weights):
    return A.load_augmenter(augmenter_weights)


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


def test_60_hz_is_the_plain_step_exactly(aug, demo):
    kp = demo[1][:30]
    plain = A.augment_sequence(aug, kp, H, M)
    np.testing.assert_array_equal(A.augment_sequence(aug, kp, H, M, rate_hz=60.0), plain)
    s_plain, s_60 = A.init_state(aug), A.init_state(aug, rate_hz=60.0)
    assert s_60.substeps == 1 and s_60.x_prev is None
    for t in range(len(kp)):
        s_plain, a = A.step(aug, s_plain, kp[t], H, M)
        s_60, b = A.step(aug, s_60, kp[t], H, M)
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
        np.testing.assert_allclose(np.asarray(a), plain[t], atol=1e-6, rtol=0)


@pytest.mark.parametrize(("rate_hz", "k"), [(10.0, 6), (25.0, 2)])
def test_substeps_equal_the_plain_step_on_interpolated_frames(aug, demo, rate_hz, k):
    kp = demo[1][::3][:16]  # 16 frames of real motion, labelled with the rate under test
    ref = A.augment_sequence(aug, interpolated_60hz(kp, k).astype(np.float32), H, M)[k - 1 :: k]
    ours = A.augment_sequence(aug, kp, H, M, rate_hz=rate_hz)
    np.testing.assert_allclose(ours, ref, atol=2e-6, rtol=0)
    state = A.init_state(aug, rate_hz=rate_hz)
    assert state.substeps == k
    for t in range(len(kp)):
        state, mk = A.step(aug, state, kp[t], H, M)
        np.testing.assert_allclose(np.asarray(mk), ref[t], atol=2e-6, rtol=0)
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
