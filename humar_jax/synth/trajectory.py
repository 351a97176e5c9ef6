"""Whole-body trajectories of a trial: joint angles + a root that keeps the feet on the ground.

Pipeline for one trial (dense internal grid, then decimated to the dataset rate):

1. leg geometry of the subject measured on the body model through FK (:func:`leg_geometry`);
2. lower/upper joint-angle streams (:mod:`.motions`, :mod:`.gestures`), clipped to
   ``model.q_limits_rad``;
3. one batched FK pass with the pelvis at the origin, subject-local heading;
4. the root: **heading** steered towards waypoints while walking (and back to facing the rig
   within +-25 deg when standing), **horizontal position** by a stance-foot lock (the stance foot
   -- from the gait phase while walking, else the lower foot, softly weighted -- does not move in
   the world between frames), **height** so that the lowest
   foot point (heel / toe keypoints) touches ``z = 0``;
5. the root is written as OpenSim pelvis coordinates (``R_ground_pelvis = Ry(heading) R_local``
   decomposed Z-X-Y), so ``forward_kinematics(model, root, q)`` reproduces the motion exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import jax.numpy as jnp
import numpy as np
from scipy.spatial.transform import Rotation

from humar_jax.body import topology as topo
from humar_jax.body.fk import forward_kinematics_batch
from humar_jax.body.model import BodyModel
from humar_jax.conventions import EULER_ORDER
from humar_jax.synth import actions as A
from humar_jax.synth.gestures import compose, upper_body
from humar_jax.synth.motions import LegGeometry, lower_body
from humar_jax.synth.sessions import TrialPlan, label_stream
from humar_jax.skeletons import HALPE26

FOOT_POINTS = {
    "r": HALPE26.indices(("RHeel", "RBigToe", "RSmallToe")),
    "l": HALPE26.indices(("LHeel", "LBigToe", "LSmallToe")),
}
#: Waypoint area (world x, y in metres); with turning overshoot the pelvis stays ~2.4-4.1 m from the
#: default rig (y = 3 m) and inside its field of view.
AREA_X_M = (-0.8, 0.8)
AREA_Y_M = (-0.45, -0.05)
#: Horizontal centre of the camera rigs (default pair at y = 3 m): "facing the rig" is towards it.
RIG_CENTRE_XY_M = (0.0, 3.0)
_J = {n: i for i, n in enumerate(topo.JOINT_NAMES)}


def leg_geometry(model: BodyModel) -> LegGeometry:
    """Thigh, shank, ankle height and neutral trunk lean of ``model`` from FK of the neutral pose."""
    r = forward_kinematics_batch(model, jnp.zeros((1, 6)), jnp.zeros((1, 22)))
    jc = np.asarray(r.joint_centres_world_m[0], dtype=np.float64)
    kp = np.asarray(r.keypoints_world_m[0], dtype=np.float64)
    thigh = np.linalg.norm(jc[_J["hip_r"]] - jc[_J["knee_r"]])
    shank = np.linalg.norm(jc[_J["knee_r"]] - jc[_J["ankle_r"]])
    ankle_h = jc[_J["ankle_r"], 2] - kp[FOOT_POINTS["r"], 2].min()
    sh = 0.5 * (jc[_J["shoulder_r"]] + jc[_J["shoulder_l"]])
    hp = 0.5 * (jc[_J["hip_r"]] + jc[_J["hip_l"]])
    lean = np.rad2deg(np.arctan2(sh[1] - hp[1], sh[2] - hp[2]))
    height = float(model.height_m)
    return LegGeometry(float(thigh), float(shank), float(ankle_h), 0.055 * height, float(lean))


@dataclass(frozen=True)
class TrialMotion:
    """Dense trajectories of one trial (internal rate)."""

    time_s: np.ndarray  # (T,)
    q_rad: np.ndarray  # (T, 22)
    root: np.ndarray  # (T, 6) OpenSim pelvis coordinates
    lower_label: np.ndarray  # (T,)
    upper_label: np.ndarray  # (T,)


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def synthesize(plan: TrialPlan, model: BodyModel, time_s: np.ndarray, rng: np.random.Generator) -> TrialMotion:
    """Joint angles and a grounded, foot-locked root for ``plan`` on ``time_s`` (dense, uniform)."""
    assert time_s.ndim == 1 and time_s.size >= 2
    legs = leg_geometry(model)
    q_low, pel_deg, walk_w, stance_r = lower_body(plan, time_s, legs, rng)
    arms, lumbar, swing = upper_body(plan, time_s, rng)
    q_deg = compose(q_low, arms, lumbar, swing)
    lim = np.asarray(model.q_limits_rad, dtype=np.float64)
    q = np.clip(np.deg2rad(q_deg), lim[:, 0] + 1e-4, lim[:, 1] - 1e-4)
    pel = np.deg2rad(pel_deg)
    T = time_s.size
    root_local = np.zeros((T, 6))
    root_local[:, 3:] = pel
    fk = forward_kinematics_batch(model, jnp.asarray(root_local, jnp.float32), jnp.asarray(q, jnp.float32))
    kp = np.asarray(fk.keypoints_world_m, dtype=np.float64)  # (T, 26, 3), pelvis at origin, local heading
    feet = np.stack([kp[:, FOOT_POINTS["r"]], kp[:, FOOT_POINTS["l"]]], axis=1)  # (T, 2, 3, 3)
    foot_low = np.argmin(feet[..., 2], axis=-1)  # (T, 2) lowest point of each foot
    f_xy = np.take_along_axis(feet[..., :2], foot_low[..., None, None], axis=2)[:, :, 0]  # (T, 2, 2)
    # the same point one frame earlier (the lock follows one material point across a frame)
    prev = np.concatenate([feet[:1], feet[:-1]], axis=0)
    f_xy_prev = np.take_along_axis(prev[..., :2], foot_low[..., None, None], axis=2)[:, :, 0]
    f_z = np.min(feet[..., 2], axis=-1)  # (T, 2)
    w_r = 1.0 / (1.0 + np.exp(np.clip((f_z[:, 0] - f_z[:, 1]) / 0.004, -50, 50)))  # the lower foot bears weight
    w_r = walk_w * stance_r + (1.0 - walk_w) * w_r  # walking: the gait phase says which foot is in stance
    w = np.stack([w_r, 1.0 - w_r], axis=-1)
    lower = label_stream(plan.lower, time_s)
    may_turn = np.isin(lower, (A.STANDING, A.WALKING, A.SITTING_DOWN, A.SQUATTING_DOWN))
    dt = float(time_s[1] - time_s[0])
    psi, pos = _steer(plan, rng, dt, walk_w, may_turn, f_xy_prev, f_xy, w)
    height = -np.min(f_z, axis=-1)
    # root in OpenSim coordinates: R_ground = Ry(psi) Rz(tilt) Rx(list) Ry(rot); t_ground = (y, z, x)_world
    R_local = Rotation.from_euler(EULER_ORDER, pel)
    R = Rotation.from_euler("Y", psi[:, None]) * R_local
    root = np.zeros((T, 6))
    root[:, 3:] = R.as_euler(EULER_ORDER)
    root[:, 0], root[:, 1], root[:, 2] = pos[:, 1], height, pos[:, 0]
    upper = label_stream(plan.upper, time_s)
    return TrialMotion(time_s, q, root, lower, upper)


def _steer(plan, rng, dt, walk_w, may_turn, f_xy_prev, f_xy, w):
    """Heading and horizontal pelvis position (plain-float loop: the steering feeds back on position).

    Walking: turn (<= 150 deg/s x tempo) towards a waypoint of the walkable area, a new one once
    within 0.45 m. Standing / going down: turn (<= 60 deg/s) back to the trial's facing angle
    relative to the direction to the rig (``RIG_CENTRE_XY_M``).
    Position: the soft-weighted stance foot keeps its world position between frames.
    """
    T = walk_w.size
    psi = np.zeros(T)
    pos = np.zeros((T, 2))
    px, py = float(rng.uniform(-0.4, 0.4)), float(rng.uniform(-0.6, 0.1))
    rx, ry = RIG_CENTRE_XY_M

    def facing(x, y):  # the trial's facing angle, relative to the direction from the pelvis to the rig
        return plan.facing_rad + math.atan2(-(rx - x), ry - y)

    h = facing(px, py)
    psi[0], pos[0] = h, (px, py)
    wx, wy = px, py
    omega_walk, omega_stand = math.radians(150.0) * plan.subject.tempo, math.radians(60.0)
    cands = rng.uniform((AREA_X_M[0], AREA_Y_M[0]), (AREA_X_M[1], AREA_Y_M[1]), size=(4096, 2)).tolist()
    ci = 0
    fx, fy = f_xy[..., 0].tolist(), f_xy[..., 1].tolist()
    gx, gy = f_xy_prev[..., 0].tolist(), f_xy_prev[..., 1].tolist()
    ww, wl, turn = walk_w.tolist(), w.tolist(), may_turn.tolist()
    c0, s0 = math.cos(h), math.sin(h)
    for t in range(1, T):
        if ww[t] > 0.3:
            if math.hypot(wx - px, wy - py) < 0.45:
                for _ in range(20):
                    cx, cy = cands[ci % len(cands)]
                    ci += 1
                    if math.hypot(cx - px, cy - py) > 1.0:
                        break
                wx, wy = cx, cy
            err = (math.atan2(-(wx - px), wy - py) - h + math.pi) % (2 * math.pi) - math.pi
            omega = omega_walk * ww[t]
        elif turn[t]:
            wx, wy = px, py
            err = (facing(px, py) - h + math.pi) % (2 * math.pi) - math.pi
            omega = omega_stand
        else:
            err, omega = 0.0, 0.0
        h += max(-omega * dt, min(omega * dt, 4.0 * err * dt))
        c1, s1 = math.cos(h), math.sin(h)
        for f in (0, 1):
            x0, y0, x1, y1, wf = gx[t][f], gy[t][f], fx[t][f], fy[t][f], wl[t][f]
            px += wf * (c0 * x0 - s0 * y0 - (c1 * x1 - s1 * y1))
            py += wf * (s0 * x0 + c0 * y0 - (s1 * x1 + c1 * y1))
        c0, s0 = c1, s1
        psi[t] = h
        pos[t] = (px, py)
    return psi, pos
