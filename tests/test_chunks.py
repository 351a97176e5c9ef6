"""No recompilation per sequence length: the one chunked scan (``humar_jax.chunks``) against NumPy,
and the augmenter's sequences, windows and training validation, and ``run_ik``, over many lengths:
few compilations (the jitted kernels' ``_cache_size()``), results equal to the unpadded ones."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import require

from humar_jax.augmenter import net as A
from humar_jax.augmenter import stream as S
from humar_jax.augmenter import train as T
from humar_jax.chunks import chunk_lengths, scan_chunks
from humar_jax.io.trc import read_trc_world

LENGTHS = (1, 5, 9, 16, 17, 23, 31, 40, 47, 58, 64, 77, 101, 128, 199, 257, 300)
assert len(set(LENGTHS)) == 17
WALK = "opencap_walk/walk.trc"
H, M = 1.86, 83.0


@jax.jit
def _cumsum_kernel(carry, x):
    y = carry + jnp.cumsum(x, axis=0)
    return y[-1], y


def test_scan_chunks_matches_numpy_with_few_shapes():
    rng = np.random.default_rng(0)
    before = _cumsum_kernel._cache_size()
    for n in LENGTHS:
        x = rng.normal(size=(n, 3)).astype(np.float32)
        carry, y = scan_chunks(_cumsum_kernel, jnp.zeros(3), x, 64, fill=0.0, min_frames=16)
        np.testing.assert_allclose(y, np.cumsum(x.astype(np.float64), axis=0), rtol=1e-5, atol=1e-4)
        np.testing.assert_allclose(np.asarray(carry), y[-1], rtol=1e-6)  # zero padding: carry exact
    assert _cumsum_kernel._cache_size() - before <= 3  # 16, 32, 64
    assert chunk_lengths(300, 256, 16) == [(256, 256), (44, 64)]
    assert chunk_lengths(5, 64) == [(5, 64)]


@pytest.fixture(scope="module")
def aug(augmenter_weights):
    return A.load_augmenter(augmenter_weights)


@pytest.fixture(scope="module")
def walk_kp(shared_data, aug):
    trc, p, _ = read_trc_world(require(shared_data / WALK))
    kp = A.halpe26_from_named(trc.names, p, aug.parts).astype(np.float32)
    return np.concatenate([kp, kp[::-1]])  # 444 frames


@pytest.mark.parametrize("rate_hz", [60.0, 10.0])
def test_augment_sequence_compiles_a_few_times_for_17_lengths(aug, walk_kp, rate_hz):
    before = S._chunk_jit._cache_size()
    outs = {n: A.augment_sequence(aug, walk_kp[:n], H, M, rate_hz=rate_hz) for n in LENGTHS}
    assert S._chunk_jit._cache_size() - before <= 5  # chunk lengths 16, 32, 64, 128, 256
    # unpadded reference: the streaming step, frame by frame, over the longest sequence
    state = A.init_state(aug, rate_hz=rate_hz)
    ref = []
    for t in range(max(LENGTHS)):
        state, mk = A.step(aug, state, walk_kp[t], H, M)
        ref.append(np.asarray(mk))
    ref = np.stack(ref)
    for n, out in outs.items():
        assert out.shape == (n, 43, 3)
        np.testing.assert_allclose(out, ref[:n], atol=1e-6, rtol=0)


def test_augment_windowed_compiles_a_few_times_for_17_lengths(aug, walk_kp):
    before = S._window_chunk_jit._cache_size()
    outs = {n: A.augment_windowed(aug, walk_kp[:n], H, M, window=30) for n in LENGTHS}
    assert S._window_chunk_jit._cache_size() - before <= 5
    longest = outs[max(LENGTHS)]
    for n, out in outs.items():  # each output frame depends on its window only
        np.testing.assert_allclose(out, longest[:n], atol=1e-6, rtol=0)
    # unpadded reference for a few frames: a fresh streaming run over the frame's window
    for t in (0, 29, 150, 299):
        ref = A.augment_sequence(aug, walk_kp[max(0, t - 29) : t + 1], H, M)[-1]
        np.testing.assert_allclose(longest[t], ref, atol=1e-6, rtol=0)


def _numpy_lstm_mse(params, num_layers, x, y):
    """Keras-layout LSTM + dense in float64 (gates i, f, c, o), masked MSE as the training loss."""
    sig = lambda v: 1.0 / (1.0 + np.exp(-v))  # noqa: E731
    hidden = np.asarray(params["lstm_0"]["bias"]).shape[0] // 4
    h = [np.zeros(hidden) for _ in range(num_layers)]
    c = [np.zeros(hidden) for _ in range(num_layers)]
    sse, cnt = 0.0, 0
    for xt, yt in zip(x, y):
        ok = np.all(np.isfinite(xt))
        v = np.where(ok, xt, 0.0)
        for i in range(num_layers):
            p = params[f"lstm_{i}"]
            z = np.concatenate([v, h[i]]) @ np.asarray(p["kernel"], np.float64) + np.asarray(p["bias"], np.float64)
            gi, gf, gc, go = np.split(z, 4)
            c[i] = sig(gf) * c[i] + sig(gi) * np.tanh(gc)
            h[i] = sig(go) * np.tanh(c[i])
            v = h[i]
        pred = v @ np.asarray(params["dense"]["kernel"], np.float64) + np.asarray(params["dense"]["bias"], np.float64)
        mask = ok & np.isfinite(yt)
        sse += float(np.sum(np.where(mask, pred - np.where(mask, yt, 0.0), 0.0) ** 2))
        cnt += int(np.sum(mask))
    return sse, cnt


def test_training_validation_compiles_a_few_times_for_17_lengths():
    rng = np.random.default_rng(1)
    net = A.AugmenterLSTM(num_layers=2, num_outputs=6, hidden=8)
    params = net.init(jax.random.PRNGKey(0), S.zero_carry(2, 8, (1,)), jnp.zeros((1, 5)))["params"]
    before = T._val_chunk._cache_size()
    for n in LENGTHS:
        x = rng.normal(size=(n, 5))
        y = rng.normal(size=(n, 6))
        if n > 10:
            x[n // 2, 1] = np.nan  # a missing input frame
            y[n // 3, 2] = np.nan  # a missing target
        sse, cnt = _numpy_lstm_mse(params, 2, x, y)
        np.testing.assert_allclose(T.validation_loss(net, params, [(x, y)]), sse / cnt, rtol=1e-5)
        # and the unpadded jitted loss of the training step
        whole = float(jax.jit(T._loss_fn, static_argnums=0)(net, params, jnp.asarray(x[None], jnp.float32),
                                                             jnp.asarray(y[None], jnp.float32)))
        np.testing.assert_allclose(T.validation_loss(net, params, [(x, y)]), whole, rtol=1e-5)
    assert T._val_chunk._cache_size() - before <= 5


def test_run_ik_compiles_once_for_several_lengths():
    from humar_jax.body.fk import forward_kinematics_batch
    from humar_jax.body.model import MARKER_NAMES, default_model
    from humar_jax.ik import solve as ik
    from humar_jax.ik.run import CHUNK_FRAMES, run_ik

    model = default_model(1.72, 70.0)
    n = 2 * CHUNK_FRAMES + 9
    s = np.linspace(0, 1, n)[:, None]
    root = np.concatenate([0.3 * s, np.full((n, 1), 0.95), -0.2 + 0.1 * s, 0.1 * np.sin(3 * s), 0 * s, 0.2 * s], axis=1)
    q = 0.2 * np.sin(2 * np.pi * s + np.arange(22)[None] * 0.3) * 0.5
    fk = forward_kinematics_batch(model, jnp.asarray(root, jnp.float32), jnp.asarray(q, jnp.float32))
    markers = np.asarray(fk.markers_world_m, np.float64)
    before = ik.solve_sequence_jit._cache_size()
    runs = {m: run_ik(markers[:m], MARKER_NAMES, np.arange(m) / 60.0, model=model, rescale=False)
            for m in (7, CHUNK_FRAMES + 3, n)}
    assert ik.solve_sequence_jit._cache_size() - before <= 1
    longest = runs[n]
    for m, r in runs.items():  # padding is trailing and the solve is causal: prefixes agree
        np.testing.assert_array_equal(r.q_rad, longest.q_rad[:m])
    assert np.nanmedian(longest.residual_rms_m) < 5e-3
