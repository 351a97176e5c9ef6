"""LSTM marker augmenter: parity with onnxruntime on OpenCap's real ONNX models, streaming
exactness, causality, Pose2Sim's own output, NaN handling, bad input, install and training."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest
from conftest import require

from humar_jax.augmenter import net as A
from humar_jax.augmenter.weights import install_weights, onnx_path
from humar_jax.cli import main as cli_main
from humar_jax.conventions import C_WORLD_YUP, world_from_yup, yup_from_world
from humar_jax.io.trc import read_trc, read_trc_world, write_trc
from humar_jax.errors import HumarError, MissingWeightsError
from humar_jax.skeletons import HALPE26

DEMO = "pose2sim_demo/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial/pose-3d/S00_P00_T01_BalancingTrial_0-100_filt_butterworth"
WALK = "opencap_walk/walk.trc"
H_DEMO, M_DEMO = 1.72, 70.0  # the demo's Config.toml
H_WALK, M_WALK = 1.86, 83.0  # the walk's sessionMetadata.yaml


@pytest.fixture(scope="session")
def weights_dir(augmenter_weights):
    """The weights installed once through pip (the shared conftest fixture)."""
    return augmenter_weights


@pytest.fixture(scope="session")
def demo_kp(shared_data, aug):
    trc, p, up = read_trc_world(require(shared_data / f"{DEMO}.trc"))
    assert up == "y"
    return A.halpe26_from_named(trc.names, p, aug.parts)


@pytest.fixture(scope="session")
def walk_kp(shared_data, aug):
    trc, p, _ = read_trc_world(require(shared_data / WALK))
    return A.halpe26_from_named(trc.names, p, aug.parts)


def ort_reference(weights_dir, kp_world, height, mass):
    """Pose2Sim's pipeline in NumPy float64 + onnxruntime, on whole sequences ``(T, 26, 3)``."""
    import onnxruntime as ort

    y = yup_from_world(kp_world)
    mid = 0.5 * (y[:, HALPE26.index("RHip")] + y[:, HALPE26.index("LHip")])
    outs = []
    for part, feats in (("lower", A.LOWER_FEATURES), ("upper", A.UPPER_FEATURES)):
        d = weights_dir / f"v0.3_{part}"
        x = ((y[:, HALPE26.indices(feats)] - mid[:, None]) / height).reshape(len(y), -1)
        x = np.concatenate([x, np.full((len(x), 1), height), np.full((len(x), 1), mass)], axis=1)
        x = (x - np.load(d / "mean.npy")) / np.load(d / "std.npy")
        sess = ort.InferenceSession(str(onnx_path(part, weights_dir)), providers=["CPUExecutionProvider"])
        o = sess.run(["output_0"], {"inputs": x[None].astype(np.float32)})[0][0]
        outs.append(o.reshape(len(x), -1, 3) * height + mid[:, None])
    return world_from_yup(np.concatenate(outs, axis=1))


def test_yup_world_permutation_is_the_stated_rotation():
    """Closed form: world +Z (up) is OpenSim's +Y, world +Y (anterior) OpenSim's +X, world +X OpenSim's +Z."""
    rng = np.random.default_rng(0)
    p = rng.normal(size=(5, 7, 3))
    np.testing.assert_allclose(world_from_yup(yup_from_world(p)), p)
    np.testing.assert_allclose(np.asarray(yup_from_world(jnp.asarray(p))), yup_from_world(p), atol=1e-6)
    assert np.isclose(np.linalg.det(C_WORLD_YUP), 1.0)
    np.testing.assert_allclose(yup_from_world(np.array([0.0, 0.0, 1.0])), [0, 1, 0])
    np.testing.assert_allclose(yup_from_world(np.array([0.0, 1.0, 0.0])), [1, 0, 0])
    np.testing.assert_allclose(yup_from_world(np.array([1.0, 0.0, 0.0])), [0, 0, 1])
    np.testing.assert_allclose(C_WORLD_YUP @ p[0, 0], world_from_yup(p[0, 0]))


