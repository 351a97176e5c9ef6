"""Everything after the 2D detector in ONE jitted step: triangulate -> augment -> IK -> recognise.

``step(params, state, uv_px (V, 26, 2), conf (V, 26), dt_s, config) -> (state, FrameOutput)`` is
one ``jax.jit`` with no host callback (``tests/test_fused.py`` inspects the lowered program):

1. triangulation with left/right swap repair and the jump / bone gates
   (:func:`humar_jax.consistency.stream_step`);
2. the LSTM marker augmenter, one streaming step at the camera rate
   (:func:`humar_jax.augmenter.stream.step_kernel`);
3. until the subject is calibrated, the frame's markers go into the calibration ring buffer
   (flag ``calibrating``); once calibrated, warm-started IK (:func:`humar_jax.ik.solve.solve_frame`);
4. every ``decimation``-th calibrated frame, per label group, the recogniser's inputs are
   normalised and pushed into its window (the first push fills the whole window, as training pads
   a trial with its first frame), the model labels the window's last frame, and the vote buffer
   (:func:`humar_jax.recognition.vote.vote_step`) confirms labels; between recogniser frames the
   last probabilities and labels are held.

Calibration itself (the median standing window, the plausibility checks, the IK's multi-start
first pose) is NumPy and runs once per subject on the host: :func:`calibrate` after the
``calibration_frames`` of the standing start (the paper's subject stands still first), retried as
more frames arrive when the window does not calibrate (someone walking in).

Drivers: :func:`step_streams` is the step vmapped over independent streams (one rig, one
recogniser, a body per stream); :func:`run_sequence` scans a whole recording: it first runs the
step over the calibration search range, calibrates exactly as the stage-by-stage path
(:func:`humar_jax.pipeline.derived.derive_trial` with ``fill_max_gap_s=0``) does, then scans the
whole recording from frame 0 with the calibrated body, so its output equals the stage path's
(``tests/test_fused.py``: 1e-5). :func:`run_streams` does that for ``S`` streams at once.
``step_streams``, ``scan_frames(batched=True)`` and ``run_streams`` take ``devices``: the stream
axis split over a ``"data"`` mesh (:mod:`humar_jax.devices`, padded to a multiple of the device
count, the padding dropped; ``tests/test_sharding.py``); the single-stream step is unchanged.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np

from humar_jax import consistency as CONS
from humar_jax.augmenter import stream as AUG
from humar_jax.body.model import MARKER_NAMES
from humar_jax.chunks import scan_chunks
from humar_jax.errors import CalibrationError, ConfigError, InputFileError
from humar_jax.ik import solve as IK
from humar_jax.pipeline.state import FLAG_BITS, FrameOutput, FusedConfig, FusedParams, PipelineState, unflatten_params
from humar_jax.precision import full_f32
from humar_jax.recognition.vote import vote_step

_F = FLAG_BITS
#: Frames per jitted scan call of the sequence drivers (one shape: the fused step compiles slowly).
SCAN_CHUNK_FRAMES = 128


def _flags(uv_px, conf, min_conf, tri, aug_valid, calibrated, ik_ok, warming):
    usable = (conf > min_conf) & jnp.all(jnp.isfinite(uv_px), -1)  # (V, K)
    seen = jnp.any(usable, -1)  # (V,)
    bits = [
        (jnp.any(~seen) & jnp.any(seen), _F["input_invalid"]),
        (~jnp.all(aug_valid) & jnp.any(seen), _F["triangulation_failed"]),
        (calibrated & ~ik_ok, _F["ik_not_converged"]),
        (~calibrated, _F["calibrating"]),
        (~jnp.any(seen), _F["person_lost"]),
        (calibrated & warming, _F["recognizer_warming"]),
    ]
    return sum(jnp.where(c, jnp.int32(b), jnp.int32(0)) for c, b in bits)


def _features(config: FusedConfig, kp, markers, q, pelvis_rel):
    if config.input_kind == "angles":
        return jnp.concatenate([q, pelvis_rel]) if config.pelvis_rel else q
    return (kp if config.input_kind == "jcp" else markers).reshape(-1)


def _pelvis_relative(state: PipelineState, root, use_frame, config: FusedConfig):
    """``(sum, n, rel (3,))``: the pelvis rotation ``R(t)`` (ZXY ``root[3:6]``) joins the reference
    when ``use_frame`` and fewer than ``config.pelvis_ref_frames`` calibrated frames have passed
    (or, if none of those was usable, the first usable frame after them, as offline); the reference is the chordal mean of those so far (the current frame's rotation before any), and
    ``rel`` the ZXY angles of ``R_ref^T R(t)``, as :func:`humar_jax.recognition.features.relative_pelvis`
    computes offline (identical once the reference is complete; during its first
    ``pelvis_ref_frames`` frames the step's reference is the running mean, the offline one the final)."""
    from humar_jax.body.rotations import decompose_zxy, nearest_rotation, rot_zxy

    R = rot_zxy(root[3], root[4], root[5])
    add = use_frame & ((state.tick < config.pelvis_ref_frames) | (state.pelvis_ref_n == 0))
    total = state.pelvis_ref_sum + jnp.where(add, R, 0.0)
    n = state.pelvis_ref_n + add.astype(jnp.int32)
    R_ref = jnp.where(n > 0, nearest_rotation(total), R)
    return total, n, decompose_zxy(R_ref.T @ R).astype(jnp.float32)


def _recognise(params: FusedParams, state: PipelineState, x_all, push, config: FusedConfig):
    """Per group: push the normalised inputs (when ``push``), label the window, vote."""
    from humar_jax.recognition.model import window_logits

    first = state.rec_count == 0
    rec_x, probs, votes, frame_label, label = [], [], [], [], []
    for g, gp, buf, p_prev, vs in zip(config.groups, params.groups, state.rec_x, state.probs, state.votes):
        z = (x_all[jnp.asarray(g.columns)] - gp.mean) / gp.std
        z = jnp.where(jnp.isfinite(z), z, 0.0).astype(jnp.float32)
        pushed = jnp.where(first, jnp.broadcast_to(z, buf.shape), jnp.concatenate([buf[1:], z[None]], axis=0))

        def label_window(w, flat, g=g):
            return jax.nn.softmax(window_logits(unflatten_params(flat, g), g.model, w[None]), axis=-1)[0]

        new_buf = jnp.where(push, pushed, buf)
        p = jax.lax.cond(push, label_window, lambda w, flat, p_prev=p_prev: p_prev, new_buf, gp.params)
        fl = jnp.where(jnp.all(jnp.isfinite(p)), jnp.argmax(p).astype(jnp.int32), -1)
        v_new = vote_step(vs, fl, g.num_classes, config.vote_threshold)
        vs = jax.tree.map(lambda a, b: jnp.where(push, a, b), v_new, vs)
        rec_x.append(new_buf), probs.append(p), votes.append(vs), frame_label.append(fl), label.append(vs.confirmed)
    if not config.groups:  # kinematics only: no recogniser
        return (), (), (), jnp.zeros((0,), jnp.int32), jnp.zeros((0,), jnp.int32)
    return tuple(rec_x), tuple(probs), tuple(votes), jnp.stack(frame_label), jnp.stack(label)


@full_f32
def step_kernel(params: FusedParams, state: PipelineState, uv_px, conf, dt_s, config: FusedConfig):
    """One frame of one stream (traceable; :func:`step` is its jitted form). ``uv_px (V, 26, 2)``
    HALPE26 pixels (NaN = missing), ``conf (V, 26)``, ``dt_s ()`` seconds since the previous frame."""
    uv_px = jnp.asarray(uv_px, jnp.float32)
    conf = jnp.asarray(conf, jnp.float32)
    dt_s = jnp.asarray(dt_s, jnp.float32)
    tri_state, tri = CONS.stream_step(params.rig, state.tri, uv_px, conf, dt_s, config.layout,
                                      config.triangulation, config.consistency)
    kp = tri.p_world_m
    aug_state, markers, aug_valid = AUG.step_kernel(params.aug, state.aug, kp, state.height_m, state.mass_kg)
    calibrated = state.calibrated
    # calibration ring buffer (frames with every input and no gated point can be calibrated on)
    n = state.calib_markers_m.shape[0]
    row = state.calib_count % n
    collect = ~calibrated
    ok = jnp.all(aug_valid) & ~jnp.any(tri.jump | tri.bone)
    calib_m = jnp.where(collect, state.calib_markers_m.at[row].set(markers), state.calib_markers_m)
    calib_ok = jnp.where(collect, state.calib_ok.at[row].set(ok), state.calib_ok)
    calib_count = state.calib_count + collect.astype(jnp.int32)

    def solve(x):
        r = IK.solve_frame(state.body, markers, params.ik_weights, x, config.ik)
        return r.x, r.residual_rms_m.astype(jnp.float32), r.converged

    def skip(x):
        return x, jnp.float32(jnp.nan), jnp.asarray(False)

    x, rms, _ = jax.lax.cond(calibrated, solve, skip, state.x_ik)
    ik_ok = rms <= config.max_ik_rms_m  # NaN (no target) fails too; LM's own test is not a quality bound
    q = jnp.where(calibrated, x[6:], jnp.nan)
    push = calibrated & (state.tick % config.decimation == 0)
    ref_sum, ref_n, rel = state.pelvis_ref_sum, state.pelvis_ref_n, jnp.full(3, jnp.nan, jnp.float32)
    if config.pelvis_rel:
        ref_sum, ref_n, rel = _pelvis_relative(state, x[:6], calibrated & jnp.isfinite(rms), config)
        rel = jnp.where(calibrated, rel, jnp.nan)
    rec_x, probs, votes, frame_label, label = _recognise(params, state, _features(config, kp, markers, q, rel), push,
                                                         config)
    rec_count = state.rec_count + push.astype(jnp.int32)
    flags = _flags(uv_px, conf, config.triangulation.min_confidence, tri, aug_valid, calibrated, ik_ok,
                   rec_count < config.window)
    new = PipelineState(
        tri=tri_state, aug=aug_state, body=state.body, height_m=state.height_m, mass_kg=state.mass_kg,
        x_ik=x, calibrated=calibrated, calib_markers_m=calib_m, calib_ok=calib_ok, calib_count=calib_count,
        rec_x=rec_x, rec_count=rec_count, tick=state.tick + calibrated.astype(jnp.int32), probs=probs, votes=votes,
        pelvis_ref_sum=ref_sum, pelvis_ref_n=ref_n,
    )  # fmt: skip
    out = FrameOutput(
        kp_world_m=kp, kp_valid=tri.valid, kp_rejected=tri.jump | tri.bone, reproj_px=tri.reproj_px, swapped=tri.swapped, markers_world_m=markers, aug_valid=aug_valid,
        q_rad=q, root=jnp.where(calibrated, x[:6], jnp.nan), ik_rms_m=rms, probs=probs, frame_label=frame_label,
        label=label, flags=flags, pelvis_rel_rad=rel,
    )  # fmt: skip
    return new, out


step = jax.jit(step_kernel, static_argnames="config")
step.__doc__ = "Jitted :func:`step_kernel`: ``(params, state, uv_px, conf, dt_s, config) -> (state, FrameOutput)``."


@functools.partial(jax.jit, static_argnames="config")
def _step_streams(params: FusedParams, state: PipelineState, uv_px, conf, dt_s, config: FusedConfig):
    return jax.vmap(lambda s, u, c: step_kernel(params, s, u, c, dt_s, config))(state, uv_px, conf)


def step_streams(params: FusedParams, state: PipelineState, uv_px, conf, dt_s, config: FusedConfig, devices=None):
    """The step vmapped over ``S`` streams: state leaves ``(S, ...)``, ``uv_px (S, V, 26, 2)``,
    ``conf (S, V, 26)``, ``dt_s ()`` (one clock) -> ``(state, FrameOutput)`` with leaves ``(S, ...)``.

    ``devices`` (:mod:`humar_jax.devices`: ``N``, ``"all"``, a Mesh; ``None``: one device): the
    stream axis split over a ``"data"`` mesh, the parameters replicated. ``S`` not a multiple of
    ``N`` is padded with copies of the last stream and the padding dropped from both outputs (a
    copy each call: keep ``S`` a multiple of ``N`` and the returned state stays on the mesh)."""
    from humar_jax import devices as DV

    mesh = DV.as_mesh(devices)
    if mesh is None:
        return _step_streams(params, state, uv_px, conf, dt_s, config=config)
    (state, uv, cf), S = DV.pad_to_multiple((state, jnp.asarray(uv_px, jnp.float32), jnp.asarray(conf, jnp.float32)),
                                            mesh.devices.size)
    state, uv, cf = DV.shard_leading((state, uv, cf), mesh)
    params, dt = DV.replicate((params, jnp.asarray(dt_s, jnp.float32)), mesh)
    new, out = _step_streams(params, state, uv, cf, dt, config=config)
    if uv.shape[0] != S:
        new, out = jax.tree.map(lambda a: a[:S], (new, out))
    return new, out


@functools.partial(jax.jit, static_argnames=("config", "batched"))
def _scan(params, state, uv_tm, conf_tm, dt_tm, config: FusedConfig, batched: bool = False):
    one = step_kernel if not batched else (
        lambda p, s, u, c, d, config: jax.vmap(lambda s_, u_, c_: step_kernel(p, s_, u_, c_, d, config))(s, u, c))

    def body(s, xs):
        u, c, d = xs
        return one(params, s, u, c, d, config)

    return jax.lax.scan(body, state, (uv_tm, conf_tm, dt_tm))


# ----------------------------------------------------------------------------------------------
# Host side: calibration once per subject, and the sequence drivers
# ----------------------------------------------------------------------------------------------


def start_ik(params: FusedParams, state: PipelineState, markers_world_m, config: FusedConfig) -> PipelineState:
    """Set the IK warm start from one frame's ``(43, 3)`` markers by the multi-start first-frame
    solve (:func:`humar_jax.ik.solve.initial_pose`), as the stage path does on its first frame."""
    init = IK.initial_pose_jit(state.body, jnp.asarray(markers_world_m, jnp.float32), params.ik_weights, config.ik)
    return _replace(state, x_ik=init.x)


def _replace(state: PipelineState, **kw) -> PipelineState:
    import dataclasses

    return dataclasses.replace(state, **kw)


def calibrate(params: FusedParams, state: PipelineState, config: FusedConfig) -> tuple[PipelineState, str]:
    """Calibrate one stream's subject on its buffered standing window (host, once).

    Takes the last ``calibration_frames`` frames of the ring buffer, the usable ones
    (``calib_ok``), calibrates the body (:func:`humar_jax.body.calibration.calibrate_static`),
    starts the IK on the window's last usable frame and marks the stream calibrated. Returns
    ``(state, "")``, or the unchanged state and the reason when the window does not calibrate yet
    (too few frames, missing markers, implausible geometry): keep stepping and try again.
    """
    from humar_jax.body.calibration import calibrate_static
    from humar_jax.ik.run import MIN_USABLE_FRACTION

    n = config.calibration_frames
    count = int(state.calib_count)
    if count < n:
        return state, f"{count} of {n} calibration frames so far"
    order = (np.arange(n) + count) % n  # oldest first
    markers = np.asarray(state.calib_markers_m)[order]
    ok = np.asarray(state.calib_ok)[order]
    if ok.mean() < MIN_USABLE_FRACTION:
        return state, f"only {int(ok.sum())} of the last {n} frames are usable (every keypoint seen, none gated)"
    try:
        body = calibrate_static(markers, MARKER_NAMES, float(state.height_m), float(state.mass_kg), frame_ok=ok)
    except CalibrationError as exc:
        return state, str(exc)
    state = _replace(state, body=body, calibrated=jnp.asarray(True))
    return start_ik(params, state, markers[np.nonzero(ok)[0][-1]], config), ""


def _dt(time_s: np.ndarray) -> np.ndarray:
    T = len(time_s)
    first = np.median(np.diff(time_s)) if T > 1 else 1.0
    dt = np.diff(time_s, prepend=time_s[0] - first).astype(np.float32)
    if T > 1 and not np.all(dt > 0):
        raise InputFileError("frame times must be strictly increasing")
    return dt


def scan_frames(params, state, uv, conf, dt, config, batched=False, on_chunk=None, devices=None):
    """The step over frames (time axis 0; with ``batched``, streams on axis 1), a jitted scan in
    chunks of one fixed length (one compile for any length: the fused step compiles slowly) ->
    ``(state, FrameOutput)``. The returned state has also seen the last chunk's padding (NaN
    frames): continue a stream with :func:`step`, not from it. ``devices`` (``batched`` only):
    the streams split over a ``"data"`` mesh as in :func:`step_streams` (padded, padding dropped)."""
    from humar_jax import devices as DV

    mesh = DV.as_mesh(devices)
    if mesh is None:
        def kernel(s, chunk):
            return _scan(params, s, *chunk, config=config, batched=batched)

        return scan_chunks(kernel, state, (uv, conf, dt), SCAN_CHUNK_FRAMES, (np.nan, 0.0, 1.0), on_chunk=on_chunk)
    if not batched:
        raise ConfigError("scan_frames: devices split the stream axis; pass batched streams")
    n = mesh.devices.size
    (uv, conf), S = DV.pad_to_multiple((np.asarray(uv, np.float32), np.asarray(conf, np.float32)), n, axis=1)
    state = DV.shard_leading(DV.pad_to_multiple(state, n)[0], mesh)
    params = DV.replicate(params, mesh)
    shardings = (DV.batch_sharding(mesh, 1), DV.batch_sharding(mesh, 1), DV.replicated(mesh))

    def kernel(s, chunk):
        u, c, d = (DV.put(a, sh) for a, sh in zip(chunk, shardings))
        return _scan(params, s, u, c, d, config=config, batched=True)

    state, out = scan_chunks(kernel, state, (uv, conf, dt), SCAN_CHUNK_FRAMES, (np.nan, 0.0, 1.0), on_chunk=on_chunk)
    if uv.shape[1] != S:
        state = jax.tree.map(lambda a: a[:S], state)
        out = None if out is None else jax.tree.map(lambda a: a[:, :S], out)
    return state, out


def _calibrated_start(params, state0, uv, conf, dt, time_s, config: FusedConfig, search_s: float, batched: bool,
                      body=None, devices=None):
    """Run the search range uncalibrated, calibrate as the stage path does (or take ``body``),
    start the IK on the first frame with enough markers -> the calibrated initial state(s) and
    windows (``None`` with ``body``) or why a stream did not calibrate."""
    from humar_jax.ik.run import MIN_MARKERS, find_static_window, first_valid_frame

    T = len(time_s)
    horizon = min(T, int(np.searchsorted(time_s, time_s[0] + search_s, side="right")) + config.calibration_frames)
    _, out = scan_frames(params, state0, uv[:horizon], conf[:horizon], dt[:horizon], config, batched, devices=devices)
    markers = np.asarray(out.markers_world_m, np.float64)
    gated_ok = ~np.asarray(out.kp_rejected).any(-1)  # frames with no point rejected by the gates
    states, windows = [], []
    S = markers.shape[1] if batched else 1
    for i in range(S):
        m = markers[:, i] if batched else markers
        ok = gated_ok[:, i] if batched else gated_ok
        st = jax.tree.map(lambda a: a[i], state0) if batched else state0
        window = None
        try:
            if body is None:
                b, window, _ = find_static_window(m, MARKER_NAMES, time_s[:horizon], float(st.height_m),
                                                  float(st.mass_kg), config.calibration_frames, frame_ok=ok,
                                                  max_start_s=search_s)
            else:
                b = body
            first = first_valid_frame(m, MIN_MARKERS)
        except (CalibrationError, InputFileError) as exc:
            states.append(None), windows.append(str(exc))
            continue
        st = _replace(st, body=b, calibrated=jnp.asarray(True))
        states.append(start_ik(params, st, m[first], config)), windows.append(window)
    return states, windows


def run_sequence(params: FusedParams, state: PipelineState, uv_px, conf, time_s, config: FusedConfig,
                 search_s: float = 10.0, body=None, on_chunk=None) -> tuple[FrameOutput, tuple[int, int] | None]:
    """A whole recording ``uv_px (T, V, 26, 2)``, ``conf (T, V, 26)``, ``time_s (T,)`` through the
    fused step (see the module docstring): ``-> (FrameOutput with leaves (T, ...), calibration
    window (start, stop))``. Raises ``CalibrationError`` when no window in the first
    ``search_s`` seconds calibrates. With a calibrated ``body`` (e.g. from a static trial,
    :func:`humar_jax.pipeline.offline.calibrate_on`) no window is searched (``None`` returned).
    ``on_chunk(frames)`` is called after each chunk of the final scan (a progress bar)."""
    uv = np.asarray(uv_px, np.float32)
    cf = np.asarray(conf, np.float32)
    t = np.asarray(time_s, np.float64)
    dt = _dt(t)
    if uv.ndim != 4 or uv.shape[-2:] != (26, 2) or cf.shape != uv.shape[:-1] or t.shape != uv.shape[:1]:
        raise InputFileError(f"need uv_px (T, V, 26, 2), conf (T, V, 26), time_s (T,); got {uv.shape}, {cf.shape}, "
                             f"{t.shape}")
    states, windows = _calibrated_start(params, state, uv, cf, dt, t, config, search_s, batched=False, body=body)
    if states[0] is None:
        raise CalibrationError(windows[0])
    _, out = scan_frames(params, states[0], uv, cf, dt, config, on_chunk=on_chunk)
    return jax.tree.map(np.asarray, out), windows[0]


def run_streams(params: FusedParams, state: PipelineState, uv_px, conf, time_s, config: FusedConfig,
                search_s: float = 10.0, devices=None) -> tuple[FrameOutput | None, list]:
    """:func:`run_sequence` of ``S`` streams on one clock in one vmapped scan: state leaves
    ``(S, ...)`` (:func:`humar_jax.pipeline.state.stack_states`), ``uv_px (S, T, V, 26, 2)``,
    ``conf (S, T, V, 26)`` -> ``(FrameOutput with leaves (T, S', ...), windows)``: ``S'`` the
    streams that calibrated; ``windows[i]`` is stream ``i``'s window, or why it did not calibrate.
    ``devices`` (:mod:`humar_jax.devices`): both scans with the streams split over a ``"data"``
    mesh (padded to a multiple of the device count with copies of the last stream, the padding
    dropped); the per-stream calibration between them stays on the host."""
    from humar_jax.pipeline.state import stack_states

    uv = np.moveaxis(np.asarray(uv_px, np.float32), 1, 0)
    cf = np.moveaxis(np.asarray(conf, np.float32), 1, 0)
    t = np.asarray(time_s, np.float64)
    dt = _dt(t)
    states, windows = _calibrated_start(params, state, uv, cf, dt, t, config, search_s, batched=True,
                                        devices=devices)
    keep = [i for i, s in enumerate(states) if s is not None]
    if not keep:
        return None, windows
    _, out = scan_frames(params, stack_states([states[i] for i in keep]), uv[:, keep], cf[:, keep], dt, config,
                          batched=True, devices=devices)
    return jax.tree.map(np.asarray, out), windows
