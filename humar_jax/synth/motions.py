"""Joint-angle synthesis of HUMAR-S: lower-body postures, gait and transitions; upper-body gestures.

Everything here is NumPy on a dense time grid, in **degrees** internally and ``DOF_NAMES`` order.
A stream (lower or upper body) is a list of segments (:class:`~.sessions.Segment`); each segment
kind is a function of time (a held pose with postural sway, a gait cycle, a cyclic gesture); the
stream is the sequential **minimum-jerk blend** ``q <- (1 - s) q + s f_k(t)``,
``s = 10 tau^3 - 15 tau^4 + 6 tau^5`` over the segment's transition time.

Feet-flat closure: away from walking, the sagittal hip angle is derived from the knee, the ankle
and the pelvis tilt so that the shank-foot stays flat on the floor:
``hip_flexion = knee_flexion - ankle_dorsiflexion - pelvis_tilt`` (OpenSim signs: ``pelvis_tilt`` is a
rotation about the right-pointing axis, negative = anterior tilt). The sitting pose is solved from
the chair height and the subject's leg segments (:class:`LegGeometry`, measured through FK).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from humar_jax.body.dofs import DOF_NAMES
from humar_jax.synth import actions as A
from humar_jax.synth.sessions import TrialPlan

IDX = {n: i for i, n in enumerate(DOF_NAMES)}
ARM = ("shoulder_flexion", "shoulder_abduction", "shoulder_rotation", "elbow_flexion", "forearm_pronation")


@dataclass(frozen=True)
class LegGeometry:
    """Leg segments of one subject (metres), measured on the body model in the neutral pose."""

    thigh_m: float  # hip -> knee joint centre
    shank_m: float  # knee -> ankle joint centre
    ankle_height_m: float  # ankle joint centre above the lowest foot point
    hip_above_seat_m: float  # hip joint centre above the seat surface when seated
    neutral_trunk_lean_deg: float = 0.0  # forward lean of hip->shoulder centres at q = 0 (negative: behind)

    @staticmethod
    def from_height(height_m: float) -> "LegGeometry":
        """Winter's (2009) segment-length ratios (thigh 0.245 H, shank 0.246 H, ankle 0.039 H)."""
        return LegGeometry(0.245 * height_m, 0.246 * height_m, 0.039 * height_m, 0.055 * height_m)


def min_jerk(tau: np.ndarray) -> np.ndarray:
    """Minimum-jerk profile ``10 tau^3 - 15 tau^4 + 6 tau^5`` on ``tau`` clipped to [0, 1]."""
    x = np.clip(tau, 0.0, 1.0)
    return x**3 * (10.0 - 15.0 * x + 6.0 * x * x)


def sway(rng: np.random.Generator, t: np.ndarray, amp: float, f_lo: float = 0.05, f_hi: float = 0.4, n: int = 3):
    """Smooth zero-mean postural sway: a sum of ``n`` random sinusoids of total amplitude ~``amp``."""
    f = rng.uniform(f_lo, f_hi, n)
    ph = rng.uniform(0, 2 * np.pi, n)
    a = rng.uniform(0.5, 1.0, n)
    a *= amp / np.sqrt(np.sum(a**2) / 2.0)
    return np.sum(a[:, None] * np.sin(2 * np.pi * f[:, None] * t[None] + ph[:, None]), axis=0)


# ---------------------------------------------------------------------------------------------
# Gait: normative sagittal curves (% cycle, deg), right heel strike at 0 (Perry & Burnfield 2010;
# Winter 2009): hip 30 at contact / -10 at terminal stance, knee loading response ~18 and swing
# peak ~60, ankle plantarflexion ~-15 at toe off.
_GAIT_KEYS = {
    "hip_flexion": ((0, 30), (12, 25), (30, 8), (50, -9), (62, 2), (75, 24), (88, 33)),
    "knee_flexion": ((0, 4), (15, 18), (40, 5), (55, 22), (62, 42), (67, 55), (72, 61), (85, 30), (95, 5)),
    "ankle_dorsiflexion": ((0, 0), (8, -6), (30, 6), (48, 10), (58, -9), (63, -13), (70, -3), (85, 1)),
}


