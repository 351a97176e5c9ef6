"""A contact sheet of 2D detections: a few frames per camera with the Halpe-26 skeleton drawn, for a
person to check the pose stage at a glance (mirrored limbs, a lost person, a wrong box)."""

from __future__ import annotations

import numpy as np

#: Colours (BGR): left limbs blue, right limbs orange, midline and widths grey.
_LEFT, _RIGHT, _MID = (230, 120, 30), (30, 140, 255), (200, 200, 200)


def draw_skeleton(image_bgr: np.ndarray, xy: np.ndarray, conf: np.ndarray, min_conf: float = 0.3) -> np.ndarray:
    """A copy of ``image_bgr`` with the Halpe-26 bones and points of ``xy (26, 2)`` drawn."""
    import cv2

    from humar_jax.skeletons import HALPE26, bones

    img = image_bgr.copy()
    th = max(2, int(round(max(img.shape[:2]) / 300)))
    ok = np.isfinite(xy).all(axis=1) & (conf >= min_conf)
    for a, b, _ in bones(HALPE26.names):
        if ok[a] and ok[b]:
            name = HALPE26.names[b]
            col = _LEFT if name.startswith("L") else _RIGHT if name.startswith("R") else _MID
            cv2.line(img, tuple(int(v) for v in xy[a]), tuple(int(v) for v in xy[b]), col, th, cv2.LINE_AA)
    for k in np.flatnonzero(ok):
        cv2.circle(img, tuple(int(v) for v in xy[k]), th + 1, (255, 255, 255), -1, cv2.LINE_AA)
    return img


def put_label(img: np.ndarray, text: str, origin, font_scale: float) -> None:
    """Write ``text`` on ``img`` at ``origin`` (x, y of its baseline), white outlined in black:
    readable on any frame."""
    import cv2

    for colour, width in (((0, 0, 0), 3), ((255, 255, 255), 1)):
        cv2.putText(img, text, origin, cv2.FONT_HERSHEY_SIMPLEX, font_scale, colour, width, cv2.LINE_AA)


def contact_sheet(frames, names, path, height: int = 480) -> None:
    """``frames``: ``[(index, images per view, xy (V, 26, 2), conf (V, 26))]`` -> one PNG, a row per
    camera, a column per frame, each tile labelled."""
    import cv2

    rows = []
    for v, name in enumerate(names):
        tiles = []
        for i, images, xy, conf in frames:
            img = draw_skeleton(images[v], xy[v], conf[v])
            s = height / img.shape[0]
            img = cv2.resize(img, (int(round(img.shape[1] * s)), height), interpolation=cv2.INTER_AREA)
            found = int((conf[v] > 0).sum())
            put_label(img, f"{name} #{i}: {found}/26", (6, 20), 0.5)
            tiles.append(img)
        rows.append(np.concatenate(tiles, axis=1))
    w = max(r.shape[1] for r in rows)
    sheet = np.concatenate([np.pad(r, ((0, 0), (0, w - r.shape[1]), (0, 0))) for r in rows], axis=0)
    if not cv2.imwrite(str(path), sheet):
        from humar_jax.errors import OutputFileError

        raise OutputFileError(f"cannot write {path}")