def test_marker_names_agree_with_pose2sim_and_body_model(shared_data):
    trc = read_trc(require(shared_data / f"{DEMO}_LSTM.trc"))
    assert trc.names[21:] == A.AUGMENTED_MARKERS
    assert len(A.AUGMENTED_MARKERS) == 43
    from humar_jax.body import model
    assert tuple(model.MARKER_NAMES) == A.AUGMENTED_MARKERS


@pytest.mark.parametrize("which", ["demo", "walk"])
def test_parity_with_onnxruntime(which, request, weights_dir, aug):
    kp = request.getfixturevalue(f"{which}_kp")
    h, m = (H_DEMO, M_DEMO) if which == "demo" else (H_WALK, M_WALK)
    ours = np.asarray(A.augment_sequence(aug, kp, h, m))
    ref = ort_reference(weights_dir, kp, h, m)
    assert ours.shape == (len(kp), 43, 3)
    err_lower = np.abs(ours[:, :35] - ref[:, :35]).max()
    err_upper = np.abs(ours[:, 35:] - ref[:, 35:]).max()
    assert err_lower <= 1e-5 and err_upper <= 1e-5, (err_lower, err_upper)


def test_streaming_equals_sequence_and_batches(aug, demo_kp):
    kp = demo_kp[:40]
    full = np.asarray(A.augment_sequence(aug, kp, H_DEMO, M_DEMO))
    state = A.init_state(aug)
    for t in range(len(kp)):
        state, mk = A.step(aug, state, kp[t], H_DEMO, M_DEMO)
        np.testing.assert_allclose(np.asarray(mk), full[t], atol=1e-6, rtol=0)
    # two streams with different subjects in one batch == each alone
    other = np.asarray(A.augment_sequence(aug, kp[:5] + [0.3, -0.2, 0.0], 1.60, 55.0))
    state = A.init_state(aug, (2,))
    for t in range(5):
        state, mk = A.step(aug, state, np.stack([kp[t], kp[t] + [0.3, -0.2, 0.0]]), np.array([H_DEMO, 1.60]), np.array([M_DEMO, 55.0]))
    np.testing.assert_allclose(np.asarray(mk[0]), full[4], atol=1e-6, rtol=0)
    np.testing.assert_allclose(np.asarray(mk[1]), other[4], atol=1e-6, rtol=0)


def test_causality(aug, demo_kp):
    kp = demo_kp[:40]
    t0 = 25
    changed = kp.copy()
    changed[t0, HALPE26.index("RKnee")] += [0.05, 0.0, 0.0]  # a pure translation would be invariant
    a = np.asarray(A.augment_sequence(aug, kp, H_DEMO, M_DEMO))
    b = np.asarray(A.augment_sequence(aug, changed, H_DEMO, M_DEMO))
    np.testing.assert_array_equal(a[:t0], b[:t0])
    assert np.abs(a[t0:] - b[t0:]).max(axis=(1, 2)).min() > 1e-6


def test_nan_frame_is_flagged_and_state_held(aug, demo_kp):
    kp = demo_kp[:40].copy()
    kp[20, HALPE26.index("LKnee")] = np.nan  # lower input missing
    kp[30, HALPE26.index("RWrist")] = np.nan  # upper input missing
    markers, valid = A.augment_sequence(aug, kp, H_DEMO, M_DEMO, return_valid=True)
    markers, valid = np.asarray(markers), np.asarray(valid)
    assert not valid[20, 0] and valid[20, 1] and valid[30, 0] and not valid[30, 1]
    assert np.isnan(markers[20, :35]).all() and np.isfinite(markers[20, 35:]).all()
    assert np.isnan(markers[30, 35:]).all() and np.isfinite(markers[30, :35]).all()
    assert np.isfinite(np.delete(markers, [20, 30], axis=0)).all()  # state not poisoned
    # holding the state == the frame never happened: compare with the sequence without frame 20
    skipped = np.asarray(A.augment_sequence(aug, np.delete(demo_kp[:40], 20, axis=0), H_DEMO, M_DEMO))
    np.testing.assert_allclose(markers[21:30, :35], skipped[20:29, :35], atol=1e-6, rtol=0)


