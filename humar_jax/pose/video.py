"""Synchronised frames from several videos (or OpenCV cameras), paired by timestamp.

Each source is read with OpenCV; a frame's time is its container timestamp (``CAP_PROP_POS_MSEC``,
falling back to ``index / fps``). :meth:`VideoSet.frames` yields one frame per source whose times
lie within half a frame period of each other: a source that is ahead waits, a source that lags
skips its older frames (counted in ``skipped``), so a video that starts later, drops frames or runs
at another rate is paired, not shifted.
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterable, Iterator, Sequence

import numpy as np

from humar_jax.errors import InputFileError
from humar_jax.safe_io import native_stderr_silenced

#: Most sources at once.
MAX_VIEWS = 16


class VideoSet:
    """``sources``: video paths, or integers (camera indices). Opened and checked at once."""

    def __init__(self, sources: Sequence):
        import cv2

        if not 1 <= len(sources) <= MAX_VIEWS:
            raise InputFileError(f"give 1-{MAX_VIEWS} videos, got {len(sources)}")
        self.sources = list(sources)
        self.caps, self.fps, self.sizes, self.counts = [], [], [], []
        for s in self.sources:
            if not isinstance(s, int) and not Path(s).is_file():
                raise InputFileError(f"--video {s}: no such file")
            with native_stderr_silenced():  # FFmpeg logs its complaints about a bad file to fd 2
                cap = cv2.VideoCapture(s if isinstance(s, int) else str(s))
                ok, first = cap.read() if cap.isOpened() else (False, None)
            if not ok:
                cap.release()
                raise InputFileError(f"--video {s}: OpenCV cannot read a frame from it (not a video, or a codec "
                                     "this OpenCV lacks)")
            cap.set(cv2.CAP_PROP_POS_FRAMES, 0)
            fps = cap.get(cv2.CAP_PROP_FPS)
            if not (np.isfinite(fps) and 0.5 <= fps <= 1000):
                cap.release()
                raise InputFileError(f"--video {s}: its frame rate {fps!r} is not usable")
            self.caps.append(cap)
            self.fps.append(float(fps))
            self.sizes.append((first.shape[1], first.shape[0]))
            self.counts.append(int(cap.get(cv2.CAP_PROP_FRAME_COUNT)))
        self.skipped = [0] * len(self.caps)

    @property
    def names(self) -> list[str]:
        return [f"cam{s:02d}" if isinstance(s, int) else Path(s).stem for s in self.sources]

    def _read(self, v: int, index: int):
        import cv2

        ok, img = self.caps[v].read()
        if not ok:
            return None
        t = self.caps[v].get(cv2.CAP_PROP_POS_MSEC) / 1e3
        stamped = np.isfinite(t) and (t > 0 or index == 0)  # else the container has no timestamps
        return (t if stamped else index / self.fps[v]), img

    def frames(self, limit: int | None = None) -> Iterator[tuple[int, np.ndarray, list[np.ndarray]]]:
        """``(pair index, times (V,) s, images)`` until a source ends (or ``limit`` pairs)."""
        tol = 0.5 / max(self.fps)
        idx = [0] * len(self.caps)
        cur = []
        for v in range(len(self.caps)):
            cur.append(self._read(v, 0))
        n = 0
        while all(c is not None for c in cur) and (limit is None or n < limit):
            times = np.array([c[0] for c in cur])
            lead = times.max()
            late = [v for v in range(len(cur)) if times[v] < lead - tol]
            if late:
                for v in late:
                    idx[v] += 1
                    self.skipped[v] += 1
                    cur[v] = self._read(v, idx[v])
                continue
            yield n, times, [c[1] for c in cur]
            n += 1
            for v in range(len(cur)):
                idx[v] += 1
                cur[v] = self._read(v, idx[v])

    def close(self) -> None:
        for c in self.caps:
            c.release()


def prefetch(items: Iterable, depth: int = 2) -> Iterator:
    """``items`` read ahead by a background thread, at most ``depth`` waiting: video decoding then
    overlaps the pose stage instead of adding to it. Same items, same order; an exception in the
    reader is raised here, at the item where it happened; closing the generator (or leaving the loop)
    stops the reader."""
    import queue
    import threading

    if depth < 1:
        raise ValueError(f"prefetch depth must be >= 1, got {depth}")
    q: queue.Queue = queue.Queue(maxsize=depth)
    stop = threading.Event()
    end, failed = object(), object()

    def put(x) -> bool:
        while not stop.is_set():
            try:
                q.put(x, timeout=0.05)
                return True
            except queue.Full:
                continue
        return False

    def reader():
        try:
            for x in items:
                if not put((None, x)):
                    return
            put((end, None))
        except BaseException as exc:  # handed to the consumer, raised there
            put((failed, exc))

    th = threading.Thread(target=reader, name="humar-prefetch", daemon=True)
    th.start()
    try:
        while True:
            tag, x = q.get()
            if tag is end:
                return
            if tag is failed:
                raise x
            yield x
    finally:
        stop.set()
        th.join(timeout=5.0)
