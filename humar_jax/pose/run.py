"""Synchronised videos -> 2D keypoints of every frame set, written as OpenPose-style JSON per
camera with a contact sheet: the one loop behind ``humar pose --video`` and ``humar run --video``."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from humar_jax import interrupts
from humar_jax.errors import ConfigError


def estimate_videos(videos, est, folder: Path, frames: int | None = None, progress: bool = True,
                    desc: str = "humar pose", sources=None) -> dict:
    """Run the pose estimator ``est`` (:class:`humar_jax.pose.estimate.PoseEstimator`) on every
    frame set of ``videos`` (:class:`humar_jax.pose.video.VideoSet`), writing ``folder/<camera>_json/``
    (one OpenPose-style file per frame, Halpe-26), ``contact_sheet.png`` (the first, middle and
    last frame sets) and ``pose.json`` (the summary) into the existing ``folder``.

    Returns the summary plus ``xy_px (T, V, 26, 2)``, ``conf (T, V, 26)`` and ``time_s (T, V)``
    (each camera's own timestamps; NumPy)."""
    from tqdm import tqdm

    from humar_jax.io.openpose_json import frame_json
    from humar_jax.pose.sheet import contact_sheet

    names = videos.names
    for n in names:
        (folder / f"{n}_json").mkdir()
    total = min(c for c in videos.counts if c > 0) if any(c > 0 for c in videos.counts) else None
    if frames:
        total = min(total or frames, frames)
    sheet, t0, found = [], time.perf_counter(), [0] * len(names)
    targets = {0} if not total else {0, total // 2, total - 1}
    last, times, xys, confs = None, [], [], []
    from humar_jax.pose.video import prefetch

    for i, t, images in tqdm(prefetch(videos.frames(frames or None)), total=total, unit="frame", desc=desc,
                             disable=True if not progress else None, leave=False):
        interrupts.checkpoint()
        xy, conf = est(images)
        times.append(np.asarray(t, np.float64))
        xys.append(np.asarray(xy, np.float32)), confs.append(np.asarray(conf, np.float32))
        for v, n in enumerate(names):
            found[v] += int((conf[v] > 0).any())
            (folder / f"{n}_json" / f"{n}.{i:06d}.json").write_text(json.dumps(frame_json(xy[v], conf[v])))
        last = (i, images, xy, conf)
        if i in targets:
            sheet.append(last)
    if not times:
        raise ConfigError("no frame set could be paired from these videos")
    seconds = time.perf_counter() - t0
    if sheet[-1][0] != last[0]:  # the video ended before its stated frame count (or a live camera)
        sheet.append(last)
    contact_sheet(sheet, names, folder / "contact_sheet.png")
    summary = dict(videos=[str(v) for v in (sources or [])], cameras=names, backend=est.backend,
                   pose_model=None if est.pose_model is None else str(est.pose_model), keypoints="halpe26",
                   fps=videos.fps, frames=len(times), frames_with_a_person=dict(zip(names, found)),
                   skipped_to_pair=dict(zip(names, videos.skipped)), detector_runs=dict(zip(names, est.detector_runs)),
                   seconds=seconds, ms_per_frame_set=1e3 * seconds / len(times),
                   times_s=[t.tolist() for t in times])
    (folder / "pose.json").write_text(json.dumps(summary, indent=1))
    return summary | dict(xy_px=np.stack(xys), conf=np.stack(confs), time_s=np.stack(times))