def test_windowed_mode_matches_onnxruntime_windows(weights_dir, aug, demo_kp):
    win = np.asarray(A.augment_windowed(aug, demo_kp, H_DEMO, M_DEMO, window=30))
    stream = np.asarray(A.augment_sequence(aug, demo_kp, H_DEMO, M_DEMO))
    for t in (0, 10, 29, 64, 99):
        ref = ort_reference(weights_dir, demo_kp[max(0, t - 29) : t + 1], H_DEMO, M_DEMO)[-1]
        np.testing.assert_allclose(win[t], ref, atol=1e-5, rtol=0)
    np.testing.assert_allclose(win[:30], stream[:30], atol=1e-6, rtol=0)  # windows start at frame 0
    assert np.abs(win[30:] - stream[30:]).max() > 1e-4  # forgetting the past changes the output


STATIC = DEMO.replace("T01_BalancingTrial", "T00_StaticTrial").replace("0-100", "0-12")


@pytest.mark.parametrize(("trial", "shift_m"), [(DEMO, 0.0325), (STATIC, 0.0293)])
def test_cli_reproduces_pose2sim_lstm_trc(trial, shift_m, shared_data, weights_dir, tmp_path):
    src = require(shared_data / f"{trial}.trc")
    ref = read_trc(require(shared_data / f"{trial}_LSTM.trc"))
    out = tmp_path / "aug.trc"
    args = ["augment", "--trc", str(src), "--height", "1.72", "--mass", "70", "--out", str(out), "--weights", str(weights_dir)]
    assert cli_main(args) == 0
    ours = read_trc(out)
    assert ours.names == ref.names and ours.num_frames == ref.num_frames
    # Pose2Sim shifted its file down so that the lowest augmented marker sits at 10 mm
    shift = ref.xyz[..., 1] - ours.xyz[..., 1]
    expected = np.nanmin(ours.xyz[:, 21:, 1]) - 0.01
    np.testing.assert_allclose(shift, -expected, atol=1e-5)
    assert abs(expected - shift_m) < 5e-4  # not a constant: it depends on the trial
    np.testing.assert_allclose(ours.xyz[..., [0, 2]], ref.xyz[..., [0, 2]], atol=1e-5, rtol=0)
    assert cli_main(args[:-2] + ["--weights", str(weights_dir), "--feet-on-floor"]) == 0
    np.testing.assert_allclose(read_trc(out).xyz, ref.xyz, atol=1e-5, rtol=0)


def test_cli_window_mode(shared_data, weights_dir, aug, demo_kp, tmp_path):
    out = tmp_path / "w.trc"
    src = require(shared_data / f"{DEMO}.trc")
    assert cli_main(["augment", "--trc", str(src), "--height", "1.72", "--mass", "70", "--out", str(out), "--window", "30", "--weights", str(weights_dir)]) == 0
    _, pw, _ = read_trc_world(out)
    expected = np.asarray(A.augment_windowed(aug, demo_kp, H_DEMO, M_DEMO, window=30))
    np.testing.assert_allclose(pw[:, 21:], expected, atol=1e-6, rtol=0)


def test_cli_keeps_a_z_up_input_z_up(shared_data, weights_dir, aug, demo_kp, tmp_path):
    trc, p, _ = read_trc_world(require(shared_data / f"{DEMO}.trc"))
    zfile = write_trc(tmp_path / "z.trc", trc.names, p[:30], trc.rate_hz, up="z", units="mm")
    out = tmp_path / "z_aug.trc"
    assert cli_main(["augment", "--trc", str(zfile), "--height", "1.72", "--mass", "70", "--out", str(out), "--weights", str(weights_dir)]) == 0
    got, pw, up = read_trc_world(out, "z")
    assert got.units == "mm" and detect_z(got)
    expected = np.asarray(A.augment_sequence(aug, demo_kp[:30], H_DEMO, M_DEMO))
    np.testing.assert_allclose(pw[:, 21:], expected, atol=1e-5, rtol=0)


