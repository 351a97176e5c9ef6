"""One interface over the 2D pose backends, for several views at once.

``PoseEstimator(backend, views)`` keeps one tracker per view; calling it with one image per view
returns Halpe-26 keypoints ``(V, 26, 2)`` (image pixels, NaN where not found) and confidences
``(V, 26)``, the augmenter's input names whatever the backend:

* ``blazepose`` (default; MediaPipe's models, ``humar pose install``): detector once, then tracked
  from its own landmarks; :func:`humar_jax.pose.blazepose.to_halpe26`;
* ``rtmpose`` (``pose_model``: the user's Halpe-26 or COCO-17 RTMPose ONNX): top-down from the
  previous frame's keypoints; where there are none, BlazePose's detector gives the person box (the
  ROI's square). COCO-17 models leave the Halpe-only points NaN, ``Hip`` synthesised.
"""

from __future__ import annotations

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
    def __init__(self, backend: str = "blazepose", views: int = 1, pose_model=None, models=None):
        check_backend(backend, pose_model)
        from humar_jax.pose.blazepose import BlazePose

        self.backend = backend
        self.pose_model = pose_model
        self._blaze = [BlazePose(models) for _ in range(views)]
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

    def __call__(self, images, views=None) -> tuple[np.ndarray, np.ndarray]:
        """Halpe-26 ``(xy (n, 26, 2), conf (n, 26))`` of ``images``, one per view; ``views``: which
        view (tracker) each image is, when not all views have a frame (default ``0..n-1``)."""
        from humar_jax.pose.blazepose import to_halpe26

        views = range(len(images)) if views is None else views
        xy = np.full((len(images), 26, 2), np.nan)
        conf = np.zeros((len(images), 26))
        for i, (v, img) in enumerate(zip(views, images)):
            if self.backend == "blazepose":
                lm, _ = self._blaze[v](img)
                if lm is not None:
                    xy[i], conf[i] = to_halpe26(lm)
            else:
                xy[i], conf[i] = self._rtmpose_view(v, img)
        return xy, conf

    @property
    def detector_runs(self) -> list[int]:
        return [b.detections for b in self._blaze]