def _periodic(keys):
    x = np.array([k[0] for k in keys] + [100.0]) / 100.0
    y = np.array([k[1] for k in keys] + [keys[0][1]], dtype=float)
    return CubicSpline(x, y, bc_type="periodic")


GAIT_CURVES = {k: _periodic(v) for k, v in _GAIT_KEYS.items()}


def gait_pose(phase: np.ndarray, amp: float, swing: float) -> tuple[np.ndarray, np.ndarray]:
    """Joint angles (T, 22) deg and pelvis (T, 3) (tilt, list, rotation) deg at gait ``phase`` (cycles)."""
    T = phase.shape[0]
    q = np.zeros((T, 22))
    for side, off in (("r", 0.0), ("l", 0.5)):
        p = np.mod(phase + off, 1.0)
        q[:, IDX[f"hip_flexion_{side}"]] = 5.0 + amp * (GAIT_CURVES["hip_flexion"](p) - 5.0)
        # swing knee flexion is what clears the foot: it is kept near normative even in slow gait
        q[:, IDX[f"knee_flexion_{side}"]] = (0.8 + 0.2 * amp) * GAIT_CURVES["knee_flexion"](p) + 6.0 * _swing_bump(p)
        q[:, IDX[f"ankle_dorsiflexion_{side}"]] = amp * GAIT_CURVES["ankle_dorsiflexion"](p) + 5.0 * _swing_bump(p)
        q[:, IDX[f"hip_flexion_{side}"]] += 4.0 * _swing_bump(p)
        q[:, IDX[f"hip_adduction_{side}"]] = 4.0 * amp * np.sin(2 * np.pi * p) - 1.0  # adducts in stance
        q[:, IDX[f"hip_rotation_{side}"]] = 3.0 * np.sin(2 * np.pi * (p - 0.1))
        # arm swing: opposite to the ipsilateral leg (deg added to idle arms)
        q[:, IDX[f"shoulder_flexion_{side}"]] = -14.0 * swing * amp * np.cos(2 * np.pi * p)
        q[:, IDX[f"elbow_flexion_{side}"]] = 8.0 + 7.0 * swing * amp * -np.cos(2 * np.pi * p)
    q[:, IDX["lumbar_rotation"]] = -4.0 * amp * np.cos(2 * np.pi * phase)
    q[:, IDX["lumbar_flexion"]] = 2.0 + 1.5 * np.cos(4 * np.pi * phase)
    pelvis = np.stack(
        [
            -2.0 - 1.5 * np.cos(4 * np.pi * (phase - 0.1)),  # tilt: two cycles per stride
            -3.0 * amp * np.sin(2 * np.pi * (phase + 0.05)),  # list: the swing side drops (one cycle)
            5.0 * amp * np.cos(2 * np.pi * phase),  # rotation: right side forward at right contact
        ],
        axis=-1,
    )
    return q, pelvis


def _swing_bump(p: np.ndarray) -> np.ndarray:
    """Smooth 0..1..0 bump over the swing phase (62-100 % of the cycle), peak at mid-swing."""
    x = np.clip((np.mod(p, 1.0) - 0.62) / 0.38, 0.0, 1.0)
    return np.sin(np.pi * x) ** 2


def stride_frequency_hz(height_m: float, tempo: float) -> float:
    """Stride frequency from height (dynamic similarity, f ~ sqrt(g / leg)): ~0.9 Hz at 1.72 m,
    the slow end of self-selected gait (confined walking area)."""
    return 0.88 * np.sqrt(1.72 / height_m) * tempo**0.3


# ---------------------------------------------------------------------------------------------
def _seated_pose(legs: LegGeometry, chair_m: float, shank_tilt_deg: float, tilt_deg: float):
    """(hip, knee, ankle) deg putting the hip joint centre at ``chair + hip_above_seat`` with feet flat."""
    knee_h = legs.ankle_height_m + legs.shank_m * np.cos(np.deg2rad(shank_tilt_deg))
    hip_h = chair_m + legs.hip_above_seat_m
    c = np.clip((hip_h - knee_h) / legs.thigh_m, -0.5, 0.6)
    thigh = np.rad2deg(np.arccos(c))  # thigh angle from the downward vertical
    knee = thigh + shank_tilt_deg
    return thigh - tilt_deg, knee, shank_tilt_deg