def detect_z(trc) -> bool:
    from humar_jax.io.trc import detect_up_axis

    return detect_up_axis(trc.names, trc.xyz) == "z"


def test_height_in_cm_is_refused(aug, demo_kp, shared_data, weights_dir, tmp_path, capsys):
    with pytest.raises(HumarError, match="metres"):
        A.step(aug, A.init_state(aug), demo_kp[0], 172.0, 70.0)
    with pytest.raises(HumarError, match="metres"):
        A.augment_sequence(aug, demo_kp[:5], 1720.0, 70.0)
    src = require(shared_data / f"{DEMO}.trc")
    rc = cli_main(["augment", "--trc", str(src), "--height", "172", "--mass", "70", "--out", str(tmp_path / "x.trc")])
    assert rc == 2 and "metres" in capsys.readouterr().err
    assert not (tmp_path / "x.trc").exists()


def test_missing_weights_names_the_install_command(tmp_path, monkeypatch, shared_data, capsys):
    monkeypatch.setenv("HUMAR_CACHE", str(tmp_path / "empty"))
    with pytest.raises(MissingWeightsError, match="humar augmenter install"):
        A.load_augmenter()
    src = require(shared_data / f"{DEMO}.trc")
    rc = cli_main(["augment", "--trc", str(src), "--height", "1.72", "--mass", "70", "--out", str(tmp_path / "x.trc")])
    assert rc == 2 and "humar augmenter install" in capsys.readouterr().err


def test_install_from_dir_converts_the_same_weights(weights_dir, aug, demo_kp, tmp_path):
    # --from a folder holding v0.3_lower/ and v0.3_upper/ (the installed copy of the wheel's files)
    assert cli_main(["augmenter", "install", "--from", str(weights_dir), "--dir", str(tmp_path / "w")]) == 0
    again = A.load_augmenter(tmp_path / "w")
    # the fresh conversion runs like onnxruntime on the ONNX graphs it was converted from
    ours = np.asarray(A.augment_sequence(again, demo_kp[:20], H_DEMO, M_DEMO))
    np.testing.assert_allclose(ours, ort_reference(tmp_path / "w", demo_kp[:20], H_DEMO, M_DEMO), atol=1e-5, rtol=0)
    for p, q in zip(aug.parts, again.parts):
        for key in p.params:
            for name in p.params[key]:
                np.testing.assert_array_equal(np.asarray(p.params[key][name]), np.asarray(q.params[key][name]))
    assert len(aug.parts[0].params) == 5 and len(aug.parts[1].params) == 6  # 4 / 5 LSTMs + dense


def test_train_on_real_pairs_loss_decreases(shared_data, tmp_path):
    from humar_jax.augmenter import train as T

    walk = require(shared_data / WALK)
    pairs = T.pairs_from_trc([walk], [walk], H_WALK, M_WALK, marker_names=A.UPPER_RESPONSES)
    cfg = T.TrainConfig(num_layers=2, hidden=32, window=20, batch_size=8, epochs=3, steps_per_epoch=15, learning_rate=3e-3)
    part, hist = T.train(pairs, A.UPPER_FEATURES, cfg, checkpoint_dir=tmp_path / "ck", progress=False)
    assert hist["train_loss"][-1] < 0.5 * hist["train_loss"][0]
    assert hist["val_loss"][-1] < hist["val_loss"][0]
    # the checkpoint is a usable augmenter and reproduces the in-memory model
    loaded = T.load_trained(tmp_path / "ck" / "last")
    assert loaded.marker_names == A.UPPER_RESPONSES
    kp = pairs.keypoints_world_m[0][:20]
    a = np.asarray(A.augment_sequence(loaded, kp, H_WALK, M_WALK))
    b = np.asarray(A.augment_sequence(A.Augmenter((part,)), kp, H_WALK, M_WALK))
    np.testing.assert_allclose(a, b, atol=1e-6, rtol=0)
    assert (tmp_path / "ck" / "best.msgpack").is_file()
    # the same through the CLI (same shapes: the jitted step is reused), then used by `humar augment`
    cli = ["augmenter", "train", "--keypoints", str(walk), "--markers", str(walk), "--height", str(H_WALK),
           "--mass", str(M_WALK), "--features", "upper", "--responses", ",".join(A.UPPER_RESPONSES), "--layers", "2",
           "--hidden", "32", "--window", "20", "--batch-size", "8", "--epochs", "1", "--steps-per-epoch", "3",
           "--out", str(tmp_path / "cli")]
    assert cli_main(cli) == 0
    assert T.load_trained(tmp_path / "cli").marker_names == A.UPPER_RESPONSES
    out = tmp_path / "walk_aug.trc"
    assert cli_main(["augment", "--trc", str(walk), "--height", str(H_WALK), "--mass", str(M_WALK), "--out", str(out),
                     "--model", str(tmp_path / "ck" / "last")]) == 0
    _, pw, _ = read_trc_world(out)
    np.testing.assert_allclose(pw[:20, -8:], a, atol=1e-5, rtol=0)  # the trained markers, in the input's frame
    assert cli_main(cli[:4] + [str(walk)] + cli[4:]) == 2  # 2 keypoint files, 1 marker file


