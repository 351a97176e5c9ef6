"""2D keypoint detector model of HUMAR-S: what RTMPose-class detectors do to perfect projections.

Model (per view ``v``, frame ``t``, Halpe-26 keypoint ``k``; all rates per second so that a
dataset at 10 or 60 Hz shows the same behaviour per second):

* **Scale-aware spread.** The per-axis error std is ``sd_px[t, v, k] = rho * sigma_k * s_px[t, v]``
  with ``sigma_k`` the COCO / Halpe-26 OKS sigmas (the per-keypoint spread of human annotators,
  relative to the object scale; COCO API ``cocoeval.py``, MMPose ``halpe26`` metainfo) and
  ``s_px = sqrt(0.5 * bbox_w * bbox_h)`` the object scale (COCO's segmentation area ~ half the
  box). So hips (0.107) and ankles spread more than the nose (0.026), and the error in pixels
  shrinks with distance as the person does (heteroscedastic by keypoint type and distance).
* **View-consistent part.** A fraction ``shared_var`` of the variance is a 3D offset of the
  keypoint common to all views (both cameras see nearly the same image and the detector makes
  the same ambiguity), the rest is independent per view. This matters for a 30 cm baseline:
  independent errors alone would put tens of centimetres of depth error on every joint.
* **Temporal correlation**: both parts are AR(1) with time constant ``tau_s``
  (``phi = exp(-dt / tau_s)``), stationary std as above.
* **Occlusion**: a keypoint whose image lies inside the (slightly inflated) projected torso
  quadrilateral while being deeper than the torso (e.g. the far wrist behind the trunk) gets
  ``occluded_std_factor`` times the spread and a confidence in ``occluded_conf``.
* **Left/right swaps**: per view, a swap episode (all pairs, or the legs only) starts at
  ``swap_rate_hz`` (x ``1 + swap_side_gain`` when the shoulders are seen edge-on) and lasts
  ``swap_tau_s`` on average.
* **Dropouts**: ``dropout_rate_hz`` per keypoint per view: a low confidence and a gross error.
* **Confidence** of a visible keypoint follows its realised error like an OKS:
  ``0.35 + 0.6 exp(-d^2 / (2 (2 sigma_k s_px)^2))``; outside the image or behind the camera: 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from humar_jax.skeletons import HALPE26

#: OKS sigmas in Halpe-26 order: COCO-17 (cocoapi ``cocoeval.py``), then Head, Neck (0.026), Hip
#: (0.066) and the six foot points (0.079), as in MMPose / rtmlib's ``halpe26`` metainfo.
HALPE26_SIGMAS = np.array(
    [0.026, 0.025, 0.025, 0.035, 0.035, 0.079, 0.079, 0.072, 0.072, 0.062, 0.062, 0.107, 0.107,
     0.087, 0.087, 0.089, 0.089, 0.026, 0.026, 0.066, 0.079, 0.079, 0.079, 0.079, 0.079, 0.079]
)  # fmt: skip
assert HALPE26_SIGMAS.size == HALPE26.size


@dataclass(frozen=True)
class DetectorNoiseConfig:
    rho: float = 0.35  # error spread as a fraction of the annotators' (OKS sigma) spread
    shared_var: float = 0.95  # variance fraction common to all views (3D-consistent)
    tau_s: float = 0.12  # AR(1) time constant
    occluded_std_factor: float = 2.5
    occluded_conf: tuple[float, float] = (0.1, 0.45)
    torso_inflate: float = 1.15
    swap_rate_hz: float = 0.02
    swap_side_gain: float = 6.0
    swap_tau_s: float = 0.25
    dropout_rate_hz: float = 0.05
    dropout_std_factor: float = 6.0
    enabled: bool = True

    def replace(self, **kw) -> "DetectorNoiseConfig":
        import dataclasses

        return dataclasses.replace(self, **kw)


def default_config() -> DetectorNoiseConfig:
    return DetectorNoiseConfig()


def clean_config() -> DetectorNoiseConfig:
    """Only the Gaussian AR(1) spread: no occlusion, swaps or dropouts (for checks and ablations)."""
    return DetectorNoiseConfig(occluded_std_factor=1.0, swap_rate_hz=0.0, dropout_rate_hz=0.0, occluded_conf=(1.0, 1.0))


def object_scale_px(uv_px: np.ndarray) -> np.ndarray:
    """``(T, V)`` COCO-like object scale ``sqrt(0.5 * w * h)`` of the keypoints' box; uv ``(T, V, K, 2)``."""
    w = np.ptp(uv_px[..., 0], axis=-1)
    h = np.ptp(uv_px[..., 1], axis=-1)
    return np.sqrt(0.5 * np.maximum(w, 1.0) * np.maximum(h, 1.0))