def _stand_pose(t: np.ndarray, rng: np.random.Generator, lean0: float):
    """Quiet standing with postural sway: ``(q_deg (T, 22), pelvis_deg (T, 3), walk weight 0)``."""
    T = t.shape[0]
    knee_r = 3.0 + 2.0 * (0.5 + 0.5 * sway(rng, t, 1.0, 0.02, 0.08, 1))
    knee_l = 3.0 + 2.0 * (0.5 - 0.5 * sway(rng, t, 1.0, 0.02, 0.08, 1))
    ankle = 2.0 + sway(rng, t, 0.8)
    tilt = -2.0 + sway(rng, t, 0.8)
    q = np.zeros((T, 22))
    q[:, IDX["lumbar_flexion"]] = -lean0 + sway(rng, t, 1.2)
    q[:, IDX["lumbar_rotation"]] = sway(rng, t, 1.5)
    for s, kn in (("r", knee_r), ("l", knee_l)):
        q[:, IDX[f"knee_flexion_{s}"]] = kn
        q[:, IDX[f"ankle_dorsiflexion_{s}"]] = ankle
        q[:, IDX[f"hip_adduction_{s}"]] = -2.0 + sway(rng, t, 0.6)
        q[:, IDX[f"hip_rotation_{s}"]] = 4.0 + sway(rng, t, 1.0)
    pel = np.stack([tilt, sway(rng, t, 0.8), sway(rng, t, 1.0)], -1)
    return q, pel, 0.0


def _held_posture(t, rng, lean0, knee, ankle, tilt, lumbar, abd, rot, sw=1.0):
    """A held symmetric posture (seat or squat) with sway; degrees; as :func:`_stand_pose`."""
    T = t.shape[0]
    q = np.zeros((T, 22))
    q[:, IDX["lumbar_flexion"]] = lumbar - lean0 + sway(rng, t, sw)
    q[:, IDX["lumbar_rotation"]] = sway(rng, t, sw)
    for s in "rl":
        q[:, IDX[f"knee_flexion_{s}"]] = knee + sway(rng, t, 0.5 * sw)
        q[:, IDX[f"ankle_dorsiflexion_{s}"]] = ankle
        q[:, IDX[f"hip_adduction_{s}"]] = abd + sway(rng, t, 0.5 * sw)
        q[:, IDX[f"hip_rotation_{s}"]] = rot + sway(rng, t, sw)
    pel = np.stack([np.full(T, tilt) + sway(rng, t, 0.5 * sw), sway(rng, t, 0.5), sway(rng, t, 0.5)], -1)
    return q, pel, 0.0


def _sit_pose(t, rng, lean0, legs: LegGeometry, chair_height_m: float):
    shank = rng.uniform(0.0, 12.0)
    tilt = rng.uniform(0.0, 8.0)  # posterior pelvic tilt on a seat
    _, knee, ankle = _seated_pose(legs, chair_height_m, shank, tilt)
    return _held_posture(t, rng, lean0, knee, ankle, tilt, rng.uniform(0.0, 12.0), -rng.uniform(2, 8), rng.uniform(0, 8))


def _squat_pose(t, rng, lean0, amplitude: float):
    a = amplitude * rng.normal(1.0, 0.05)
    knee = np.clip(118.0 * a, 100.0, 130.0)
    ankle = np.clip(28.0 * a, 20.0, 30.0)
    return _held_posture(t, rng, lean0, knee, ankle, -rng.uniform(10, 18), rng.uniform(8.0, 18.0), -rng.uniform(8, 15),
                         rng.uniform(5, 15), 1.5)  # fmt: skip


def _transition_bump(t: np.ndarray, seg, amplitude: float) -> np.ndarray:
    """``(T, 2)`` (lumbar flexion, pelvis tilt) overlay in degrees of a sit/stand/squat transition:
    a squared-sine bump peaking at 40 % of standing up, 60 % of going down."""
    tau = np.clip((t - seg.onset_s) / seg.duration_s, 0.0, 1.0)
    peak = 0.4 if seg.kind == A.STANDING_UP else 0.6
    bump = np.where(tau < peak, np.sin(0.5 * np.pi * tau / peak), np.cos(0.5 * np.pi * (tau - peak) / (1 - peak))) ** 2
    bump *= (tau > 0) & (tau < 1)
    depth = 1.0 if seg.kind != A.SQUATTING_DOWN else 0.5
    return np.stack([depth * 22.0 * amplitude * bump, depth * -14.0 * bump], -1)


