"""An independent float64 NumPy reference of the augmenter (pre-processing, Keras-layout LSTM,
dense, post-processing), written from the equations in docs/augmenter.md without the package's
running code, and validated here against onnxruntime on OpenCap's real ONNX models. Other tests
(rate adaptation, chunked sequences, training validation) import :func:`numpy_lstm` and
:func:`numpy_augment` as their reference."""

from __future__ import annotations

import numpy as np
from conftest import require

from humar_jax.augmenter import net as A
from humar_jax.io.trc import read_trc_world
from humar_jax.skeletons import HALPE26

DEMO = "pose2sim_demo/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial/pose-3d/S00_P00_T01_BalancingTrial_0-100_filt_butterworth"
H, M = 1.72, 70.0
#: World Z-up (X right, Y anterior) -> OpenSim Y-up: model = (world Y, world Z, world X); the
#: closed form, written out here rather than taken from humar_jax.conventions.
_YUP_FROM_WORLD = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])


def _sigmoid(v):
    return 1.0 / (1.0 + np.exp(-v))


def numpy_lstm(params, num_layers: int, x: np.ndarray) -> np.ndarray:
    """Stacked Keras LSTMs (gates i, f, c, o; ``kernel`` = ``W`` on ``U``) + dense, float64, from a
    zero state: ``x (T, D)`` -> ``y (T, O)``. A non-finite input row is zeroed (the caller masks it)."""
    hidden = np.asarray(params["lstm_0"]["bias"]).shape[0] // 4
    h = [np.zeros(hidden) for _ in range(num_layers)]
    c = [np.zeros(hidden) for _ in range(num_layers)]
    w = [(np.asarray(params[f"lstm_{i}"]["kernel"], np.float64), np.asarray(params[f"lstm_{i}"]["bias"], np.float64))
         for i in range(num_layers)]
    dense_w = np.asarray(params["dense"]["kernel"], np.float64)
    dense_b = np.asarray(params["dense"]["bias"], np.float64)
    out = []
    for xt in np.asarray(x, np.float64):
        v = np.where(np.all(np.isfinite(xt)), xt, 0.0)
        for i, (kernel, bias) in enumerate(w):
            gi, gf, gc, go = np.split(np.concatenate([v, h[i]]) @ kernel + bias, 4)
            c[i] = _sigmoid(gf) * c[i] + _sigmoid(gi) * np.tanh(gc)
            h[i] = _sigmoid(go) * np.tanh(c[i])
            v = h[i]
        out.append(v @ dense_w + dense_b)
    return np.stack(out)


def numpy_augment(aug, kp_world_m: np.ndarray, height_m: float, mass_kg: float) -> np.ndarray:
    """The augmenter at one LSTM step per frame, float64: ``(T, 26, 3)`` world Z-up metres ->
    ``(T, M, 3)`` markers in ``aug.marker_names`` order (no missing frames)."""
    kp = np.asarray(kp_world_m, np.float64) @ _YUP_FROM_WORLD.T
    mid = 0.5 * (kp[:, HALPE26.index("RHip")] + kp[:, HALPE26.index("LHip")])
    outs = []
    for part in aug.parts:
        rel = (kp[:, HALPE26.indices(part.feature_names)] - mid[:, None]) / height_m
        x = np.concatenate([rel.reshape(len(kp), -1), np.full((len(kp), 1), height_m), np.full((len(kp), 1), mass_kg)], 1)
        x = (x - np.asarray(part.mean, np.float64)) / np.asarray(part.std, np.float64)
        y = numpy_lstm(part.params, part.num_layers, x)
        outs.append(y.reshape(len(kp), -1, 3) * height_m + mid[:, None])
    return np.concatenate(outs, axis=1) @ _YUP_FROM_WORLD  # back to the world (orthogonal: inverse = T)


def test_numpy_reference_matches_onnxruntime(shared_data, augmenter_weights, aug):
    """Against Pose2Sim's pipeline on onnxruntime (``test_augmenter.ort_reference``), both parts."""
    from test_augmenter import ort_reference

    trc, p, _ = read_trc_world(require(shared_data / f"{DEMO}.trc"))
    kp = A.halpe26_from_named(trc.names, p, aug.parts)[:40]
    np.testing.assert_allclose(numpy_augment(aug, kp, H, M), ort_reference(augmenter_weights, kp, H, M),
                               atol=1e-5, rtol=0)