def test_missing_input_keypoints_are_named(aug):
    names = [n for n in HALPE26.names if n not in ("RHeel", "LHeel")]
    with pytest.raises(HumarError, match="LHeel, RHeel"):
        A.halpe26_from_named(names, np.zeros((3, len(names), 3)), aug.parts)
    # without Neck, Pose2Sim's mid-shoulder point is used
    names = [n for n in HALPE26.names if n != "Neck"]
    p = np.random.default_rng(1).normal(size=(2, len(names), 3))
    kp = A.halpe26_from_named(names, p, aug.parts)
    expected = 0.5 * (p[:, names.index("RShoulder")] + p[:, names.index("LShoulder")])
    np.testing.assert_allclose(kp[:, HALPE26.index("Neck")], expected)


def test_install_from_a_folder_without_weights_is_refused(tmp_path, weights_dir):
    import shutil

    from humar_jax.errors import InputFileError

    (tmp_path / "src").mkdir()
    with pytest.raises(InputFileError, match="v0.3_lower"):
        install_weights(tmp_path / "src", tmp_path / "dst")
    assert not (tmp_path / "dst" / "install.json").exists()
    # a truncated upper model: refused before anything is written, so an existing install survives
    broken = tmp_path / "broken"
    shutil.copytree(weights_dir / "v0.3_lower", broken / "v0.3_lower")
    shutil.copytree(weights_dir / "v0.3_upper", broken / "v0.3_upper")
    onnx_file = broken / "v0.3_upper" / "model.onnx"
    onnx_file.write_bytes(onnx_file.read_bytes()[:4000])
    with pytest.raises(InputFileError, match="not a readable ONNX model"):
        install_weights(broken, tmp_path / "dst")
    assert not (tmp_path / "dst").exists()
    wheel = tmp_path / "pose2sim-0.1-py3-none-any.whl"
    wheel.write_text("not a zip")
    with pytest.raises(InputFileError, match="not a readable wheel"):
        install_weights(wheel, tmp_path / "dst")


def test_cli_refuses_wrong_units_up_axis_and_window(shared_data, weights_dir, tmp_path, capsys):
    src = require(shared_data / f"{DEMO}.trc")
    lines = src.read_text().splitlines(keepends=True)
    header = lines[2].split("\t")
    assert header[4] == "m"
    header[4] = "mm"  # numbers in metres, header saying millimetres
    mislabelled = tmp_path / "mislabelled.trc"
    mislabelled.write_text("".join(lines[:2] + ["\t".join(header)] + lines[3:]))
    out = tmp_path / "out.trc"
    base = ["augment", "--height", "1.72", "--mass", "70", "--out", str(out), "--weights", str(weights_dir)]
    assert cli_main([*base, "--trc", str(mislabelled)]) == 2
    assert "look like metres" in capsys.readouterr().err
    # a Y-up file read as Z-up is refused, naming the right axis
    assert cli_main([*base, "--trc", str(src), "--up", "z"]) == 2
    assert "--up y" in capsys.readouterr().err
    assert cli_main([*base, "--trc", str(src), "--window", "-1"]) == 2
    assert "--window" in capsys.readouterr().err
    assert not out.exists()


