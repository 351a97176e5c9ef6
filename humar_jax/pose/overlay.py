"""An overlay video of a run, for a person to check the 3D result against the images: every view's
frame with its 2D detections drawn (left limbs blue, right orange, as on the contact sheet), the
triangulated 3D keypoints projected back into it (green rings; a ring away from its detection is a
reprojection error you can see, a ring where no detection is drawn was triangulated from the other
views) and a caption per view (its left/right labellings the swap repair exchanged: the drawn
detections are the detector's, before the repair) and a banner per frame (frame, time, the confirmed
labels, the quality flags). Views side by side, one MP4 (OpenCV's
``mp4v`` writer), written to a temporary file and renamed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from humar_jax.errors import OutputFileError

#: BGR colour of the reprojected 3D keypoints.
_REPROJECTED = (60, 220, 60)
#: Names of the swap groups, in ``FrameOutput.swapped``'s order.
SWAP_GROUPS = ("face", "arms", "legs")


def _caption(img: np.ndarray, text: str, row: int, scale: float) -> None:
    from humar_jax.pose.sheet import put_label

    put_label(img, text, (6, int(round((row + 1) * 22 * scale))), 0.5 * scale)


def draw_view(image_bgr: np.ndarray, xy_px: np.ndarray, conf: np.ndarray, reprojected_px: np.ndarray,
              height: int, caption: str = "") -> np.ndarray:
    """One tile: ``image_bgr`` with the detections ``xy_px (26, 2)`` / ``conf (26,)`` and the
    reprojected keypoints ``reprojected_px (26, 2)`` (NaN: not triangulated) drawn, resized to
    ``height`` pixels."""
    import cv2

    from humar_jax.pose.sheet import draw_skeleton

    img = draw_skeleton(image_bgr, xy_px, conf)
    r = max(4, int(round(max(img.shape[:2]) / 160)))
    h, w = img.shape[:2]
    for p in reprojected_px:
        if np.isfinite(p).all() and -w < p[0] < 2 * w and -h < p[1] < 2 * h:
            cv2.circle(img, (int(round(p[0])), int(round(p[1]))), r, _REPROJECTED, max(2, r // 3), cv2.LINE_AA)
    s = height / h
    img = cv2.resize(img, (int(round(w * s)), height), interpolation=cv2.INTER_AREA)
    if caption:
        _caption(img, caption, 0, max(height / 480, 0.6))
    return img


def write_overlay(path: Path, frames, names, xy_px: np.ndarray, conf: np.ndarray, reprojected_px: np.ndarray,
                  view_notes, frame_notes, fps: float, height: int = 480) -> int:
    """Write the overlay MP4 ``path``; returns the frames written.

    Args:
        frames: an iterator of ``(index, times, images per view)`` (:meth:`VideoSet.frames`), the
            frame sets the run used, in order.
        names: the views' names.
        xy_px, conf: ``(T, V, 26, 2)`` / ``(T, V, 26)`` the 2D detections.
        reprojected_px: ``(T, V, 26, 2)`` the 3D keypoints projected into every view (NaN: none).
        view_notes: ``(T, V)`` strings appended to each tile's caption; frame_notes: ``(T,)`` the
            banner's line.
        fps: the output's frame rate (the videos').
    """
    import cv2

    path = Path(path)
    tmp = path.with_name(f".{path.stem}.partial{path.suffix}")
    writer, n = None, 0
    try:
        for i, _, images in frames:
            if i >= len(xy_px):
                break
            tiles = [draw_view(images[v], xy_px[i, v], conf[i, v], reprojected_px[i, v], height,
                               f"{names[v]}{view_notes[i][v]}") for v in range(len(images))]
            grid = np.concatenate(tiles, axis=1)
            scale = max(height / 480, 0.6)
            banner = np.zeros((int(round(30 * scale)), grid.shape[1], 3), np.uint8)
            _caption(banner, frame_notes[i], 0, scale)
            grid = np.concatenate([banner, grid], axis=0)
            grid = grid[: grid.shape[0] // 2 * 2, : grid.shape[1] // 2 * 2]  # even sides for the codec
            if writer is None:
                writer = cv2.VideoWriter(str(tmp), cv2.VideoWriter_fourcc(*"mp4v"), float(fps),
                                         (grid.shape[1], grid.shape[0]))
                if not writer.isOpened():
                    raise OutputFileError(f"cannot write {path}: OpenCV's MP4 writer did not open")
            writer.write(np.ascontiguousarray(grid))
            n += 1
        if writer is None:
            raise OutputFileError(f"cannot write {path}: no frame to draw")
        writer.release()
        writer = None
        tmp.replace(path)
    finally:
        if writer is not None:
            writer.release()
        tmp.unlink(missing_ok=True)
    return n


def notes(out, spec, time_s, flag_names) -> tuple[list[list[str]], list[str]]:
    """The captions of a run's frames from its stacked ``FrameOutput`` ``out`` (NumPy leaves):
    per view the exchanged swap groups, per frame the time, confirmed labels and flags."""
    swapped = np.asarray(out.swapped, bool)  # (T, V, 3)
    label = np.asarray(out.label)  # (T, G)
    flags = np.asarray(out.flags)
    view_notes = [[(" L/R exchanged: " + ", ".join(g for g, s in zip(SWAP_GROUPS, sv) if s)) if sv.any() else ""
                   for sv in sw] for sw in swapped]
    frame_notes = []
    for t in range(len(flags)):
        labs = [f"{g.name}: {g.class_names[k] if k >= 0 else '-'}" for g, k in zip(spec.groups, label[t])]
        f = flag_names(int(flags[t]))
        frame_notes.append(f"#{t}  {time_s[t]:.2f} s  " + "; ".join(labs) + (f"  [{f}]" if f else ""))
    return view_notes, frame_notes