def keypoint_std_px(config: DetectorNoiseConfig, scale_px: np.ndarray) -> np.ndarray:
    """``(..., K)`` documented per-axis std of the Gaussian part, for object scales ``(...)``."""
    return config.rho * HALPE26_SIGMAS * np.asarray(scale_px)[..., None]


def ar1(rng: np.random.Generator, shape: tuple[int, ...], phi: float) -> np.ndarray:
    """Unit-variance stationary AR(1) along axis 0: ``e_t = phi e_{t-1} + sqrt(1 - phi^2) n_t``."""
    n = rng.standard_normal(shape)
    out = np.empty(shape)
    out[0] = n[0]
    c = np.sqrt(1.0 - phi * phi)
    for t in range(1, shape[0]):
        out[t] = phi * out[t - 1] + c * n[t]
    return out


def markov_episodes(rng: np.random.Generator, p_start: np.ndarray, p_stay: float) -> np.ndarray:
    """Boolean ``(T, ...)`` episodes: start with prob ``p_start[t]``, continue with prob ``p_stay``."""
    T = p_start.shape[0]
    u_start = rng.random(p_start.shape)
    u_stay = rng.random(p_start.shape)
    on = np.zeros(p_start.shape, dtype=bool)
    for t in range(T):
        prev = on[t - 1] if t else np.zeros(p_start.shape[1:], dtype=bool)
        on[t] = np.where(prev, u_stay[t] < p_stay, u_start[t] < p_start[t])
    return on


def shared_offsets_m(config, rng, kp_world_m, uv_px, depth_m, focal_px, rate_hz) -> np.ndarray:
    """``(T, K, 3)`` 3D offsets common to all views, std ``sqrt(shared_var) * sd_px * depth / f``."""
    T, V, K, _ = uv_px.shape
    s_px = object_scale_px(uv_px)  # (T, V)
    metres_per_px = np.mean(np.median(depth_m, axis=-1) / focal_px[None, :], axis=-1)  # (T,)
    sd_m = np.sqrt(config.shared_var) * keypoint_std_px(config, np.mean(s_px, axis=-1)) * metres_per_px[:, None]
    phi = float(np.exp(-1.0 / (rate_hz * config.tau_s)))
    return ar1(rng, (T, K, 3), phi) * sd_m[..., None]


def torso_occlusion(uv_px: np.ndarray, depth_m: np.ndarray, inflate: float) -> np.ndarray:
    """``(T, V, K)`` True where a keypoint projects inside the inflated torso quad and lies behind it."""
    ids = HALPE26.indices(("LShoulder", "RShoulder", "RHip", "LHip"))
    quad = uv_px[..., ids, :]  # (T, V, 4, 2)
    c = quad.mean(axis=-2, keepdims=True)
    quad = c + inflate * (quad - c)
    torso_depth = depth_m[..., ids].mean(axis=-1)  # (T, V)
    inside = np.zeros(uv_px.shape[:-1], dtype=bool)
    for tri in ((0, 1, 2), (0, 2, 3)):
        a, b, cc = (quad[..., i, None, :] for i in tri)
        p = uv_px

        def cross(o, x, y):
            return (x[..., 0] - o[..., 0]) * (y[..., 1] - o[..., 1]) - (x[..., 1] - o[..., 1]) * (y[..., 0] - o[..., 0])

        d1, d2, d3 = cross(a, b, p), cross(b, cc, p), cross(cc, a, p)
        neg = (d1 < 0) | (d2 < 0) | (d3 < 0)
        pos = (d1 > 0) | (d2 > 0) | (d3 > 0)
        inside |= ~(neg & pos)
    behind = depth_m > torso_depth[..., None] + 0.04
    occ = inside & behind
    occ[..., ids] = False
    return occ