def test_keypoint_scale_check_against_height(demo_kp, walk_kp):
    A.check_keypoint_scale(demo_kp, H_DEMO)
    A.check_keypoint_scale(walk_kp, H_WALK)
    with pytest.raises(HumarError, match="look like millimetres"):
        A.check_keypoint_scale(demo_kp * 1000.0, H_DEMO)
    with pytest.raises(HumarError, match="height is wrong"):
        A.check_keypoint_scale(demo_kp, 0.6)  # a 0.6 m subject with an adult's trunk


def _tree_bytes(root):
    return {p.relative_to(root): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def test_interrupted_install_leaves_the_old_install_whole(weights_dir, tmp_path, monkeypatch):
    from humar_jax.augmenter import weights as W
    from humar_jax.errors import OutputFileError

    dst = tmp_path / "w"
    install_weights(weights_dir, dst)
    before = _tree_bytes(dst)
    assert len(before) == 9  # 2 x (model.onnx, mean.npy, std.npy, params.npz) + install.json
    (dst / "install.json").write_text('{"older": true}\n')  # mark the old install
    before = _tree_bytes(dst)
    calls, save = [], W._save_params

    def fail_second(path, params):  # the upper part's params.npz: after the lower part's files
        calls.append(path)
        if len(calls) == 2:
            raise OSError(28, "No space left on device", str(path))
        save(path, params)

    monkeypatch.setattr(W, "_save_params", fail_second)
    with pytest.raises(OutputFileError, match="disk is full"):
        install_weights(weights_dir, dst)
    assert _tree_bytes(dst) == before  # nothing replaced, no temporaries left
    monkeypatch.setattr(W, "_save_params", lambda path, params: (_ for _ in ()).throw(KeyboardInterrupt()))
    with pytest.raises(KeyboardInterrupt):
        install_weights(weights_dir, dst)
    assert _tree_bytes(dst) == before


def test_checkpoint_is_written_whole_or_not_at_all(tmp_path):
    import json

    import jax

    from humar_jax.augmenter import train as T

    net = A.AugmenterLSTM(num_layers=1, num_outputs=3, hidden=4)
    params = net.init(jax.random.PRNGKey(0), ((jnp.zeros((1, 4)), jnp.zeros((1, 4))),), jnp.zeros((1, 5)))["params"]
    part = A.AugmenterPart(params=params, mean=jnp.zeros(5), std=jnp.ones(5), name="p", feature_names=("Neck",),
                           response_names=("x",), num_layers=1, hidden=4)
    T.save_checkpoint(tmp_path / "best", part, {"loss": [1.0]}, 25.0)
    before = _tree_bytes(tmp_path)
    assert json.loads((tmp_path / "best.json").read_text())["training_rate_hz"] == 25.0
    with pytest.raises(TypeError):  # the JSON fails after the msgpack was written (to its temporary)
        T.save_checkpoint(tmp_path / "best", part, {"loss": [object()]}, 25.0)
    assert _tree_bytes(tmp_path) == before
    assert T.load_trained(tmp_path).training_rate_hz == 25.0


def test_train_cli_checks_every_output_before_work(shared_data, tmp_path, capsys):
    walk = require(shared_data / WALK)
    out = tmp_path / "ck"
    (out / "last.json").mkdir(parents=True)  # a folder where a checkpoint file goes
    rc = cli_main(["augmenter", "train", "--keypoints", str(walk), "--markers", str(walk), "--height", str(H_WALK),
                   "--mass", str(M_WALK), "--features", "upper", "--epochs", "1", "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and err.startswith("error:") and "last.json" in err and len(err.strip().splitlines()) == 1
    assert not (out / "best.msgpack").exists()
