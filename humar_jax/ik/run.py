"""NumPy-facing IK driver behind ``humar ik``: named markers in, joint angles (and a .mot) out.

``run_ik`` maps a TRC's columns onto the model's markers (``MARKER_NAMES``, OpenCap ``_study``
names) and, if present, Halpe26 keypoints; builds the subject (``calibrate_static`` on a static
frame range, else ``default_model(height, mass)``; :func:`find_static_window` searches a trial
for the first window that calibrates); solves frame 0 from scratch
(:func:`humar_jax.ik.solve.initial_pose`) and the rest warm-started in fixed-size chunks of a jitted
``lax.scan`` (:func:`humar_jax.chunks.scan_chunks`: one compile whatever the length; a progress
bar between chunks).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from humar_jax.body.model import MARKER_NAMES
from humar_jax.chunks import scan_chunks
from humar_jax.errors import InputFileError
from humar_jax.skeletons import HALPE26

#: Chunk length of the jitted scan (frames); the last chunk is padded with missing markers.
CHUNK_FRAMES = 64
#: Fewest model markers a TRC must provide.
MIN_MARKERS = 12
# OpenPose/OpenCap keypoint names that differ from Halpe26's.
_KEYPOINT_ALIASES = {"midHip": "Hip", "MidHip": "Hip"}


@dataclass(frozen=True)
class IKRun:
    """Result of :func:`run_ik` (NumPy arrays).

    Attributes:
        time_s: ``(T,)``; root: ``(T, 6)`` pelvis coordinates (m, OpenSim Y-up ground; rad);
        q_rad: ``(T, 22)``; residual_rms_m: ``(T,)``; marker_error_m: ``(T, M)`` (MARKER_NAMES);
        converged: ``(T,)``; model: the BodyModel used; markers_used: names found in the TRC;
        scale_factors: per marker-defined length, the factor :func:`~humar_jax.body.scaling.
        rescale_to_trial` applied (``None`` when ``rescale=False``).
    """

    time_s: np.ndarray
    root: np.ndarray
    q_rad: np.ndarray
    residual_rms_m: np.ndarray
    marker_error_m: np.ndarray
    converged: np.ndarray
    model: object
    markers_used: tuple[str, ...]
    scale_factors: dict | None = None


def _lookup(names: tuple[str, ...]) -> dict[str, int]:
    table = {}
    for i, n in enumerate(names):
        table.setdefault(n, i)
        table.setdefault(n.lower(), i)
    return table


def map_markers(p_world_m: np.ndarray, names) -> tuple[np.ndarray, tuple[str, ...]]:
    """``(T, N, 3)`` named columns -> ``(T, M, 3)`` in ``MARKER_NAMES`` order (NaN where absent)."""
    table = _lookup(tuple(names))
    out = np.full(p_world_m.shape[:1] + (len(MARKER_NAMES), 3), np.nan, dtype=np.float64)
    found = []
    for j, name in enumerate(MARKER_NAMES):
        i = table.get(name, table.get(name.lower()))
        if i is not None:
            out[:, j] = p_world_m[:, i]
            found.append(name)
    return out, tuple(found)


def map_keypoints(p_world_m: np.ndarray, names) -> np.ndarray:
    """``(T, N, 3)`` -> ``(T, 26, 3)`` Halpe26 keypoints (NaN where absent)."""
    names = [_KEYPOINT_ALIASES.get(n, n) for n in names]
    table = _lookup(tuple(names))
    out = np.full(p_world_m.shape[:1] + (len(HALPE26.names), 3), np.nan, dtype=np.float64)
    for j, name in enumerate(HALPE26.names):
        i = table.get(name)
        if i is not None:
            out[:, j] = p_world_m[:, i]
    return out


def build_model(markers_world_m, names, height_m: float, mass_kg: float, static: tuple[int, int] | None,
                frame_ok: np.ndarray | None = None):
    """Subject model: ``calibrate_static`` on frames ``static`` if given (``frame_ok``: the
    whole trial's ``(T,)`` or ``(T, N)`` mask of usable frames), else ``default_model``."""
    if static is None:
        from humar_jax.body.model import default_model

        return default_model(height_m=height_m, mass_kg=mass_kg)
    from humar_jax.body.calibration import calibrate_static

    a, b = static
    ok = None if frame_ok is None else np.asarray(frame_ok)[a:b]
    return calibrate_static(markers_world_m[a:b], list(names), height_m, mass_kg, frame_ok=ok)


@dataclass(frozen=True)
class WindowAttempt:
    """One window :func:`find_static_window` tried: frames ``start_frame:stop_frame``, how many of
    them were usable, and why it was rejected (``None``: it calibrated)."""

    start_frame: int
    stop_frame: int
    usable_frames: int
    failure: str | None


#: Fewest usable frames, as a fraction of the window, :func:`find_static_window` calibrates on.
MIN_USABLE_FRACTION = 0.5


def find_static_window(points_world_m, names, time_s, height_m: float, mass_kg: float, window_frames: int,
                       frame_ok: np.ndarray | None = None, max_start_s: float | None = None):
    """The first window of a trial that calibrates the subject: frames ``0:window_frames`` first,
    then moved forward by half a window while calibration fails (``CalibrationError``: defining
    markers missing, implausible geometry) or fewer than ``MIN_USABLE_FRACTION`` of its frames are
    usable (:func:`humar_jax.body.calibration.usable_frames`: defining markers finite and, per
    ``frame_ok``, not flagged).

    Args:
        points_world_m: ``(T, N, 3)`` world metres, columns named by ``names``; time_s: ``(T,)``.
        window_frames: window length (frames; the whole trial if it is shorter).
        frame_ok: ``(T,)`` or ``(T, N)`` boolean mask of usable frames / points (``None``: all).
        max_start_s: latest window start, seconds after ``time_s[0]`` (``None``: anywhere).

    Returns:
        ``(model, (start, stop), attempts)``: the calibrated BodyModel, its frame range and the
        :class:`WindowAttempt` of every window tried, in order (the last one succeeded).

    Raises:
        CalibrationError: no window calibrates ("no usable standing window in the first X s of
            the trial: tried N windows ...; first failure: ...").
    """
    from humar_jax.body.calibration import usable_frames
    from humar_jax.errors import CalibrationError

    p = np.asarray(points_world_m, dtype=np.float64)
    t = np.asarray(time_s, dtype=np.float64)
    n = p.shape[0]
    if n == 0 or t.shape != (n,):
        raise ValueError(f"points_world_m (T, N, 3) and time_s (T,) need the same T > 0, got {p.shape}, {t.shape}")
    if max_start_s is not None and not max_start_s >= 0:
        raise ValueError(f"max_start_s must be >= 0 s or None, got {max_start_s}")
    w = max(1, min(int(window_frames), n))
    usable = usable_frames(p, names, frame_ok)  # also checks frame_ok's shape
    horizon_s = np.inf if max_start_s is None else float(max_start_s)
    why_not = "" if frame_ok is None else " or flagged by frame_ok"
    attempts: list[WindowAttempt] = []
    for a in range(0, n - w + 1, max(1, w // 2)):
        if t[a] - t[0] > horizon_s:
            break
        b, k = a + w, int(usable[a : a + w].sum())
        if k < MIN_USABLE_FRACTION * w:
            attempts.append(WindowAttempt(a, b, k, f"only {k} of its {w} frames usable (the others: a defining "
                                                   f"marker NaN{why_not})"))  # fmt: skip
            continue
        try:
            model = build_model(p, names, height_m, mass_kg, (a, b), frame_ok)
        except CalibrationError as exc:
            attempts.append(WindowAttempt(a, b, k, str(exc)))
            continue
        attempts.append(WindowAttempt(a, b, k, None))
        return model, (a, b), tuple(attempts)
    dt = float(np.median(np.diff(t))) if n > 1 else 0.0
    span_s = float(t[attempts[-1].stop_frame - 1] - t[0]) + dt  # what the tried windows covered
    first = attempts[0]
    raise CalibrationError(
        f"no usable standing window in the first {span_s:.1f} s of the trial: tried {len(attempts)} windows of "
        f"{w} frames; first failure (frames {first.start_frame}:{first.stop_frame}): {first.failure}"
    )


def auto_calibrate(p_world_m, names, time_s, height_m, mass_kg, windows: int = 8,
                   window_frames: int = 10, config=None, rescale: bool = True):
    """Subject model for a trial without a static pose: calibrate on ``windows`` evenly spaced
    ``window_frames``-frame windows of the trial itself and keep the model whose IK over the whole
    trial has the lowest median marker RMS (the height/mass template competes too). With
    ``rescale`` (as :func:`run_ik`), each candidate is scored after rescaling to the trial.

    Returns ``(model, label)`` where ``label`` says which candidate won.
    """
    from humar_jax.body.model import default_model
    from humar_jax.errors import CalibrationError

    n = p_world_m.shape[0]
    candidates = [(default_model(height_m=height_m, mass_kg=mass_kg), f"height {height_m} m, mass {mass_kg} kg")]
    starts = np.unique(np.linspace(0, max(n - window_frames, 0), windows).astype(int))
    for a in starts:
        b = min(a + window_frames, n)
        try:
            candidates.append((build_model(p_world_m, names, height_m, mass_kg, (int(a), int(b))),
                               f"frames {a}:{b}"))
        except CalibrationError:
            continue  # a required marker is missing in this window, or its geometry is implausible
    best = None
    for model, label in candidates:
        rms = np.nanmedian(run_ik(p_world_m, names, time_s, config=config, model=model,
                                  rescale=rescale).residual_rms_m)
        if best is None or rms < best[0]:
            best = (rms, model, label)
    return best[1], best[2]


def _check_size(model, p_world_m: np.ndarray, names) -> None:
    """Refuse a trial whose marker distances are far from the model's (a millimetre file read as
    metres, the wrong subject or height): the median segment scale factor must be in 0.5-2."""
    from humar_jax.body.scaling import segment_scale_factors

    factors = segment_scale_factors(model, p_world_m, names)
    if not factors:
        return
    k = float(np.median(list(factors.values())))
    if not 0.5 < k < 2.0:
        raise InputFileError(
            f"the trial's markers are {k:.3g} x the size of the subject model (median over "
            f"{len(factors)} segment lengths): is the TRC's Units field right (millimetres written as "
            "'m'?) and is --height the subject's stature in metres?"
        )


def first_valid_frame(targets: np.ndarray, min_points: int = MIN_MARKERS) -> int:
    valid_frames = np.where(np.isfinite(targets).all(-1).sum(-1) >= min_points)[0]
    if valid_frames.size == 0:
        what = "markers" if targets.shape[-2] == len(MARKER_NAMES) else "joints"
        raise InputFileError(f"no frame has {min_points} or more visible {what}")
    return int(valid_frames[0])


def stack_models(models):
    """One BodyModel pytree whose leaves have a leading stream axis (for the vmapped solves)."""
    return jax.tree.map(lambda *a: np.stack([np.asarray(v) for v in a]), *models)


def solve_chunks(model, targets, keypoints, w, config, batched: bool, on_chunk=None, min_points: int = MIN_MARKERS):
    """Frame ``first`` from scratch, then every frame warm-started, in jitted chunks. ``batched``:
    ``model`` stacked over streams (leaves ``(S, ...)``), ``targets (S, T, M, 3)`` (and
    ``keypoints (S, T, 26, 3)``), each stream solved independently (vmapped) in the same scan."""
    from humar_jax.ik import solve as ik

    ones_kp = jnp.ones(len(HALPE26.names), jnp.float32)
    tgt32 = targets.astype(np.float32)
    wj = jnp.asarray(w)
    if batched:
        firsts = [first_valid_frame(t, min_points) for t in targets]
        init = _initial_streams(model, jnp.asarray(tgt32[np.arange(len(firsts)), firsts]), wj, config)
        tgt32 = np.moveaxis(tgt32, 1, 0)  # time first for the chunked scan
        keypoints = None if keypoints is None else np.moveaxis(keypoints, 1, 0)
    else:
        init = ik.initial_pose_jit(model, jnp.asarray(tgt32[first_valid_frame(targets, min_points)]), wj, config)

    def kernel(x, chunk):  # warm start from the previous chunk's last (real) frame
        kp = None if keypoints is None else jnp.asarray(chunk[1])
        if batched:
            res = _sequence_streams(model, jnp.asarray(chunk[0]), wj, x, config, kp, ones_kp)
            return res.x[-1], res
        if kp is None:
            res = ik.solve_sequence_jit(model, jnp.asarray(chunk[0]), wj, x, config)
        else:
            res = ik.solve_sequence_jit(model, jnp.asarray(chunk[0]), wj, x, config, kp, ones_kp)
        return res.x[-1], res

    xs = (tgt32,) if keypoints is None else (tgt32, keypoints.astype(np.float32))
    _, res = scan_chunks(kernel, init.x, xs, CHUNK_FRAMES, np.nan, on_chunk=on_chunk)
    if batched:
        res = jax.tree.map(lambda a: np.moveaxis(np.asarray(a), 0, 1), res)
    return res


def _sequence_streams_impl(model, targets_tm, w, x0, config, kp_tm, kw):
    """``solve_sequence`` per stream; ``targets_tm (C, S, M, 3)`` time first, ``model`` and ``x0``
    stacked over ``S`` -> IKResult with leaves ``(C, S, ...)``."""
    from humar_jax.ik import solve as ik

    def one(m, t, x, k):
        return ik.solve_sequence(m, t, w, x, config, k, None if k is None else kw)

    res = jax.vmap(one, in_axes=(0, 1, 0, 1))(model, targets_tm, x0, kp_tm)
    return jax.tree.map(lambda a: jnp.moveaxis(a, 0, 1), res)


def _initial_streams_impl(model, targets, w, config):
    from humar_jax.ik import solve as ik

    return jax.vmap(ik.initial_pose, in_axes=(0, 0, None, None))(model, targets, w, config)


_sequence_streams = jax.jit(_sequence_streams_impl)
_initial_streams = jax.jit(_initial_streams_impl)


def run_ik(
    p_world_m: np.ndarray,
    names,
    time_s: np.ndarray,
    height_m: float = 1.72,
    mass_kg: float = 70.0,
    static: tuple[int, int] | None = None,
    config=None,
    weights: np.ndarray | None = None,
    model=None,
    progress: bool = False,
    rescale: bool = True,
) -> IKRun:
    """Inverse kinematics of a whole recording.

    Args:
        p_world_m: ``(T, N, 3)`` world Z-up metres (NaN = missing), columns named by ``names``.
        time_s: ``(T,)``.
        static: frame range ``(start, stop)`` of a standing pose to calibrate on; ``None`` to
            scale the model from height and mass.
        config: :class:`humar_jax.ik.solve.IKConfig` (default ``default_config()``).
        weights: ``(M,)`` marker weights (default OpenCap's).
        model: a ready BodyModel (skips calibration).
        rescale: scale the model's segments to this trial's median marker distances first
            (:func:`humar_jax.body.scaling.rescale_to_trial`; a no-op when they already agree).
    """
    from humar_jax.ik import solve as ik

    p = np.asarray(p_world_m, dtype=np.float64)
    if p.ndim != 3 or p.shape[-1] != 3 or p.shape[1] != len(names):
        raise ValueError(f"p_world_m must be (T, {len(names)}, 3), got {p.shape}")
    n_frames = p.shape[0]
    targets, found = map_markers(p, names)
    if len(found) < MIN_MARKERS:
        raise InputFileError(
            f"only {len(found)} of the model's {len(MARKER_NAMES)} markers are in the file "
            f"(need >= {MIN_MARKERS}; expected OpenCap names such as {', '.join(MARKER_NAMES[:4])}); "
            "run `humar augment` on a keypoint TRC first"
        )
    config = config or ik.default_config()
    w = ik.opencap_marker_weights() if weights is None else np.asarray(weights, np.float32)
    if model is None:
        model = build_model(p, names, height_m, mass_kg, static)
    _check_size(model, p, names)
    factors = None
    if rescale:
        from humar_jax.body.scaling import rescale_to_trial

        model, factors = rescale_to_trial(model, p, names)
    keypoints = map_keypoints(p, names) if config.keypoint_weight > 0 else None

    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=n_frames, unit="frame", desc="ik")
    res = solve_chunks(model, targets, keypoints, w, config, batched=False,
                        on_chunk=None if bar is None else bar.update)
    if bar is not None:
        bar.close()
    return _ik_run(res, time_s, model, found, factors)


def run_ik_streams(p_world_m: np.ndarray, names, time_s: np.ndarray, models, config=None,
                   weights: np.ndarray | None = None) -> list[IKRun]:
    """:func:`run_ik` of ``S`` independent recordings of the same length in one vmapped, chunked
    scan (e.g. one trial seen from ``S`` viewpoints): ``p_world_m (S, T, N, 3)``, one calibrated
    BodyModel per stream in ``models`` (no rescaling); every stream's frames are solved as
    :func:`run_ik` solves them (same warm starts, same chunks; to float rounding: the vmapped LM
    sums in another order, and a rare ambiguous frame settles elsewhere). Returns one
    :class:`IKRun` each."""
    from humar_jax.ik import solve as ik

    p = np.asarray(p_world_m, dtype=np.float64)
    if p.ndim == 4 and np.shape(time_s) != (p.shape[1],):
        raise ValueError(f"time_s must be ({p.shape[1]},), got {np.shape(time_s)}")
    if p.ndim != 4 or p.shape[-1] != 3 or p.shape[2] != len(names) or len(models) != p.shape[0]:
        raise ValueError(f"p_world_m must be (S, T, {len(names)}, 3) with one model per stream; got {p.shape} "
                         f"and {len(models)} models")
    config = config or ik.default_config()
    w = ik.opencap_marker_weights() if weights is None else np.asarray(weights, np.float32)
    maps = [map_markers(x, names) for x in p]
    found = maps[0][1]
    if len(found) < MIN_MARKERS:
        raise InputFileError(f"only {len(found)} of the model's {len(MARKER_NAMES)} markers are named")
    for model, x in zip(models, p):
        _check_size(model, x, names)
    targets = np.stack([t for t, _ in maps])
    keypoints = np.stack([map_keypoints(x, names) for x in p]) if config.keypoint_weight > 0 else None
    res = solve_chunks(stack_models(models), targets, keypoints, w, config, batched=True)
    return [_ik_run(jax.tree.map(lambda a: a[i], res), time_s, model, found) for i, model in enumerate(models)]


def _ik_run(res, time_s, model, found, factors=None) -> IKRun:
    """The :class:`IKRun` of one stream's solved frames (NumPy ``IKResult`` with a leading ``T``)."""
    xs = np.asarray(res.x, np.float64)
    return IKRun(time_s=np.asarray(time_s, dtype=np.float64), root=xs[:, :6], q_rad=xs[:, 6:],
                 residual_rms_m=np.asarray(res.residual_rms_m, np.float64),
                 marker_error_m=np.asarray(res.marker_error_m, np.float64), converged=np.asarray(res.converged),
                 model=model, markers_used=found, scale_factors=factors)


def ik_trc(trc_path: str | Path, up: str | None = None, **kwargs) -> IKRun:
    """:func:`run_ik` on a TRC file (Y-up or Z-up; detected when ``up`` is None)."""
    from humar_jax.io.trc import read_trc_world

    trc, p_world, _ = read_trc_world(trc_path, up=up)
    return run_ik(p_world, trc.names, trc.time_s, **kwargs)
