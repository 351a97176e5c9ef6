"""The fused step's configuration, parameters, state and per-frame output (pytrees), and how to
build them: :func:`make_config`, :func:`make_params`, :func:`init_state`.

* :class:`FusedConfig` (static, hashable): frame rate, triangulation / consistency / IK settings,
  the calibration window, the recogniser's static description (per label group: its model config,
  its input columns, the decimation to its rate) and the vote buffer. Changing it recompiles.
* :class:`FusedParams` (traced, shared by every stream): the camera rig, the augmenter, the IK
  marker weights and, per group, the recogniser's parameters and input normalisation.
* :class:`PipelineState` (traced, one per stream): every carry of the chain. The triangulation's
  swap / gate history, the augmenter's LSTM state, the subject's body model (the template for the
  stated height until calibrated), the IK warm start, the calibration buffer, per group the
  recogniser's window ring buffer, its last probabilities and the vote buffer, and the running
  reference of the pelvis-relative inputs.
* :class:`FrameOutput`: what one frame gives (3D keypoints, markers, q, probabilities, voted
  labels, quality flags).

Quality flags are the bits of :data:`humar_jax.io.udp.FLAGS` (the UDP datagram carries them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import jax
import jax.numpy as jnp
import numpy as np

from humar_jax import consistency as CONS
from humar_jax import triangulation as TRI
from humar_jax.augmenter import stream as AUG
from humar_jax.body.dofs import NUM_DOFS
from humar_jax.body.model import MARKER_NAMES, BodyModel, default_model
from humar_jax.errors import ConfigError
from humar_jax.ik import solve as IK
from humar_jax.io.udp import FLAGS
from humar_jax.recognition.features import PELVIS_REL, REFERENCE_S
from humar_jax.skeletons import HALPE26
from humar_jax.validate import check_rate_hz, check_subject

FLAG_BITS = {name: bit for bit, name in FLAGS.items()}
#: Input kinds of a recogniser checkpoint the fused step computes in-step.
FUSED_INPUTS = ("angles", "jcp", "markers")


@dataclass(frozen=True)
class GroupSpec:
    """One label group's static part: name, model config, input kind and columns, class count, and
    the layout of its parameters (``param_tree``, ``param_shapes``: they travel as one flat vector,
    see :func:`unflatten_params`)."""

    name: str
    model: object  # humar_jax.recognition.model.ModelConfig (frozen, hashable)
    columns: tuple[int, ...]  # indices into q_rad (angles) or the flattened points (jcp, markers)
    num_classes: int
    param_tree: object = None  # jax PyTreeDef (hashable)
    param_shapes: tuple[tuple[int, ...], ...] = ()


def flatten_params(params) -> tuple[jax.Array, object, tuple[tuple[int, ...], ...]]:
    """A model's parameter pytree -> ``(flat float32 vector, treedef, leaf shapes)``.

    Why flat: XLA on the CPU pays about 2 us per buffer that enters a conditional, every call, and
    the recogniser's 71 leaves per group sat in a ``lax.cond`` taken one frame in three: measured
    0.18 ms per group per untaken branch with the pytree, 0.04 ms with one vector (and the model
    itself 0.33 -> 0.17 ms)."""
    leaves, tree = jax.tree.flatten(params)
    flat = jnp.concatenate([jnp.ravel(jnp.asarray(a, jnp.float32)) for a in leaves])
    return flat, tree, tuple(tuple(int(d) for d in np.shape(a)) for a in leaves)


def unflatten_params(flat, spec: GroupSpec):
    """Inverse of :func:`flatten_params` (traceable: static slices)."""
    out, i = [], 0
    for shape in spec.param_shapes:
        n = int(np.prod(shape, dtype=np.int64))
        out.append(flat[i:i + n].reshape(shape))
        i += n
    return jax.tree.unflatten(spec.param_tree, out)


@dataclass(frozen=True)
class FusedConfig:
    """Static settings of the fused step (hashable: a jit static argument).

    Attributes:
        rate_hz: camera frame rate (the augmenter plans its LSTM sub-steps from it).
        calibration_frames: frames of the standing start the subject is calibrated on.
        input_kind: the recogniser's input (:data:`FUSED_INPUTS`); ``groups``: one per label group.
        decimation: camera frames per recogniser frame (``rate_hz / recogniser rate``, an integer).
        vote_frames: recogniser frames in the vote buffer (the paper: 2 s); ``vote_threshold``: the
            fraction of them a label must fill (the paper: 0.5).
        max_ik_rms_m: above this IK residual the frame is flagged ``ik_not_converged``.
        pelvis_ref_frames: calibrated frames whose pelvis orientations make the reference of the
            pelvis-relative inputs (:func:`humar_jax.recognition.features.relative_pelvis`'s first
            1.5 s); ``pelvis_rel``: whether the recogniser takes them (computed in the step only then).
    """

    rate_hz: float
    triangulation: TRI.TriangulationConfig = field(default_factory=TRI.default_config)
    consistency: CONS.ConsistencyConfig = field(default_factory=CONS.ConsistencyConfig)
    ik: IK.IKConfig = field(default_factory=IK.default_config)
    calibration_frames: int = 45
    input_kind: str = "angles"
    groups: tuple[GroupSpec, ...] = ()
    window: int = 20
    decimation: int = 1
    vote_frames: int = 20
    vote_threshold: float = 0.5
    max_ik_rms_m: float = 0.08
    pelvis_ref_frames: int = 45
    pelvis_rel: bool = False

    @property
    def layout(self) -> CONS.Layout:
        return CONS.layout(HALPE26.names)

    @property
    def bone_frames(self) -> int:
        return CONS.bone_window_frames(self.consistency, self.rate_hz)


@jax.tree_util.register_dataclass
@dataclass(frozen=True)
class GroupParams:
    """One group's traced parameters: ``params`` the model's as one flat vector
    (:func:`flatten_params`), ``mean``/``std`` its input normalisation."""

    params: jax.Array
    mean: jax.Array
    std: jax.Array


@jax.tree_util.register_dataclass
@dataclass(frozen=True)
class FusedParams:
    """Traced parameters shared by every stream (see the module docstring)."""

    rig: object  # humar_jax.camera.model.CameraRig
    aug: object  # humar_jax.augmenter.net.Augmenter
    ik_weights: jax.Array  # (43,)
    groups: tuple[GroupParams, ...]


@jax.tree_util.register_dataclass
@dataclass(frozen=True)
class PipelineState:
    """One stream's carry (leaves gain a leading stream axis under ``vmap``).

    Attributes:
        tri: :class:`humar_jax.consistency.StreamState`; aug: the augmenter's ``StreamState``.
        body: the subject's :class:`BodyModel`; height_m, mass_kg: ``()``.
        x_ik: ``(28,)`` the IK warm start (root 6 + q 22).
        calibrated: ``()`` bool; calib_markers_m ``(N, 43, 3)``, calib_ok ``(N,)``: the ring
            buffer of the last ``N`` frames' markers and whether each could be calibrated on;
            calib_count: ``()`` frames pushed.
        rec_x: per group ``(W, F)``, the normalised recogniser window (oldest first);
            rec_count: ``()`` recogniser frames pushed; tick: ``()`` camera frames since calibration.
        probs: per group ``(C,)``, the last recogniser probabilities; votes: per group the
            :class:`~humar_jax.recognition.vote.VoteState`.
        pelvis_ref_sum: ``(3, 3)`` the sum of the pelvis rotations of the reference frames so far,
            pelvis_ref_n: ``()`` their count (the pelvis-relative inputs' reference: their chordal mean).
    """

    tri: object
    aug: object
    body: BodyModel
    height_m: jax.Array
    mass_kg: jax.Array
    x_ik: jax.Array
    calibrated: jax.Array
    calib_markers_m: jax.Array
    calib_ok: jax.Array
    calib_count: jax.Array
    rec_x: tuple
    rec_count: jax.Array
    tick: jax.Array
    probs: tuple
    votes: tuple
    pelvis_ref_sum: jax.Array
    pelvis_ref_n: jax.Array


@jax.tree_util.register_dataclass
@dataclass(frozen=True)
class FrameOutput:
    """One frame's results (a leading time axis from a scan, a stream axis from vmap).

    Attributes:
        kp_world_m: ``(26, 3)`` triangulated HALPE26 keypoints (NaN: rejected or missing);
            kp_valid ``(26,)``; kp_rejected ``(26,)`` by the jump or bone gate; reproj_px ``(26,)`` mean
            reprojection error over the views used (NaN where not triangulated); swapped ``(V, 3)``: the (view, face/arms/legs) labellings exchanged.
        markers_world_m: ``(43, 3)`` augmented markers (``MARKER_NAMES``); aug_valid ``(2,)``.
        q_rad: ``(22,)``, root: ``(6,)``, ik_rms_m: ``()`` (NaN while calibrating).
        probs: per group ``(C,)``; frame_label ``(G,)`` (arg-max, -1 none); label ``(G,)`` the
            voted (confirmed) label, -1 none.
        flags: ``()`` int32, bits of :data:`humar_jax.io.udp.FLAGS`.
        pelvis_rel_rad: ``(3,)`` the pelvis orientation relative to the reference (tilt, list,
            rotation; NaN unless the recogniser takes it and the stream is calibrated).
    """

    kp_world_m: jax.Array
    kp_valid: jax.Array
    kp_rejected: jax.Array
    reproj_px: jax.Array
    swapped: jax.Array
    markers_world_m: jax.Array
    aug_valid: jax.Array
    q_rad: jax.Array
    root: jax.Array
    ik_rms_m: jax.Array
    probs: tuple
    frame_label: jax.Array
    label: jax.Array
    flags: jax.Array
    pelvis_rel_rad: jax.Array


def _group_specs(rec) -> tuple[tuple[GroupSpec, ...], tuple[GroupParams, ...]]:
    from humar_jax.body.dofs import dof_indices

    specs, params = [], []
    for g in rec.spec.groups:
        m = rec.model(g.name)
        if rec.input_kind == "angles":  # the step's angle vector: q (22) then the pelvis-relative 3
            cols = tuple(NUM_DOFS + PELVIS_REL.index(n) if n in PELVIS_REL else int(dof_indices([n])[0])
                         for n in g.angle_inputs)
        else:
            n = len(HALPE26.names) if rec.input_kind == "jcp" else len(MARKER_NAMES)
            cols = tuple(range(3 * n))
        if len(cols) != m.config.num_inputs:
            raise ConfigError(f"group {g.name!r}: the checkpoint's model takes {m.config.num_inputs} inputs, "
                              f"the {rec.input_kind!r} input gives {len(cols)}")
        flat, tree, shapes = flatten_params(m.params)
        specs.append(GroupSpec(g.name, m.config, cols, int(m.config.num_classes), tree, shapes))
        params.append(GroupParams(flat, jnp.asarray(m.norm.mean), jnp.asarray(m.norm.std)))
    return tuple(specs), tuple(params)


def make_config(rec, rate_hz: float, *, calibration_s: float = 1.5, vote_s: float = 2.0, vote_threshold: float = 0.5,
                triangulation: TRI.TriangulationConfig | None = None,
                consistency: CONS.ConsistencyConfig | None = None, ik: IK.IKConfig | None = None,
                max_ik_rms_m: float = 0.08) -> FusedConfig:
    """The static config for recogniser checkpoint ``rec`` on cameras at ``rate_hz``.

    Raises ``ConfigError`` for a rate that is not an integer multiple of the recogniser's (the
    window must span the duration it was trained on), an input kind the step cannot compute, or
    out-of-range settings.
    """

    rate_hz = check_rate_hz("the camera frame rate", rate_hz)
    if rec.input_kind not in FUSED_INPUTS:
        raise ConfigError(f"the recogniser takes {rec.input_kind!r} inputs; the fused step computes "
                          f"{', '.join(FUSED_INPUTS)}")
    ratio = rate_hz / rec.rate_hz
    dec = int(round(ratio))
    if dec < 1 or abs(ratio - dec) > 1e-6:
        raise ConfigError(f"the cameras run at {rate_hz:g} Hz and the recogniser at {rec.rate_hz:g} Hz: the camera "
                          "rate must be an integer multiple of it")
    if not 0.0 <= vote_threshold < 1.0:
        raise ConfigError(f"the vote threshold is a fraction in [0, 1), got {vote_threshold}")
    if not 0.1 <= calibration_s <= 30.0:
        raise ConfigError(f"the calibration window must be 0.1-30 s, got {calibration_s}")
    if not 0.0 < vote_s <= 60.0:
        raise ConfigError(f"the vote buffer must be 0-60 s long, got {vote_s}")
    specs, _ = _group_specs(rec)
    pelvis_rel = rec.input_kind == "angles" and any(n in PELVIS_REL for g in rec.spec.groups for n in g.angle_inputs)
    return FusedConfig(
        rate_hz=rate_hz, triangulation=triangulation or TRI.default_config(),
        consistency=consistency or CONS.ConsistencyConfig(), ik=ik or IK.default_config(),
        calibration_frames=max(2, int(round(calibration_s * rate_hz))), input_kind=rec.input_kind, groups=specs,
        window=int(rec.window), decimation=dec, vote_frames=max(1, int(round(vote_s * rec.rate_hz))),
        vote_threshold=float(vote_threshold), max_ik_rms_m=float(max_ik_rms_m),
        pelvis_ref_frames=max(1, math.ceil(REFERENCE_S * rate_hz - 1e-9)), pelvis_rel=pelvis_rel,
    )  # fmt: skip


def make_params(rec, rig, aug, ik_weights=None) -> FusedParams:
    """The shared parameters: camera ``rig`` (its views in the keypoints' order), augmenter ``aug``,
    checkpoint ``rec`` and the IK marker weights (default OpenCap's)."""
    _, groups = _group_specs(rec)
    w = IK.opencap_marker_weights() if ik_weights is None else np.asarray(ik_weights, np.float32)
    return FusedParams(rig=rig, aug=aug, ik_weights=jnp.asarray(w, jnp.float32), groups=groups)


def init_state(params: FusedParams, config: FusedConfig, height_m: float, mass_kg: float,
               body: BodyModel | None = None) -> PipelineState:
    """A fresh stream of a subject of stated stature and mass: uncalibrated (the template body)
    unless a calibrated ``body`` is given (then :func:`humar_jax.pipeline.fused.calibrate` is not
    needed, but the IK warm start is the rest pose: see ``fused.start_ik``)."""
    from humar_jax.recognition.vote import vote_init

    check_subject(height_m, mass_kg)
    tri = CONS.initial_state(config.layout, config.bone_frames)
    aug = AUG.init_state(params.aug, (), rate_hz=config.rate_hz)
    calibrated = body is not None
    body = default_model(float(height_m), float(mass_kg)) if body is None else body
    n = config.calibration_frames
    return PipelineState(
        tri=tri, aug=aug, body=body, height_m=jnp.float32(height_m), mass_kg=jnp.float32(mass_kg),
        x_ik=jnp.zeros(IK.NUM_UNKNOWNS, jnp.float32), calibrated=jnp.asarray(calibrated),
        calib_markers_m=jnp.full((n, len(MARKER_NAMES), 3), jnp.nan, jnp.float32), calib_ok=jnp.zeros(n, bool),
        calib_count=jnp.int32(0),
        rec_x=tuple(jnp.zeros((config.window, len(g.columns)), jnp.float32) for g in config.groups),
        rec_count=jnp.int32(0), tick=jnp.int32(0),
        probs=tuple(jnp.full((g.num_classes,), jnp.nan, jnp.float32) for g in config.groups),
        votes=tuple(vote_init(config.vote_frames) for _ in config.groups),
        pelvis_ref_sum=jnp.zeros((3, 3), jnp.float32), pelvis_ref_n=jnp.int32(0),
    )  # fmt: skip


def stack_states(states: list[PipelineState]) -> PipelineState:
    """``S`` streams' states -> one state with leaves ``(S, ...)`` (for the vmapped step)."""
    return jax.tree.map(lambda *a: jnp.stack([jnp.asarray(x) for x in a]), *states)


def unstack(tree, i: int):
    """Stream ``i`` of a stacked pytree."""
    return jax.tree.map(lambda a: a[i], tree)
