"""Offline runs of the fused step on a recording: the inputs (OpenPose-style JSON folders or videos
through the pose stage), the subject's calibration (a static trial, or the recording's own
standing start) and the outputs ``humar run`` writes (:mod:`humar_jax.pipeline.outputs`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from humar_jax.errors import CalibrationError, ConfigError, InputFileError


@dataclass(frozen=True)
class Recording:
    """Synchronised 2D keypoints of one person: ``uv_px (T, V, 26, 2)`` Halpe-26 pixels (NaN =
    missing), ``conf (T, V, 26)``, ``time_s (T,)`` strictly increasing, ``frame_numbers (T,)``,
    ``rate_hz`` (nominal), ``source`` (what it was read from, for people)."""

    uv_px: np.ndarray
    conf: np.ndarray
    time_s: np.ndarray
    frame_numbers: np.ndarray
    rate_hz: float
    source: str = ""

    @property
    def num_frames(self) -> int:
        return int(self.uv_px.shape[0])

    @property
    def num_views(self) -> int:
        return int(self.uv_px.shape[1])


def from_keypoints(kp: np.ndarray, skeleton: str, frame_numbers, rate_hz: float, source: str = "") -> Recording:
    """``kp (T, V, K, 3)`` ``[x, y, confidence]`` in keypoint set ``skeleton`` -> a Halpe-26
    :class:`Recording` (``Hip`` synthesised from the hips when the set lacks it; other Halpe-26
    points the set lacks are missing)."""
    from humar_jax import skeletons

    try:
        skel = skeletons.get(skeleton)
    except KeyError as exc:
        raise ConfigError(str(exc.args[0])) from None
    kp = np.asarray(kp, np.float64)
    if kp.ndim != 4 or kp.shape[2:] != (skel.size, 3):
        raise InputFileError(f"{source or 'keypoints'}: expected (frames, views, {skel.size}, 3) {skel.name} keypoints, "
                             f"got {kp.shape}")
    h = skeletons.to_set(kp, skel, skeletons.HALPE26)  # (T, V, 26, 3), NaN where the set lacks a point
    uv = h[..., :2].astype(np.float32)
    conf = np.where(np.isfinite(h[..., 2]), h[..., 2], 0.0).astype(np.float32)
    if "Hip" not in skel.names:  # a synthesised mid-hip is as sure as the less sure hip
        li, ri = skel.index("LHip"), skel.index("RHip")
        conf[..., skeletons.HALPE26.index("Hip")] = np.minimum(kp[..., li, 2], kp[..., ri, 2])
    uv = np.where((conf > 0)[..., None], uv, np.nan).astype(np.float32)
    fn = np.asarray(frame_numbers, np.int64)
    return Recording(uv, conf, (fn - fn[0]) / float(rate_hz), fn, float(rate_hz), source)


def describe_sources(paths) -> str:
    """``parent/{a, b, c}`` for paths sharing a parent (titles and logs stay readable)."""
    from pathlib import Path

    ps = [Path(p) for p in paths]
    if len(ps) > 1 and len({p.parent for p in ps}) == 1:
        return f"{ps[0].parent}/{{{', '.join(p.name for p in ps)}}}"
    return ", ".join(map(str, ps))


def read_json_folders(folders, skeleton: str, rate_hz: float, person: int = 0) -> Recording:
    """One OpenPose-style JSON folder per camera (calibration order) -> :class:`Recording`."""
    from humar_jax import skeletons
    from humar_jax.io import openpose_json

    try:
        size = skeletons.get(skeleton).size
    except KeyError as exc:
        raise ConfigError(str(exc.args[0])) from None
    seq = openpose_json.read_cameras(folders, person=person, num_keypoints=size)
    return from_keypoints(seq.keypoints, skeleton, seq.frame_numbers, rate_hz, source=describe_sources(folders))


def from_pose_run(result: dict) -> Recording:
    """The result of :func:`humar_jax.pose.run.estimate_videos` -> :class:`Recording` (time: the
    mean of the views' timestamps of each frame set, from 0)."""
    t = np.asarray(result["time_s"], np.float64).mean(axis=1)
    t = t - t[0]
    fps = float(np.median(result["fps"]))
    if len(t) > 1 and not np.all(np.diff(t) > 0):  # a container's broken stamps: fall back to the frame rate
        t = np.arange(len(t)) / fps
    conf = np.asarray(result["conf"], np.float32)
    uv = np.where((conf > 0)[..., None], np.asarray(result["xy_px"], np.float32), np.nan).astype(np.float32)
    return Recording(uv, conf, t, np.arange(len(t)), fps, describe_sources(result["videos"]))


def check_views(rec: Recording, rig, what: str) -> None:
    if rec.num_views != rig.num_views:
        raise ConfigError(f"{what} has {rec.num_views} views but the calibration {rig.num_views} cameras "
                          f"({', '.join(rig.names)}); give one per camera, in calibration order")


def calibrate_on(params, config, static: Recording, height_m: float, mass_kg: float):
    """The subject's body from a separate static (standing) trial: the fused step over its frames
    (the trial played forwards then backwards until ``config.calibration_frames`` frames have
    passed, so that the augmenter's LSTM has settled on a standing person however short the trial;
    a still person looks the same played backwards), then :func:`humar_jax.pipeline.fused.calibrate`.
    Returns the calibrated :class:`~humar_jax.body.model.BodyModel`; raises ``CalibrationError``."""
    from humar_jax.pipeline import fused as FU
    from humar_jax.pipeline.state import init_state

    T = static.num_frames
    if T < 2:
        raise CalibrationError(f"the static trial ({static.source}) has {T} frame; it needs at least 2")
    n = config.calibration_frames
    order = np.concatenate([np.arange(T), np.arange(T - 2, 0, -1)]) if T > 2 else np.arange(T)
    idx = np.resize(order, max(n, T))
    dt = np.full(len(idx), 1.0 / static.rate_hz, np.float32)
    state = init_state(params, config, height_m, mass_kg)
    _, out = FU.scan_frames(params, state, static.uv_px[idx], static.conf[idx], dt, config)
    state = dataclasses.replace(state, calib_markers_m=np.asarray(out.markers_world_m[-n:]),
                                calib_ok=~np.asarray(out.kp_rejected[-n:]).any(-1) & np.asarray(out.aug_valid[-n:]).all(-1),
                                calib_count=np.int32(n))
    state, why = FU.calibrate(params, state, config)
    if why:
        raise CalibrationError(f"the static trial ({static.source}) does not calibrate the subject: {why}")
    return state.body
