"""The generator body of HUMAR-S: a person who differs from the fitting model as real people do.

HUMAR-S must not be rendered by the very model that IK then fits (an inverse crime: IK on the
true markers would recover the true angles exactly). Each subject gets, once per session (fixed
over all their trials), a body drawn around the anthropometric template
(:func:`humar_jax.body.anthropometry.template`) with:

1. **segment lengths and breadths** beyond the table: per segment a relative deviation
   ``N(0, segment_length_sd)`` common to both sides plus ``N(0, segment_asymmetry_sd)`` per side;
   pelvis width / depth and biacromial breadth ``N(0, breadth_sd)``;
2. **joint-centre offsets**: the rotation centres of the hip (``hjc_sd_m`` per axis), knee, ankle,
   shoulder (GH) and elbow (``joint_centre_sd_m`` per axis) move in the parent frame while every
   marker stays where the template puts it in the neutral pose (so the mid-epicondyle, Harrington
   or Rab estimates of the fitting model miss the true centre). Keypoints that stand for a joint
   (hip, knee, ankle, shoulder, elbow) follow the true centre; ``RHJC_study``/``LHJC_study`` are
   the true HJCs (they are virtual markers);
3. **marker placement (palpation) error**: every skin marker moved by ``N(0, palpation_sd_m)`` per
   axis in its segment frame (the HJC markers excepted);
4. **soft-tissue artefact**: each marker moves in its segment frame by ``C_m @ (d - d_ref)``,
   linear in its driving joint angles (Camomilla et al. 2013), coefficients drawn per subject and
   marker from :data:`STA_TABLE`, capped at the table's bound; zero in the standing idle pose
   (the static reference, as Cappozzo et al. 1996 define the artefact);
5. **a two-segment trunk**: lumbar flexion / rotation is split between L5/S1 and a thoraco-lumbar
   joint (``thoracolumbar_height_frac`` of the way from L5/S1 to C7): the upper trunk keeps the
   total rotation (the ground-truth ``lumbar_*`` angles) but its origin moves;
6. **a moving shoulder girdle** (scapulohumeral rhythm): beyond ``rhythm_onset_deg`` of humeral
   elevation the clavicle elevates and retracts about the sternoclavicular joint and the scapula
   rotates upwards about the acromion, so the acromion markers and the GH centre move on the thorax
   (the fitting model has them rigid on the torso).

The ground-truth joint angles are the generator's: the fitting model's 22 coordinates of the
generator's bones (humerothoracic shoulder angles, total lumbar rotation). Effects 1-3 are a rigid
:class:`~humar_jax.body.model.BodyModel` (``GeneratorBody.skeleton``, used for the feet and the
chair); 4-6 are not representable by the fitting model at all. Magnitudes and sources:
``docs/dataset.md``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np

from humar_jax.body import topology as topo
from humar_jax.body.anthropometry import template
from humar_jax.body.dofs import DOF_NAMES
from humar_jax.body.fk import FKResult, forward_kinematics, joint_angles
from humar_jax.body.limits import default_limits_rad
from humar_jax.body.model import BodyModel, make_model
from humar_jax.body.rotations import rot_axis, rot_zxy
from humar_jax.precision import full_f32
from humar_jax.synth.gestures import IDLE_ARM

SEG = topo.SEG
#: STA drivers: the 22 coordinates, then the right and left humeral elevation (rad beyond onset).
DRIVER_NAMES: tuple[str, ...] = DOF_NAMES + ("elevation_r", "elevation_l")
NUM_DRIVERS = len(DRIVER_NAMES)

#: Soft-tissue artefact per marker stem: ((driver stem, per-axis SD of the coefficient in m/rad), ...),
#: cap in m. ``_r``/``_l`` drivers follow the marker's side; "hip_flexion_both" drives pelvis markers
#: by both hips. Sized to Leardini et al. 2005 / Camomilla et al. 2017 (thigh > shank; up to 1-3 cm
#: on the thigh at large flexion, ~1 cm on the shank, a few mm over bony landmarks).
STA_TABLE: dict[str, tuple[tuple[tuple[str, float], ...], float]] = {
    "ASIS": ((("hip_flexion_both", 0.002),), 0.010),
    "PSIS": ((("hip_flexion_both", 0.002),), 0.010),
    "knee": ((("hip_flexion", 0.003), ("knee_flexion", 0.006)), 0.020),
    "mknee": ((("hip_flexion", 0.003), ("knee_flexion", 0.006)), 0.020),
    "thigh": ((("hip_flexion", 0.006), ("hip_adduction", 0.004), ("hip_rotation", 0.004), ("knee_flexion", 0.006)), 0.025),
    "ankle": ((("knee_flexion", 0.0015), ("ankle_dorsiflexion", 0.002)), 0.008),
    "mankle": ((("knee_flexion", 0.0015), ("ankle_dorsiflexion", 0.002)), 0.008),
    "sh": ((("knee_flexion", 0.004), ("ankle_dorsiflexion", 0.003)), 0.015),
    "foot": ((("ankle_dorsiflexion", 0.0015),), 0.005),
    "C7": ((("lumbar_flexion", 0.003),), 0.010),
    "shoulder": ((("elevation", 0.005),), 0.015),
    "elbow": ((("shoulder_rotation", 0.003), ("elbow_flexion", 0.003)), 0.010),
    "wrist": ((("forearm_pronation", 0.002), ("elbow_flexion", 0.0015)), 0.008),
}  # fmt: skip


def sta_stem(marker: str) -> str | None:
    """The :data:`STA_TABLE` row of a marker name (None for the virtual HJC markers)."""
    if "HJC" in marker:
        return None
    core = marker.split("_study")[0].split(".", 1)[-1].split("_", 1)[-1]  # r.ASIS -> ASIS, r_thigh1 -> thigh1
    if core.startswith(("thigh", "sh")) and core[-1].isdigit():
        return core.rstrip("0123456789")
    if core in ("toe", "calc", "5meta"):
        return "foot"
    if core in ("lelbow", "melbow"):
        return "elbow"
    if core in ("lwrist", "mwrist"):
        return "wrist"
    return core


@dataclass(frozen=True)
class GeneratorBodyConfig:
    """Spread of the generator body around the template (SDs; lengths in m, angles in deg)."""

    segment_length_sd: float = 0.04  # relative, per segment, common to both sides
    segment_asymmetry_sd: float = 0.01  # relative, per side
    breadth_sd: float = 0.04  # relative: pelvis width, pelvis depth, biacromial breadth
    hjc_sd_m: float = 0.008  # per axis (3D RMS 1.4 cm)
    joint_centre_sd_m: float = 0.006  # knee, ankle, GH, elbow; per axis (3D RMS 1.0 cm)
    palpation_sd_m: float = 0.004  # per axis (3D RMS 6.9 mm), fixed per subject and marker
    sta_scale: float = 1.0  # multiplies every STA_TABLE SD (0: no soft-tissue artefact)
    trunk_lower_share: tuple[float, float] = (0.6, 0.25)  # share of lumbar (flexion, rotation) at L5/S1
    thoracolumbar_height_frac: float = 0.35  # T12/L1 along L5/S1 -> C7
    rhythm_onset_deg: float = 20.0  # humeral elevation where the shoulder girdle starts to move
    clavicle_elevation_gain: float = 0.10  # rad of clavicle elevation per rad of humeral elevation
    clavicle_retraction_gain: float = 0.15  # rad of clavicle retraction per rad of elevation
    scapula_upward_gain: float = 1.0 / 3.0  # scapular upward rotation per rad of elevation (2:1 rhythm)
    rhythm_sd: float = 0.3  # relative per-subject spread of the three gains

    def validate(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if any(x < 0 for x in np.atleast_1d(v)):
                raise ValueError(f"GeneratorBodyConfig.{f.name} must be >= 0 (got {v})")


def default_config() -> GeneratorBodyConfig:
    return GeneratorBodyConfig()


def exact_config() -> GeneratorBodyConfig:
    """No perturbation: the generator is the fitting model (the inverse crime, for reference tests)."""
    return GeneratorBodyConfig(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, (1.0, 1.0), 0.35, 20.0, 0.0, 0.0, 0.0, 0.0)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class GeneratorBody:
    """One subject's generator body (all arrays).

    Attributes:
        skeleton: rigid part (lengths, joint centres, misplaced markers) as a fitting-model pytree.
        sta_coef_m: ``(43, D, 3)`` marker displacement in its segment frame per unit driver (m/rad).
        sta_cap_m: ``(43,)`` bound of each marker's displacement.
        driver_ref: ``(D,)`` driver values of the reference (standing idle) pose.
        thoracolumbar_m: ``(3,)`` T12/L1 centre in the torso frame (origin L5/S1).
        trunk_lower_share: ``(3,)`` share of the lumbar (Z, X, Y) rotation taken at L5/S1.
        sc_joint_m: ``(2, 3)`` sternoclavicular pivots (right, left) in the torso frame.
        acromion_m: ``(2, 3)`` acromion markers (right, left) in the torso frame (scapula pivot).
        girdle_gain: ``(2, 3)`` (clavicle elevation, retraction, scapular upward rotation) per rad.
        rhythm_onset_rad: ``()``.
    """

    skeleton: BodyModel
    sta_coef_m: jax.Array
    sta_cap_m: jax.Array
    driver_ref: jax.Array
    thoracolumbar_m: jax.Array
    trunk_lower_share: jax.Array
    sc_joint_m: jax.Array
    acromion_m: jax.Array
    girdle_gain: jax.Array
    rhythm_onset_rad: jax.Array


_CHILD = {s: [c for c, p in enumerate(topo.SEGMENT_PARENTS) if p == s] for s in range(topo.NUM_SEGMENTS)}


def _scale_segment(a: dict, s: int, diag) -> None:
    d = np.asarray(diag, np.float64)
    a["marker_local_m"][topo.MARKER_SEGMENT == s] *= d
    a["keypoint_local_m"][topo.KEYPOINT_SEGMENT == s] *= d
    a["joint_local_m"][topo.JOINT_SEGMENT == s] *= d
    a["segment_com_local_m"][s] *= d
    for c in _CHILD[s]:
        a["joint_offset_m"][c] *= d


def _move_centre(a: dict, c: int, delta, follow_kp: tuple[str, ...], follow_mk: tuple[str, ...] = ()) -> None:
    """Move segment ``c``'s rotation centre by ``delta`` (parent frame = child frame in the neutral
    pose) keeping the neutral position of every child point; ``follow_*`` points of the parent
    (the keypoints / virtual markers that stand for this joint) move with the centre."""
    delta = np.asarray(delta, np.float64)
    a["joint_offset_m"][c] += delta
    a["marker_local_m"][topo.MARKER_SEGMENT == c] -= delta
    a["keypoint_local_m"][topo.KEYPOINT_SEGMENT == c] -= delta
    distal = np.array([topo.JOINT_SEGMENT[i] == c and n.startswith("wrist") for i, n in enumerate(topo.JOINT_NAMES)])
    a["joint_local_m"][distal] -= delta
    a["segment_com_local_m"][c] -= delta
    for g in _CHILD[c]:
        a["joint_offset_m"][g] -= delta
    for n in follow_kp:
        a["keypoint_local_m"][topo.KEYPOINT_NAMES.index(n)] += delta
    for n in follow_mk:
        a["marker_local_m"][topo.marker_index(n)] += delta


def _sides():
    return (("r", "R", "r", 1.0), ("l", "L", "L", -1.0))


def sample_body(height_m: float, mass_kg: float, config: GeneratorBodyConfig, rng: np.random.Generator):
    """Draw one subject's generator body. Returns ``(GeneratorBody, summary)``; ``summary`` holds the
    drawn segment factors and joint-centre offsets (plain floats, for the manifest)."""
    config.validate()
    H = float(height_m)
    a = {k: np.array(v, np.float64) for k, v in template(H, mass_kg).items()}
    sd, asym = config.segment_length_sd, config.segment_asymmetry_sd
    lengths = {}
    for name in ("thigh", "shank", "upper_arm", "forearm", "foot", "trunk"):
        common = rng.normal(0.0, sd)
        lengths[name] = [1.0 + common + rng.normal(0.0, asym) for _ in range(1 if name == "trunk" else 2)]
    breadth = {n: 1.0 + rng.normal(0.0, config.breadth_sd) for n in ("pelvis_width", "pelvis_depth", "biacromial")}
    _scale_segment(a, SEG["pelvis"], (breadth["pelvis_depth"], 1.0, breadth["pelvis_width"]))
    _scale_segment(a, SEG["torso"], (1.0, lengths["trunk"][0], breadth["biacromial"]))
    for k, (s, *_r) in enumerate(_sides()):
        for seg, name, axis in (("femur", "thigh", 1), ("tibia", "shank", 1), ("humerus", "upper_arm", 1),
                                ("forearm", "forearm", 1), ("foot", "foot", 0)):  # fmt: skip
            diag = np.ones(3)
            diag[axis] = lengths[name][k]
            if seg == "foot":
                diag[2] = lengths[name][k]
            _scale_segment(a, SEG[f"{seg}_{s}"], diag)
    offsets = {}
    for s, S, _m, _sign in _sides():
        for seg, sdv, kp, mk in (
            ("femur", config.hjc_sd_m, (f"{S}Hip",), (f"{S}HJC_study",)),
            ("tibia", config.joint_centre_sd_m, (f"{S}Knee",), ()),
            ("foot", config.joint_centre_sd_m, (f"{S}Ankle",), ()),
            ("humerus", config.joint_centre_sd_m, (f"{S}Shoulder",), ()),
            ("forearm", config.joint_centre_sd_m, (f"{S}Elbow",), ()),
        ):
            delta = rng.normal(0.0, sdv, 3)
            offsets[f"{seg}_{s}"] = delta
            _move_centre(a, SEG[f"{seg}_{s}"], delta, kp, mk)
    a["keypoint_local_m"][topo.KEYPOINT_NAMES.index("Hip")] += 0.5 * (offsets["femur_r"] + offsets["femur_l"])
    virtual = np.array(["HJC" in n for n in topo.MARKER_NAMES])
    palpation = rng.normal(0.0, config.palpation_sd_m, (int((~virtual).sum()), 3))
    a["marker_local_m"][~virtual] += palpation
    a["q_limits_rad"] = default_limits_rad()
    a["height_m"], a["mass_kg"] = np.float64(H), np.float64(mass_kg)
    skeleton = make_model(a)
    coef, cap = _sta_coefficients(config, rng)
    torso_mk = a["marker_local_m"]
    acr = np.stack([torso_mk[topo.marker_index("r_shoulder_study")], torso_mk[topo.marker_index("L_shoulder_study")]])
    c7 = torso_mk[topo.marker_index("C7_study")]
    top = 0.5 * (c7 + 0.5 * (acr[0] + acr[1]))
    sc = acr + np.array([0.025 * H, -0.020 * H, 0.0]) - np.array([[0, 0, 1], [0, 0, -1]]) * (np.abs(acr[:, 2:3]) - 0.015 * H)
    gains = np.array([config.clavicle_elevation_gain, config.clavicle_retraction_gain, config.scapula_upward_gain])
    gains = gains * np.clip(1.0 + rng.normal(0.0, config.rhythm_sd, (2, 3)), 0.2, 2.0)
    ref = np.zeros(NUM_DRIVERS)
    for s in "rl":
        for j, n in enumerate(("shoulder_flexion", "shoulder_abduction", "shoulder_rotation", "elbow_flexion", "forearm_pronation")):
            ref[DOF_NAMES.index(f"{n}_{s}")] = np.deg2rad(IDLE_ARM[j])
    share = config.trunk_lower_share
    body = GeneratorBody(
        skeleton=skeleton, sta_coef_m=jnp.asarray(coef, jnp.float32), sta_cap_m=jnp.asarray(cap, jnp.float32),
        driver_ref=jnp.asarray(ref, jnp.float32),
        thoracolumbar_m=jnp.asarray(config.thoracolumbar_height_frac * top, jnp.float32),
        trunk_lower_share=jnp.asarray([share[0], share[0], share[1]], jnp.float32),
        sc_joint_m=jnp.asarray(sc, jnp.float32), acromion_m=jnp.asarray(acr, jnp.float32),
        girdle_gain=jnp.asarray(gains, jnp.float32),
        rhythm_onset_rad=jnp.asarray(np.deg2rad(config.rhythm_onset_deg), jnp.float32),
    )  # fmt: skip
    summary = dict(
        length_factor={k: [round(float(x), 4) for x in v] for k, v in lengths.items()},
        breadth_factor={k: round(float(v), 4) for k, v in breadth.items()},
        joint_centre_offset_mm={k: [round(float(x) * 1e3, 2) for x in v] for k, v in offsets.items()},
        palpation_error_mm_rms=round(float(np.sqrt(np.mean(np.sum(palpation**2, axis=-1)))) * 1e3, 2),
        girdle_gain=np.round(gains, 4).tolist(),
    )  # fmt: skip
    return body, summary


def _sta_coefficients(config: GeneratorBodyConfig, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    coef = np.zeros((topo.NUM_MARKERS, NUM_DRIVERS, 3))
    cap = np.zeros(topo.NUM_MARKERS)
    for m, name in enumerate(topo.MARKER_NAMES):
        stem = sta_stem(name)
        if stem is None:
            continue
        side = "r" if name.startswith(("r", "R")) else "l"
        rows, cap[m] = STA_TABLE[stem]
        for driver, sd in rows:
            names = ["hip_flexion_r", "hip_flexion_l"] if driver == "hip_flexion_both" else (
                [driver] if driver in DRIVER_NAMES else [f"{driver}_{side}"])
            for dn in names:
                coef[m, DRIVER_NAMES.index(dn)] = rng.normal(0.0, sd * config.sta_scale, 3)
    return coef, cap


def humeral_elevation_rad(R_torso_humerus: jax.Array) -> jax.Array:
    """``(...)`` angle between the humerus long axis and the thorax's long axis (0 with the arm
    hanging: both segment ``Y`` axes point up)."""
    c = jnp.clip(R_torso_humerus[..., 1, 1], -1.0, 1.0)
    return jnp.arccos(c)


_TORSO_TREE = np.array([s in (SEG["torso"], SEG["humerus_r"], SEG["forearm_r"], SEG["humerus_l"], SEG["forearm_l"])
                        for s in range(topo.NUM_SEGMENTS)])  # fmt: skip
_ARM = {0: np.array([SEG["humerus_r"], SEG["forearm_r"]]), 1: np.array([SEG["humerus_l"], SEG["forearm_l"]])}
_ACR_MK = np.array([topo.marker_index("r_shoulder_study"), topo.marker_index("L_shoulder_study")])
_GH_KP = np.array([topo.KEYPOINT_NAMES.index("RShoulder"), topo.KEYPOINT_NAMES.index("LShoulder")])


@full_f32
def generator_fk(body: GeneratorBody, root: jax.Array, q_rad: jax.Array) -> FKResult:
    """The generator's segment poses, joint centres, (skin) markers and keypoints for one pose.

    ``root (6,)`` OpenSim pelvis coordinates, ``q_rad (22,)`` the ground-truth angles. Rigid FK of
    ``body.skeleton``, then the two-segment trunk, the shoulder girdle and the soft-tissue artefact.
    """
    fk = forward_kinematics(body.skeleton, root, q_rad)
    R, dtype = fk.R_world_segment, fk.R_world_segment.dtype
    ang = joint_angles(body.skeleton, q_rad)
    t = SEG["torso"]
    R_full = rot_zxy(ang[t, 0], ang[t, 1], ang[t, 2])
    a_low = body.trunk_lower_share.astype(dtype) * ang[t]
    R_low = rot_zxy(a_low[0], a_low[1], a_low[2])
    d_trunk = R[0] @ ((R_low - R_full) @ body.thoracolumbar_m.astype(dtype))
    seg_shift = jnp.where(_TORSO_TREE[:, None], d_trunk, 0.0)  # (S, 3)
    R_torso = R[t]
    elev, d_gh, d_acr = [], [], []
    for k, sgn in ((0, 1.0), (1, -1.0)):
        R_th = R_torso.T @ R[_ARM[k][0]]
        e = jnp.maximum(humeral_elevation_rad(R_th) - body.rhythm_onset_rad.astype(dtype), 0.0)
        g = body.girdle_gain[k].astype(dtype) * e
        R_cl = rot_axis(0, -sgn * g[0]) @ rot_axis(1, -sgn * g[1])  # clavicle elevation, retraction
        R_up = rot_axis(0, -sgn * g[2])  # scapular upward rotation about the acromion
        c, acr = body.sc_joint_m[k].astype(dtype), body.acromion_m[k].astype(dtype)
        gh = body.skeleton.joint_offset_m[_ARM[k][0]].astype(dtype)
        acr_new = c + R_cl @ (acr - c)
        gh_new = acr_new + R_cl @ (R_up @ (gh - acr))
        d_acr.append(R_torso @ (acr_new - acr))
        d_gh.append(R_torso @ (gh_new - gh))
        elev.append(e)
        seg_shift = seg_shift.at[_ARM[k]].add(d_gh[-1])
    d_acr, d_gh = jnp.stack(d_acr), jnp.stack(d_gh)
    mk = fk.markers_world_m + seg_shift[topo.MARKER_SEGMENT]
    mk = mk.at[_ACR_MK].add(d_acr)
    kp = fk.keypoints_world_m + seg_shift[topo.KEYPOINT_SEGMENT]
    kp = kp.at[_GH_KP].add(d_gh)
    # soft-tissue artefact, in each marker's segment frame
    drivers = jnp.concatenate([q_rad.astype(dtype), jnp.stack(elev)]) - body.driver_ref.astype(dtype)
    d_loc = jnp.einsum("mdk,d->mk", body.sta_coef_m.astype(dtype), drivers)
    norm = jnp.sqrt(jnp.sum(d_loc**2, axis=-1) + 1e-18)
    d_loc = d_loc * jnp.minimum(1.0, body.sta_cap_m.astype(dtype) / norm)[:, None]
    mk = mk + jnp.einsum("mij,mj->mi", R[topo.MARKER_SEGMENT], d_loc)
    origin_shift = seg_shift.at[t].set(0.0)  # L5/S1 itself stays; the upper trunk moves
    return FKResult(
        R_world_segment=R,
        p_world_segment_m=fk.p_world_segment_m + origin_shift,
        joint_centres_world_m=fk.joint_centres_world_m + origin_shift[topo.JOINT_SEGMENT],
        markers_world_m=mk,
        keypoints_world_m=kp,
    )


#: Jitted generator FK over a leading frame axis: ``root (T, 6)``, ``q_rad (T, 22)``.
generator_fk_batch = jax.jit(jax.vmap(generator_fk, in_axes=(None, 0, 0)))


def subject_rng(seed: int, subject: int) -> np.random.Generator:
    """The generator body's random stream: one per subject, shared by all their trials."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), 7100, int(subject)]))


def subject_body(subject, config: GeneratorBodyConfig, seed: int):
    """``(GeneratorBody, summary)`` of a :class:`~humar_jax.synth.sessions.Subject` (deterministic)."""
    return sample_body(subject.height_m, subject.mass_kg, config, subject_rng(seed, subject.index))
