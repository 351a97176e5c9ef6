"""Upper-body gestures of HUMAR-S (labels 8-17): per-arm key poses and cyclic patterns.

An arm pose is ``(shoulder flexion, shoulder abduction, shoulder internal rotation, elbow
flexion, forearm pronation)`` in degrees (model conventions: pronation 90 = thumb anterior, 0 =
palm anterior). Gestures are a held pose (+ physiological tremor/drift) or a periodic pattern
between key poses; the stream blends them with minimum-jerk transitions (:mod:`.motions`).

The confusable trio is kept close on purpose (the paper's Table IV discussion): all three are
two-armed with the upper arms raised ~30-50 deg in front; **two thumbs up** holds the elbows at
~90 deg (forearm mid-position), **stop sign** holds them at ~45 deg (palms forward), **come sign
two arms** swings the elbows between ~45 and ~100 deg with the palms up.
"""

from __future__ import annotations

import numpy as np

from humar_jax.synth import actions as A
from humar_jax.synth.motions import IDX, min_jerk, sway
from humar_jax.synth.sessions import TrialPlan

IDLE_ARM = (6.0, 9.0, 5.0, 14.0, 80.0)

# (pose A, pose B, period s or None for a held pose, duty shape); None arm = idle
_POSES = {
    "reach_down": (55.0, 12.0, 0.0, 22.0, 85.0),
    "reach_side": (50.0, 28.0, -5.0, 22.0, 85.0),
    "retrieve": (18.0, 12.0, 15.0, 88.0, 70.0),
    "thumb": (35.0, 12.0, 10.0, 88.0, 90.0),
    "come_hi": (50.0, 14.0, -5.0, 42.0, 12.0),
    "come_lo": (50.0, 14.0, -5.0, 100.0, 12.0),
    "stop": (48.0, 12.0, 0.0, 45.0, 30.0),
    "hip": (-8.0, 42.0, 30.0, 102.0, 75.0),
    "cross": (32.0, 12.0, 62.0, 112.0, 60.0),
    "chin": (38.0, 16.0, 18.0, 138.0, 55.0),
    "behind": (-28.0, 14.0, 45.0, 62.0, 75.0),
}


def _arm_fn(kind: str | None, t, onset, tempo, rng):
    """(T, 5) deg for one arm doing ``kind`` (a pose name, 'pick', 'pick_side', 'come' or None)."""
    T = t.shape[0]
    jitter = rng.normal(0.0, 4.0, 5) * np.array([1, 1, 1.5, 1, 2])
    if kind is None:
        base = np.array(IDLE_ARM) + 0.5 * jitter
        out = np.tile(base, (T, 1))
        out[:, 0] += sway(rng, t, 1.0)
        out[:, 3] += sway(rng, t, 1.5)
        return out
    if kind in ("pick", "pick_side"):
        period = rng.uniform(2.4, 3.2) / tempo
        ph = np.mod((t - onset) / period, 1.0)
        reach = np.array(_POSES["reach_down" if kind == "pick" else "reach_side"]) + jitter
        back = np.array(_POSES["retrieve"]) + 0.5 * jitter
        # 0-0.35 reach out, 0.35-0.5 grasp (hold), 0.5-0.85 bring back, 0.85-1 hold
        w = np.where(ph < 0.35, min_jerk(ph / 0.35), np.where(ph < 0.5, 1.0, np.where(ph < 0.85, 1 - min_jerk((ph - 0.5) / 0.35), 0.0)))
        return back + w[:, None] * (reach - back)
    if kind == "come":
        f = rng.uniform(0.9, 1.4) * tempo
        hi = np.array(_POSES["come_hi"]) + jitter
        lo = np.array(_POSES["come_lo"]) + jitter
        w = 0.5 - 0.5 * np.cos(2 * np.pi * f * (t - onset))
        return hi + w[:, None] * (lo - hi)
    base = np.array(_POSES[kind]) + jitter
    out = np.tile(base, (T, 1))
    out[:, 0] += sway(rng, t, 1.2)
    out[:, 3] += sway(rng, t, 1.5, 0.2, 1.0)
    return out