def _swap_permutations() -> tuple[np.ndarray, np.ndarray]:
    full = HALPE26.flip_permutation
    legs = np.arange(HALPE26.size)
    for li, ri in HALPE26.lr_pairs:
        if HALPE26.names[li][1:] in ("Hip", "Knee", "Ankle", "BigToe", "SmallToe", "Heel"):
            legs[li], legs[ri] = ri, li
    return full, legs


def apply_2d_noise(config, rng, uv_shared_px, uv_gt_px, depth_m, size_wh, lateral, rate_hz):
    """Per-view part of the detector model.

    Args:
        uv_shared_px: ``(T, V, K, 2)`` projections of the keypoints moved by the shared 3D offsets.
        uv_gt_px: ``(T, V, K, 2)`` exact projections; ``depth_m`` ``(T, V, K)``.
        size_wh: ``(V, 2)`` image sizes; ``lateral`` ``(T, V)`` in [0, 1], 1 = shoulders edge-on.
    Returns:
        ``(uv_px (T, V, K, 2), conf (T, V, K), flags)`` with ``flags`` a dict of boolean masks
        ``occluded``, ``swapped`` ``(T, V)``, ``dropout``, ``out_of_image``.
    """
    T, V, K, _ = uv_gt_px.shape
    dt = 1.0 / rate_hz
    s_px = object_scale_px(uv_gt_px)
    sd = keypoint_std_px(config, s_px)  # (T, V, K)
    phi = float(np.exp(-dt / config.tau_s))
    indep = ar1(rng, (T, V, K, 2), phi) * (np.sqrt(1.0 - config.shared_var) * sd)[..., None]
    occ = torso_occlusion(uv_gt_px, depth_m, config.torso_inflate)
    extra = np.sqrt(max(config.occluded_std_factor**2 - 1.0, 0.0))
    indep += occ[..., None] * extra * sd[..., None] * ar1(rng, (T, V, K, 2), phi)
    p_drop = 1.0 - np.exp(-config.dropout_rate_hz * dt)
    drop = rng.random((T, V, K)) < p_drop
    indep += drop[..., None] * config.dropout_std_factor * sd[..., None] * rng.standard_normal((T, V, K, 2))
    uv = uv_shared_px + indep
    # left/right swaps (whole-body or legs-only episodes per view)
    p_swap = 1.0 - np.exp(-config.swap_rate_hz * (1.0 + config.swap_side_gain * lateral) * dt)
    swapped = markov_episodes(rng, p_swap, float(np.exp(-dt / config.swap_tau_s)) if config.swap_rate_hz > 0 else 0.0)
    legs_only = rng.random((T, V)) < 0.5
    full, legs = _swap_permutations()
    if swapped.any():
        uv_full, uv_legs = uv[:, :, full], uv[:, :, legs]
        uv = np.where((swapped & ~legs_only)[..., None, None], uv_full, np.where((swapped & legs_only)[..., None, None], uv_legs, uv))
    # confidence
    err = np.linalg.norm(uv - uv_gt_px, axis=-1)
    k_s = 2.0 * HALPE26_SIGMAS * s_px[..., None]
    conf = 0.35 + 0.6 * np.exp(-(err**2) / (2.0 * k_s**2))
    lo, hi = config.occluded_conf
    conf = np.where(occ, np.minimum(conf, rng.uniform(lo, hi, conf.shape)), conf)
    conf = np.where(drop, rng.uniform(0.0, 0.25, conf.shape), conf)
    W = np.asarray(size_wh, dtype=float)[None, :, None, 0]
    H = np.asarray(size_wh, dtype=float)[None, :, None, 1]
    out = (uv[..., 0] < 0) | (uv[..., 1] < 0) | (uv[..., 0] > W - 1) | (uv[..., 1] > H - 1) | (depth_m <= 0.05)
    conf = np.where(out, 0.0, conf)
    flags = dict(occluded=occ, swapped=swapped, dropout=drop, out_of_image=out)
    return uv, conf.astype(np.float32), flags