def lower_body(plan: TrialPlan, t: np.ndarray, legs: LegGeometry, rng: np.random.Generator):
    """Lower-body stream.

    Returns ``(q_deg (T, 22), pelvis_deg (T, 3), walk_weight (T,), stance_r (T,))``; ``q_deg`` holds
    lumbar, leg coordinates and the arm-swing *increments* of walking (added by :func:`compose`);
    ``stance_r`` is the share of body support on the right foot implied by the gait phase (0.5 in
    double support), meaningful where ``walk_weight`` > 0.
    """
    subj = plan.subject
    T = t.shape[0]
    lean0 = legs.neutral_trunk_lean_deg
    f_stride = stride_frequency_hz(subj.height_m, subj.tempo) * rng.normal(1.0, 0.03)
    q = np.zeros((T, 22))
    pel = np.zeros((T, 3))
    walk_w = np.zeros(T)
    bumps = np.zeros((T, 2))  # (lumbar flexion, pelvis tilt) overlays of sit/stand transitions
    stance = np.full(T, 0.5)
    for k, seg in enumerate(plan.lower):
        if seg.kind in (A.SITTING, A.SQUATTING):  # the held posture continues the one reached by its transition
            continue
        if seg.kind == A.WALKING:
            phase = f_stride * (t - seg.onset_s)
            fq, fp = gait_pose(phase, subj.gait_amplitude * rng.normal(1.0, 0.03), subj.arm_swing)
            fq[:, IDX["lumbar_flexion"]] += -lean0
            fw = 1.0
            # a walking bout owns the stance pattern from its onset on
            stance = np.where(t >= seg.onset_s, stance_share_right(phase), stance)
        elif seg.kind in (A.STANDING, A.STANDING_UP):
            fq, fp, fw = _stand_pose(t, rng, lean0)
        elif seg.kind == A.SITTING_DOWN:
            fq, fp, fw = _sit_pose(t, rng, lean0, legs, plan.chair_height_m)
        else:  # SQUATTING_DOWN
            fq, fp, fw = _squat_pose(t, rng, lean0, subj.amplitude)
        s = min_jerk((t - seg.onset_s) / max(seg.duration_s, 1e-3)) if k else np.ones(T)
        q = (1 - s)[:, None] * q + s[:, None] * fq
        pel = (1 - s)[:, None] * pel + s[:, None] * fp
        walk_w = (1 - s) * walk_w + s * fw
        if seg.kind in (A.STANDING_UP, A.SITTING_DOWN, A.SQUATTING_DOWN):
            bumps += _transition_bump(t, seg, subj.amplitude)
    q[:, IDX["lumbar_flexion"]] += bumps[:, 0]
    pel[:, 0] += bumps[:, 1]
    # feet-flat closure away from walking
    for s in "rl":
        closure = q[:, IDX[f"knee_flexion_{s}"]] - q[:, IDX[f"ankle_dorsiflexion_{s}"]] - pel[:, 0]
        q[:, IDX[f"hip_flexion_{s}"]] = walk_w * q[:, IDX[f"hip_flexion_{s}"]] + (1 - walk_w) * closure
    return q, pel, walk_w, stance


#: End of a foot's stance in the gait cycle: toe off (~62 %) plus the few % in which the
#: plantarflexed toe of this kinematic model is still the lowest point.
STANCE_END = 0.66


def stance_share_right(phase: np.ndarray) -> np.ndarray:
    """Right-foot share of support at gait ``phase`` (cycles): 1 in right single support
    (STANCE_END - 0.5 .. 0.5), 0 in left single support, and a linear weight transfer over each
    double support (0.5 .. STANCE_END: right -> left; 0 .. STANCE_END - 0.5: left -> right)."""
    p = np.mod(phase, 1.0)
    ds = STANCE_END - 0.5
    return np.where(p < ds, p / ds, np.where(p < 0.5, 1.0, np.where(p < STANCE_END, 1.0 - (p - 0.5) / ds, 0.0)))
