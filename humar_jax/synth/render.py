"""One HUMAR-S trial end to end: plan -> joint angles + grounded root -> the subject's generator
body (:mod:`.genbody`, not the fitting model) -> ground truth -> projection into the rig -> 2D
detector model. NumPy in, NumPy out; FK and projection are jitted once at module level and run
over whole trials (vmap over frames).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np

from humar_jax.camera import model as cameras
from humar_jax.synth import genbody as GB
from humar_jax.synth import noise as N
from humar_jax.synth import rigs
from humar_jax.synth.sessions import SessionConfig, Subject, TrialPlan, label_stream, plan_trial, variant_stream
from humar_jax.synth.trajectory import synthesize
from humar_jax.skeletons import HALPE26

#: Motion is synthesised at ``rate_hz * factor >= 60 Hz`` and decimated (foot lock, gait phases).
MIN_INTERNAL_RATE_HZ = 60.0

_project_static = jax.jit(cameras.project)
_project_moving = jax.jit(jax.vmap(cameras.project, in_axes=(0, 0)))


@dataclass(frozen=True)
class RenderConfig:
    rig: str = "default"
    noise: N.DetectorNoiseConfig = dataclasses.field(default_factory=N.default_config)
    body: GB.GeneratorBodyConfig = dataclasses.field(default_factory=GB.default_config)


def default_config() -> RenderConfig:
    return RenderConfig()


def internal_factor(rate_hz: float) -> int:
    return max(1, math.ceil(MIN_INTERNAL_RATE_HZ / float(rate_hz) - 1e-9))


def trial_rng(seed: int, subject: int, trial: int, stream: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([int(seed), 9000 + stream, int(subject), int(trial)]))


def project_points(rig: cameras.CameraRig, p_world_m: np.ndarray, R=None, t=None):
    """``(T, V, P, 2)`` pixels and ``(T, V, P)`` depth for ``p_world_m (T, P, 3)``; per-frame
    extrinsics ``R (T, V, 3, 3)``, ``t (T, V, 3)`` for a moving rig."""
    p = jnp.asarray(p_world_m, jnp.float32)
    if R is None:
        uv, d = _project_static(rig, p)  # (T, P, V, 2)
    else:
        uv, d = _project_moving(rigs.per_frame_rig(rig, R, t), p)
    return np.swapaxes(np.asarray(uv, np.float64), 1, 2), np.swapaxes(np.asarray(d, np.float64), 1, 2)


def detect_2d(rig: cameras.CameraRig, kp_world_m: np.ndarray, rate_hz: float, noise: N.DetectorNoiseConfig,
              rng: np.random.Generator, R=None, t=None):
    """The 2D detector model on ground-truth keypoints ``kp_world_m (T, 26, 3)`` seen by ``rig``
    (per-frame extrinsics ``R (T, V, 3, 3)``, ``t (T, V, 3)`` for a moving rig): exact projections,
    shared 3D offsets, then the per-view noise, swaps, occlusion and dropouts of
    :func:`humar_jax.synth.noise.apply_2d_noise`, drawn from ``rng`` in a fixed order. Returns
    ``(uv_gt_px, uv_px (T, V, 26, 2), conf (T, V, 26), flags)``; :func:`render_trial` and the
    viewpoint study (:mod:`humar_jax.pipeline.viewpoint`) both render through it."""
    kp = np.asarray(kp_world_m, np.float64)
    uv_gt, depth = project_points(rig, kp, R, t)
    focal = np.asarray(rig.K[:, 0, 0], np.float64)
    shared = N.shared_offsets_m(noise, rng, kp, uv_gt, depth, focal, rate_hz)
    uv_sh, _ = project_points(rig, kp + shared, R, t)
    # how edge-on the shoulders are in each view (drives left/right swaps)
    sh = kp[:, HALPE26.index("RShoulder")] - kp[:, HALPE26.index("LShoulder")]
    Rcw = np.asarray(rig.R_cam_world, np.float64) if R is None else R
    sh_cam = np.einsum("...vij,tj->tvi", Rcw, sh) if R is None else np.einsum("tvij,tj->tvi", Rcw, sh)
    lateral = 1.0 - np.abs(sh_cam[..., 0]) / np.maximum(np.linalg.norm(sh_cam, axis=-1), 1e-9)
    uv, conf, flags = N.apply_2d_noise(noise, rng, uv_sh, uv_gt, depth, np.asarray(rig.size_wh), lateral, rate_hz)
    return uv_gt, uv, conf, flags


def render_trial(config: SessionConfig, render: RenderConfig, subject: Subject, trial: int,
                 cue_kinds: np.ndarray, seed: int) -> dict[str, np.ndarray]:
    """All arrays of one trial (see ``docs/dataset.md`` for names, shapes and units)."""
    return render_plan(config, render, plan_trial(config, subject, trial, cue_kinds, seed), seed)


def render_plan(config: SessionConfig, render: RenderConfig, plan: TrialPlan, seed: int) -> dict[str, np.ndarray]:
    """:func:`render_trial` of a given ``plan`` (e.g. :func:`humar_jax.synth.sessions.scripted_plan`):
    ``config`` gives the rate and the duration (``trial_duration_s``), ``seed`` the subject's
    generator body and the motion, rig and detector noise streams (with ``plan.trial``)."""
    subject, trial = plan.subject, plan.trial
    body, _ = GB.subject_body(subject, render.body, seed)  # one body per subject, all trials
    rate = float(config.rate_hz)
    fac = internal_factor(rate)
    T = int(round(float(config.trial_duration_s) * rate))
    t_int = np.arange(T * fac) / (rate * fac)
    motion = synthesize(plan, body.skeleton, t_int, trial_rng(seed, subject.index, trial, 1))
    q = motion.q_rad[::fac]
    root = motion.root[::fac]
    time_s = t_int[::fac]
    fk = GB.generator_fk_batch(body, jnp.asarray(root, jnp.float32), jnp.asarray(q, jnp.float32))
    kp = np.asarray(fk.keypoints_world_m, np.float64)
    rig = rigs.static_rig(render.rig)
    R = tt = None
    if render.rig == "moving":
        R, tt = rigs.moving_extrinsics(time_s, trial_rng(seed, subject.index, trial, 2), rig)
    uv_gt, uv, conf, flags = detect_2d(rig, kp, rate, render.noise, trial_rng(seed, subject.index, trial, 3), R, tt)
    out = dict(
        time_s=time_s.astype(np.float64),
        q_rad=q.astype(np.float32),
        root=root.astype(np.float32),
        lower_label=label_stream(plan.lower, time_s),
        upper_label=label_stream(plan.upper, time_s),
        background_variant=variant_stream(plan.upper, time_s),
        keypoints_world_m=kp.astype(np.float32),
        markers_world_m=np.asarray(fk.markers_world_m, np.float32),
        joint_centres_world_m=np.asarray(fk.joint_centres_world_m, np.float32),
        kp2d_px=uv.astype(np.float32),
        kp2d_conf=conf,
        kp2d_gt_px=uv_gt.astype(np.float32),
        kp2d_occluded=flags["occluded"],
        kp2d_swapped=flags["swapped"],
        kp2d_dropout=flags["dropout"],
        cue_times_s=plan.cue_times_s.astype(np.float64),
        cue_labels=plan.cue_kinds.astype(np.int8),
        chair_height_m=np.float64(plan.chair_height_m),
        facing_rad=np.float64(plan.facing_rad),
    )
    if R is not None:
        out["R_cam_world"] = R.astype(np.float32)
        out["t_cam_world_m"] = tt.astype(np.float32)
    return out