def _spec(seg):
    """(right arm kind, left arm kind, lumbar flexion deg, lumbar rotation deg) of a segment."""
    k = seg.kind
    if k == A.TWO_ARMS_PICKING:
        return "pick", "pick", 28.0, 0.0
    if k == A.RIGHT_ARM_PICKING:
        return "pick_side", None, 20.0, 10.0
    if k == A.LEFT_ARM_PICKING:
        return None, "pick_side", 20.0, -10.0
    if k == A.TWO_THUMBS_UP:
        return "thumb", "thumb", 0.0, 0.0
    if k == A.COME_RIGHT:
        return "come", None, 0.0, 0.0
    if k == A.COME_LEFT:
        return None, "come", 0.0, 0.0
    if k == A.COME_TWO_ARMS:
        return "come", "come", 0.0, 0.0
    if k == A.STOP_SIGN:
        return "stop", "stop", 0.0, 0.0
    if k == A.BACKGROUND:
        v = A.BACKGROUND_VARIANTS[seg.variant]
        table = {
            "hands on hips": ("hip", "hip"),
            "right hand on hip": ("hip", None),
            "left hand on hip": (None, "hip"),
            "crossed arms": ("cross", "cross"),
            "right hand under chin": ("chin", "cross"),
            "left hand under chin": ("cross", "chin"),
            "hands behind back": ("behind", "behind"),
        }
        r, l = table[v]
        return r, l, 0.0, 0.0
    return None, None, 0.0, 0.0  # idle


def upper_body(plan: TrialPlan, t: np.ndarray, rng: np.random.Generator):
    """Upper-body stream: ``(arms_deg (T, 2, 5) [right, left], lumbar_deg (T, 2), swing_weight (T, 2))``.

    ``swing_weight`` (per side, 0..1) says how much of the walking arm swing an arm shows (idle
    arms swing, busy arms do not). The picking lean is sampled per instance; the *sign* of the
    lumbar rotation of one-arm picking brings the picking shoulder forward.
    """
    subj = plan.subject
    T = t.shape[0]
    amp_side = np.array([subj.amplitude * (1 + subj.asymmetry), subj.amplitude * (1 - subj.asymmetry)])
    idle = np.array(IDLE_ARM)
    arms = np.zeros((T, 2, 5))
    lumbar = np.zeros((T, 2))
    swing = np.zeros((T, 2))
    for k, seg in enumerate(plan.upper):
        r, l, lf, lr = _spec(seg)
        fa = np.stack([_arm_fn(r, t, seg.onset_s, subj.tempo, rng), _arm_fn(l, t, seg.onset_s, subj.tempo, rng)], 1)
        fa = idle + amp_side[None, :, None] * (fa - idle)  # style: amplitude about the idle pose
        if seg.kind in (A.TWO_ARMS_PICKING, A.RIGHT_ARM_PICKING, A.LEFT_ARM_PICKING):
            # the trunk bends with each reach (same phase as the picking arm)
            side = 0 if r is not None else 1
            reach = (fa[:, side, 0] - _POSES["retrieve"][0]) / (_POSES["reach_down"][0] - _POSES["retrieve"][0])
            fl = np.stack([lf * rng.uniform(0.8, 1.2) * np.clip(reach, 0, 1), lr * np.clip(reach, 0, 1)], -1)
        else:
            fl = np.zeros((T, 2))
        fs = np.array([1.0 if r is None else 0.0, 1.0 if l is None else 0.0])
        s = min_jerk((t - seg.onset_s) / max(seg.duration_s, 1e-3)) if k else np.ones(T)
        arms = (1 - s)[:, None, None] * arms + s[:, None, None] * fa
        lumbar = (1 - s)[:, None] * lumbar + s[:, None] * fl
        swing = (1 - s)[:, None] * swing + s[:, None] * fs[None]
    return arms, lumbar, swing


def compose(q_lower_deg: np.ndarray, arms_deg: np.ndarray, lumbar_deg: np.ndarray, swing_w: np.ndarray):
    """Full ``(T, 22)`` deg: legs and trunk of the lower stream, arms of the upper stream, plus the
    walking arm swing (already faded in and out with walking) times ``swing_w``, and the picking trunk motion."""
    q = q_lower_deg.copy()
    for si, s in enumerate("rl"):
        for j, name in enumerate(("shoulder_flexion", "shoulder_abduction", "shoulder_rotation", "elbow_flexion", "forearm_pronation")):
            col = IDX[f"{name}_{s}"]
            q[:, col] = arms_deg[:, si, j] + swing_w[:, si] * q_lower_deg[:, col]
    q[:, IDX["lumbar_flexion"]] += lumbar_deg[:, 0]
    q[:, IDX["lumbar_rotation"]] += lumbar_deg[:, 1]
    return q
