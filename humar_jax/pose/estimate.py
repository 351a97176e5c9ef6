"""One interface over the 2D pose backends, for several views at once.

``PoseEstimator(backend, views)`` keeps one tracker per view; calling it with one image per view
returns Halpe-26 keypoints ``(V, 26, 2)`` (image pixels, NaN where not found) and confidences
``(V, 26)``, the augmenter's input names whatever the backend:

* ``blazepose`` (default; MediaPipe's models, ``humar pose install``): detector once, then tracked
  from its own landmarks; :func:`humar_jax.pose.blazepose.to_halpe26`;
* ``rtmpose`` (``pose_model``: the user's Halpe-26 or COCO-17 RTMPose ONNX): top-down from the
  previous frame's keypoints; where there are none, BlazePose's detector gives the person box (the
  ROI's square). COCO-17 models leave the Halpe-only points NaN, ``Hip`` synthesised.

With several views the views run concurrently, one worker thread per view (``parallel=True``, the
default): each view has its own tracker and LiteRT interpreters, and LiteRT, OpenCV and onnxruntime
release the GIL while they compute, so two views take about one view's time on two cores (measured
in ``experiments/bench_pipeline.py``). The results are the same as one after the other.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np

from humar_jax.errors import ConfigError

BACKENDS = ("blazepose", "rtmpose")
#: RTMPose keypoints below this score do not place the next frame's box.
BOX_MIN_SCORE = 0.3


def check_backend(backend: str, pose_model) -> None:
    """Refuse a backend / model combination that cannot run (before any file is opened)."""
    if backend not in BACKENDS:
        raise ConfigError(f"unknown pose backend {backend!r}; choose {' or '.join(BACKENDS)}")
    if backend == "rtmpose" and pose_model is None:
        raise ConfigError("the rtmpose backend needs --pose-model PATH (an RTMPose .onnx: see docs/pose.md)")
    if backend == "blazepose" and pose_model is not None:
        raise ConfigError("--pose-model is for the rtmpose backend (BlazePose uses the installed models)")


class PoseEstimator:
    def __init__(self, backend: str = "blazepose", views: int = 1, pose_model=None, models=None,
                 parallel: bool = True):
        check_backend(backend, pose_model)
        from humar_jax.pose.blazepose import BlazePose

        self.backend = backend
        self.pose_model = pose_model
        self._blaze = [BlazePose(models) for _ in range(views)]
        self._pool = ThreadPoolExecutor(views, thread_name_prefix="humar-pose") if parallel and views > 1 else None
        if backend == "rtmpose":
            from humar_jax.pose.rtmpose import RTMPose

            self._rtm = RTMPose(pose_model)
            self._boxes = [None] * views

    def _rtmpose_view(self, v: int, image: np.ndarray):
        from humar_jax.pose.blazepose import roi_from_points
        from humar_jax.pose.rtmpose import box_from_keypoints
        from humar_jax.skeletons import HALPE26, to_set

        box = self._boxes[v]
        if box is None:
            det = self._blaze[v].detect_people(image)
            if not len(det):
                return np.full((26, 2), np.nan), np.zeros(26)
            c, size, _ = roi_from_points(*det[0, 5:9].reshape(2, 2))
            half = size / 2 / 1.25  # the ROI without its margin: RTMPose's crop pads the box 1.25x itself
            box = np.concatenate([c - half, c + half])
        xy, score = self._rtm(image, box)
        h, w = image.shape[:2]
        nb = box_from_keypoints(xy, score, BOX_MIN_SCORE, (w, h))
        self._boxes[v] = nb
        ks = self._rtm.keypoint_set
        if ks.name != "halpe26":
            xy = to_set(xy, ks, HALPE26)
            score = np.nan_to_num(to_set(score[:, None], ks, HALPE26)[:, 0])
        conf = np.where(np.isfinite(xy).all(axis=1), np.clip(score, 0, 1), 0.0)
        return xy, conf

    def _view(self, v: int, image: np.ndarray):
        from humar_jax.pose.blazepose import to_halpe26

        if self.backend == "rtmpose":
            return self._rtmpose_view(v, image)
        lm, _ = self._blaze[v](image)
        return to_halpe26(lm) if lm is not None else (np.full((26, 2), np.nan), np.zeros(26))

    def __call__(self, images, views=None) -> tuple[np.ndarray, np.ndarray]:
        """Halpe-26 ``(xy (n, 26, 2), conf (n, 26))`` of ``images``, one per view; ``views``: which
        view (tracker) each image is, when not all views have a frame (default ``0..n-1``)."""
        views = list(range(len(images)) if views is None else views)
        if len(set(views)) != len(views):
            raise ValueError(f"each view at most once per call, got views {views}")
        if self._pool is not None and len(images) > 1:
            res = list(self._pool.map(self._view, views, images))
        else:
            res = [self._view(v, img) for v, img in zip(views, images)]
        xy = np.full((len(images), 26, 2), np.nan)
        conf = np.zeros((len(images), 26))
        for i, (a, c) in enumerate(res):
            xy[i], conf[i] = a, c
        return xy, conf

    def close(self) -> None:
        """Stop the worker threads (also at interpreter exit)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None

    @property
    def detector_runs(self) -> list[int]:
        return [b.detections for b in self._blaze]
