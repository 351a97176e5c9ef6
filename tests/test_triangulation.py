"""Triangulation against independent references: OpenCV, a NumPy float64 SVD DLT, a loop
implementation of Pose2Sim's camera-exclusion rule, closed forms, and the CMU Panoptic ground truth."""

from __future__ import annotations

import itertools
import json

import cv2
import jax
import jax.numpy as jnp
import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import require, require_glob
from humar_jax.camera import model as cameras
from humar_jax.triangulation import TriangulationConfig, fill_gaps, subset_table, triangulate

N_POINTS = 8  # keypoints per test case: one compiled shape for most tests


# ------------------------------------------------------------------------------------------------
# helpers (plain NumPy, float64)
# ------------------------------------------------------------------------------------------------

def random_rig_np(rng, n_views, target=(0.0, 0.0, 1.0), dist_m=(2.5, 5.0), spread_deg=70.0, dist=None):
    """Cameras on a sphere cap around ``target``, looking at it; returns NumPy (K, D, R, t)."""
    Ks, Ds, Rs, ts = [], [], [], []
    for _ in range(n_views):
        az = np.deg2rad(rng.uniform(-spread_deg, spread_deg))
        el = np.deg2rad(rng.uniform(-15, 25))
        d = rng.uniform(*dist_m)
        pos = np.asarray(target) + d * np.array([np.sin(az) * np.cos(el), -np.cos(az) * np.cos(el), np.sin(el)])
        f = rng.uniform(900, 2000)
        K = cameras.intrinsic_matrix(f, f * rng.uniform(0.98, 1.02), rng.uniform(900, 1020), rng.uniform(500, 580))
        cam = cameras.look_at_camera(pos, target, K, dist)
        Ks.append(np.asarray(cam.K[0], float)), Ds.append(np.asarray(cam.dist[0], float))
        Rs.append(np.asarray(cam.R_cam_world[0], float)), ts.append(np.asarray(cam.t_cam_world_m[0], float))
    return np.stack(Ks), np.stack(Ds), np.stack(Rs), np.stack(ts)


def rig_of(parts):
    return cameras.make_rig(*parts)


def proj_matrices(parts):
    K, _, R, t = parts
    return np.einsum("vij,vjk->vik", K, np.concatenate([R, t[:, :, None]], axis=-1))


def pinhole_np(P, p):
    """``(V, 3, 4)``, ``(..., 3)`` -> ``(..., V, 2)``."""
    X = np.concatenate([p, np.ones(p.shape[:-1] + (1,))], axis=-1)
    x = np.einsum("vij,...j->...vi", P, X)
    return x[..., :2] / x[..., 2:]


def dlt_svd_np(P, uv, w):
    """Pose2Sim's weighted DLT: rows w (P0 - u P2), w (P1 - v P2) of raw pixels, SVD null vector."""
    A = []
    for v in range(len(P)):
        A.append(w[v] * (P[v, 0] - uv[v, 0] * P[v, 2]))
        A.append(w[v] * (P[v, 1] - uv[v, 1] * P[v, 2]))
    X = np.linalg.svd(np.asarray(A))[2][-1]
    return X[:3] / X[3]


def pose2sim_rule_np(P, uv, conf, min_conf, max_err, min_views):
    """Loop re-statement of Pose2Sim's ``triangulation_from_best_cameras`` (no L/R swap)."""
    V = len(P)
    ok = np.isfinite(conf) & (conf >= min_conf) & (conf != 0) & np.isfinite(uv).all(-1)
    err_min, best = np.inf, None
    k = 0
    while err_min > max_err and V - k >= min_views:
        combos = list(itertools.combinations(range(V), k))
        worst_excluded = max(int(np.sum(~ok | np.isin(np.arange(V), c))) for c in combos)
        if worst_excluded > V - min_views:
            break
        errs, sols = [], []
        for c in combos:
            keep = ok & ~np.isin(np.arange(V), c)
            q = dlt_svd_np(P[keep], uv[keep], conf[keep])
            e = np.mean(np.linalg.norm(pinhole_np(P[keep], q) - uv[keep], axis=-1))
            errs.append(e), sols.append((q, keep))
        err_min = float(np.nanmin(errs))
        best = sols[int(np.nanargmin(errs))]
        k += 1
    if best is None or err_min > max_err:
        return np.full(3, np.nan), np.zeros(V, bool)
    return best


def noisy_scene(seed, n_views, spread_m, noise_px, n_points=N_POINTS):
    """Random rig, points around (0, 0, 1) and their pinhole pixels plus Gaussian noise.

    Returns ``(rng, parts, P, p (n, 3), uv (n, V, 2))``.
    """
    rng = np.random.default_rng(seed)
    parts = random_rig_np(rng, n_views)
    P = proj_matrices(parts)
    p = rng.normal(size=(n_points, 3)) * spread_m + [0, 0, 1.0]
    uv = pinhole_np(P, p) + rng.normal(scale=noise_px, size=(n_points, n_views, 2))
    return rng, parts, P, p, uv


def views_first(uv_kv):
    """``(..., K, V, 2)`` -> ``(..., V, K, 2)`` (the layout triangulate takes)."""
    return np.swapaxes(uv_kv, -3, -2)


# ------------------------------------------------------------------------------------------------
# references
# ------------------------------------------------------------------------------------------------

def test_two_views_equal_cv2_triangulate_points():
    with jax.enable_x64(True):
        _, parts, P, p, uv = noisy_scene(1, 2, 0.4, 0.0)  # uv (K, V, 2), noise-free
        res = triangulate(rig_of(parts), views_first(uv), np.ones((2, N_POINTS)), TriangulationConfig(min_confidence=0.1))
        X = cv2.triangulatePoints(P[0], P[1], uv[:, 0].T.copy(), uv[:, 1].T.copy())
        p_cv = (X[:3] / X[3]).T
        got = np.asarray(res.p_world_m)
        assert got.dtype == np.float64
        assert np.all(np.asarray(res.valid))
        rel = np.linalg.norm(got - p_cv, axis=-1) / np.linalg.norm(p_cv, axis=-1)
        assert rel.max() < 1e-6, rel.max()
        assert np.abs(got - p).max() < 1e-9
    # the float32 default path is within a few float32 roundings of OpenCV's float64 answer
    res32 = triangulate(rig_of(parts), views_first(uv).astype(np.float32), np.ones((2, N_POINTS), np.float32))
    rel32 = np.linalg.norm(np.asarray(res32.p_world_m, float) - p_cv, axis=-1) / np.linalg.norm(p_cv, axis=-1)
    assert rel32.max() < 5e-6, rel32.max()


def test_n_views_equal_numpy_svd_dlt_with_noise_and_weights():
    V = 5
    rng, parts, P, p, uv = noisy_scene(2, V, 0.4, 3.0)
    conf = rng.uniform(0.35, 1.0, size=(N_POINTS, V))
    ref = np.stack([dlt_svd_np(P, uv[k], conf[k]) for k in range(N_POINTS)])
    with jax.enable_x64(True):
        res64 = triangulate(rig_of(parts), views_first(uv), conf.T, TriangulationConfig())
        assert np.abs(np.asarray(res64.p_world_m) - ref).max() < 1e-9
        err_ref = np.linalg.norm(pinhole_np(P, ref) - uv, axis=-1).mean(-1)
        np.testing.assert_allclose(np.asarray(res64.reproj_px), err_ref, rtol=1e-8)
    # float32: the conditioned solve stays within 20 um of the float64 SVD solution
    res32 = triangulate(rig_of(parts), views_first(uv).astype(np.float32), conf.T.astype(np.float32))
    assert np.asarray(res32.p_world_m).dtype == np.float32
    assert np.abs(np.asarray(res32.p_world_m) - ref).max() < 2e-5


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**31 - 1), n_views=st.sampled_from([2, 3, 4]),
       spread_deg=st.sampled_from([0.3, 2.0, 20.0, 80.0]), far=st.booleans())
def test_round_trip_random_rigs(seed, n_views, spread_deg, far):
    """project -> triangulate over random rigs, from near-degenerate (0.3 deg) to wide baselines."""
    rng = np.random.default_rng(seed)
    target = (30.0, -20.0, 1.0) if far else (0.0, 0.0, 1.0)  # far from the world origin
    parts = random_rig_np(rng, n_views, target=target, spread_deg=spread_deg)
    P = proj_matrices(parts)
    p = rng.normal(size=(N_POINTS, 3)) * 0.3 + np.asarray(target)
    uv = pinhole_np(P, p)
    conf = np.ones((n_views, N_POINTS))
    with jax.enable_x64(True):
        res = triangulate(rig_of(parts), views_first(uv), conf)
        err = np.linalg.norm(np.asarray(res.p_world_m) - p, axis=-1)
        assert np.all(np.asarray(res.valid))
        assert err.max() < 1e-6, (err.max(), spread_deg)
    res32 = triangulate(rig_of(parts), views_first(uv).astype(np.float32), conf.astype(np.float32))
    valid = np.asarray(res32.valid)
    err32 = np.linalg.norm(np.asarray(res32.p_world_m, float) - p, axis=-1)
    assert np.all(np.isnan(err32[~valid])), "invalid points must be NaN"
    # float32 (conditioned DLT): never garbage; >= 2 deg spreads triangulate to well under a mm
    assert np.all(err32[valid] < (1e-3 if spread_deg >= 2.0 else 2e-2)), err32[valid].max()
    if spread_deg >= 2.0:
        assert valid.mean() == 1.0


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**31 - 1), k1=st.floats(-0.35, 0.1), k2=st.floats(-0.05, 0.1),
       p12=st.tuples(st.floats(-2e-3, 2e-3), st.floats(-2e-3, 2e-3)))
def test_round_trip_with_lens_distortion_through_opencv(seed, k1, k2, p12):
    """cv2.projectPoints with distortion -> triangulate(undistort=True) recovers the points (float64)."""
    rng = np.random.default_rng(seed)
    dist = np.array([k1, k2, p12[0], p12[1], 0.0])
    K, D, R, t = parts = random_rig_np(rng, 3, dist=dist)
    p = rng.normal(size=(N_POINTS, 3)) * 0.3 + [0, 0, 1.0]
    uv = np.stack([cv2.projectPoints(p, cv2.Rodrigues(R[v])[0], t[v], K[v], D[v])[0][:, 0] for v in range(3)])
    with jax.enable_x64(True):
        res = triangulate(rig_of(parts), uv, np.ones((3, N_POINTS)), TriangulationConfig(undistort=True))
        assert np.asarray(res.valid).all()
        # 1 um: the 10 fixed-point undistortion iterations leave up to ~1e-7 m at strong barrel
        # distortion (1.03e-7 m found by a CI run at k1 near -0.35); well-conditioned cases reach 1e-9
        assert np.abs(np.asarray(res.p_world_m) - p).max() < 1e-6


def test_zero_baseline_is_flagged_not_garbage():
    """Two cameras at the same place (rays coincide): no depth, so NaN and valid=False in both precisions."""
    rng = np.random.default_rng(11)
    K, D, R, t = random_rig_np(rng, 1)
    parts = (np.repeat(K, 2, 0), np.repeat(D, 2, 0), np.repeat(R, 2, 0), np.repeat(t, 2, 0))
    p = rng.normal(size=(N_POINTS, 3)) * 0.3 + [0, 0, 1.0]
    uv = views_first(pinhole_np(proj_matrices(parts), p))
    res32 = triangulate(rig_of(parts), uv.astype(np.float32), np.ones((2, N_POINTS), np.float32))
    assert not np.asarray(res32.valid).any() and np.isnan(np.asarray(res32.p_world_m)).all()
    with jax.enable_x64(True):
        res64 = triangulate(rig_of(parts), uv, np.ones((2, N_POINTS)))
        assert not np.asarray(res64.valid).any() and np.isnan(np.asarray(res64.p_world_m)).all()


def test_batch_axes_and_vmap_match_single_calls():
    rng = np.random.default_rng(3)
    parts = random_rig_np(rng, 3)
    P = proj_matrices(parts)
    p = rng.normal(size=(2, 4, N_POINTS, 3)) * 0.3 + [0, 0, 1.0]
    uv = views_first(pinhole_np(P, p) + rng.normal(size=p.shape[:-1] + (3, 2)))
    conf = rng.uniform(0.5, 1.0, size=uv.shape[:-1])
    rig = rig_of(parts)
    batched = triangulate(rig, uv, conf)
    assert batched.p_world_m.shape == (2, 4, N_POINTS, 3) and batched.views_used.shape == (2, 4, N_POINTS, 3)
    mapped = jax.vmap(lambda a, c: triangulate(rig, a, c))(uv.reshape((8,) + uv.shape[2:]), conf.reshape((8,) + conf.shape[2:]))
    np.testing.assert_allclose(np.asarray(mapped.p_world_m).reshape(batched.p_world_m.shape),
                               np.asarray(batched.p_world_m), atol=1e-6)
    single = triangulate(rig, uv[1, 2], conf[1, 2])
    np.testing.assert_allclose(np.asarray(single.p_world_m), np.asarray(batched.p_world_m)[1, 2], atol=1e-6)
    # independent streams: a batch of rigs (vmap over the rig pytree)
    other = rig_of(random_rig_np(rng, 3))
    rigs = jax.tree_util.tree_map(lambda a, b: jnp.stack([a, b]), rig, other)
    streams = jax.vmap(lambda r, a, c: triangulate(r, a, c))(rigs, uv[:, 0], conf[:, 0])
    np.testing.assert_allclose(np.asarray(streams.p_world_m)[0], np.asarray(batched.p_world_m)[0, 0], atol=1e-6)
    alone = triangulate(other, uv[1, 0], conf[1, 0])
    np.testing.assert_allclose(np.asarray(streams.p_world_m)[1], np.asarray(alone.p_world_m), atol=1e-6)


def test_gradient_in_pixels_is_finite_and_matches_finite_differences():
    with jax.enable_x64(True):
        _, parts, _, _, uv = noisy_scene(4, 3, 0.3, 1.0)
        uv = jnp.asarray(views_first(uv))
        conf = jnp.ones((3, N_POINTS))
        conf = conf.at[2, 0].set(0.0)  # a masked view: its gradient must be 0, not NaN
        rig = rig_of(parts)
        f = lambda a: jnp.nansum(triangulate(rig, a, conf).p_world_m[:, 2])  # noqa: E731
        g = np.asarray(jax.grad(f)(uv))
        assert np.all(np.isfinite(g)) and g[2, 0].tolist() == [0.0, 0.0]
        e = np.zeros(uv.shape)
        e[1, 3, 0] = 1e-5
        fd = (f(uv + e) - f(uv - e)) / 2e-5
        assert abs(fd - g[1, 3, 0]) < 1e-6 * max(1.0, abs(fd))


# ------------------------------------------------------------------------------------------------
# masking, exclusion, refinement
# ------------------------------------------------------------------------------------------------

def test_masking_nan_and_too_few_views():
    rng = np.random.default_rng(5)
    parts = random_rig_np(rng, 3)
    P = proj_matrices(parts)
    p = rng.normal(size=(N_POINTS, 3)) * 0.3 + [0, 0, 1.0]
    uv = views_first(pinhole_np(P, p))  # (V, K, 2)
    conf = np.ones((3, N_POINTS))
    conf[0, 0] = 0.2  # below the threshold: masked
    uv[1, 1] = np.nan  # missing pixel: masked
    conf[2, 2] = np.nan  # missing confidence: masked
    conf[0, 3], conf[1, 3] = 0.1, 0.0  # two of three masked: too few views
    uv[:, 4] = np.nan  # seen by nobody
    res = triangulate(rig_of(parts), uv.astype(np.float32), conf.astype(np.float32),
                      TriangulationConfig(min_confidence=0.3))
    valid = np.asarray(res.valid)
    used = np.asarray(res.views_used)
    assert valid.tolist() == [True, True, True, False, False, True, True, True]
    assert used[0].tolist() == [False, True, True] and used[1].tolist() == [True, False, True]
    assert used[2].tolist() == [True, True, False] and not used[3].any() and not used[4].any()
    pw = np.asarray(res.p_world_m)
    assert np.all(np.isnan(pw[~valid])) and np.all(np.isnan(np.asarray(res.reproj_px)[~valid]))
    assert np.all(np.isfinite(pw[valid]))
    assert np.abs(pw[valid] - p[valid]).max() < 2e-4
    # min_views = 3: the points with a masked view become invalid
    res3 = triangulate(rig_of(parts), uv.astype(np.float32), conf.astype(np.float32), TriangulationConfig(min_views=3))
    assert np.asarray(res3.valid).tolist() == [False, False, False, False, False, True, True, True]


def test_exclusion_drops_the_corrupted_view():
    V = 4
    _, parts, P, p, uv = noisy_scene(6, V, 0.3, 0.5)
    bad_view = np.arange(N_POINTS) % V
    uv[np.arange(N_POINTS), bad_view] += 120.0  # one corrupted view per point
    cfg = TriangulationConfig(min_confidence=0.3, max_reproj_px=5.0)
    res = triangulate(rig_of(parts), views_first(uv), np.ones((V, N_POINTS)), cfg)
    used = np.asarray(res.views_used)
    assert np.asarray(res.valid).all()
    np.testing.assert_array_equal(used, np.arange(V)[None, :] != bad_view[:, None])
    assert np.linalg.norm(np.asarray(res.p_world_m) - p, axis=-1).max() < 5e-3
    assert np.asarray(res.reproj_px).max() < 5.0
    # without exclusion, the corrupted view ruins the point
    plain = triangulate(rig_of(parts), views_first(uv), np.ones((V, N_POINTS)), TriangulationConfig())
    assert np.linalg.norm(np.asarray(plain.p_world_m) - p, axis=-1).min() > 5e-3


def test_exclusion_matches_pose2sim_rule_loop_reference():
    """Random corruption, low confidences and thresholds: same subsets and points as the loop rule."""
    V, n = 4, 64
    rng, parts, P, p, uv = noisy_scene(7, V, 0.3, 2.0, n_points=n)
    uv += (rng.uniform(size=(n, V, 1)) < 0.3) * rng.normal(scale=40.0, size=(n, V, 2))
    conf = rng.uniform(0.0, 1.0, size=(n, V))
    conf[rng.uniform(size=(n, V)) < 0.1] = 0.0
    for min_views, thr in ((2, 8.0), (3, 10.0)):
        with jax.enable_x64(True):
            res = triangulate(rig_of(parts), views_first(uv), conf.T,
                              TriangulationConfig(min_confidence=0.3, max_reproj_px=thr, min_views=min_views))
            got_p, got_used, got_valid = (np.asarray(res.p_world_m), np.asarray(res.views_used), np.asarray(res.valid))
        for k in range(n):
            q, keep = pose2sim_rule_np(P, uv[k], conf[k], 0.3, thr, min_views)
            assert got_valid[k] == np.isfinite(q).all(), k
            np.testing.assert_array_equal(got_used[k], keep)
            if got_valid[k]:
                assert np.abs(got_p[k] - q).max() < 1e-9
        assert 0.1 < got_valid.mean() < 0.9  # the case mixes accepted and rejected points


def test_subset_table_order_is_itertools_combinations():
    keep, level = subset_table(4, 2, True)
    removed = [tuple(np.flatnonzero(~row)) for row in keep]
    expected = [c for k in range(3) for c in itertools.combinations(range(4), k)]
    assert removed == expected and level.tolist() == [len(c) for c in expected]
    assert subset_table(2, 2, True)[0].shape == (1, 2)


def test_gauss_newton_refinement_lowers_reprojection_error_with_distortion():
    rng = np.random.default_rng(8)
    V = 3
    dist = np.array([-0.25, 0.08, 0.001, -0.001, 0.0])
    parts = random_rig_np(rng, V, dist=dist)
    rig = rig_of(parts)
    p = rng.normal(size=(N_POINTS, 3)) * 0.4 + [0, 0, 1.0]
    uv_np, _ = cameras.project(rig, jnp.asarray(p, jnp.float32))
    uv = np.swapaxes(np.asarray(uv_np), -3, -2) + rng.normal(scale=0.3, size=(V, N_POINTS, 2))
    conf = np.ones((V, N_POINTS), np.float32)
    lin = triangulate(rig, uv.astype(np.float32), conf, TriangulationConfig())
    gn = triangulate(rig, uv.astype(np.float32), conf, TriangulationConfig(refine_steps=5))
    und = triangulate(rig, uv.astype(np.float32), conf, TriangulationConfig(undistort=True, refine_steps=5))

    def full_reproj(pw):  # independent of the library: cv2.projectPoints with the distortion
        K, D, R, t = parts
        out = []
        for v in range(V):
            x, _ = cv2.projectPoints(np.asarray(pw, float), cv2.Rodrigues(R[v])[0], t[v], K[v], D[v])
            out.append(np.linalg.norm(x[:, 0] - uv[v], axis=-1))
        return np.asarray(out)  # (V, K) pixel distances

    d_lin, d_gn = full_reproj(lin.p_world_m), full_reproj(gn.p_world_m)
    rms_lin, rms_gn = np.sqrt(np.mean(d_lin**2, axis=0)), np.sqrt(np.mean(d_gn**2, axis=0))
    assert np.all(rms_gn <= rms_lin + 1e-4) and rms_gn.mean() < 0.5 * rms_lin.mean()  # GN's objective
    e_gn = d_gn.mean(axis=0)
    np.testing.assert_allclose(np.asarray(gn.reproj_px), e_gn, rtol=1e-3, atol=1e-3)
    err_lin = np.linalg.norm(np.asarray(lin.p_world_m) - p, axis=-1)
    err_gn = np.linalg.norm(np.asarray(gn.p_world_m) - p, axis=-1)
    assert err_gn.mean() < err_lin.mean() and err_gn.max() < 3e-3
    np.testing.assert_allclose(np.asarray(und.p_world_m), np.asarray(gn.p_world_m), atol=1e-4)


# ------------------------------------------------------------------------------------------------
# gap interpolation
# ------------------------------------------------------------------------------------------------

def test_fill_gaps_is_exact_on_cubics_and_keeps_long_gaps():
    t = np.arange(60.0)
    traj = np.stack([0.001 * t**3 - 0.02 * t**2 + t, 2 - 0.5 * t, 0.0001 * t**3 + 1], axis=-1)  # (60, 3)
    p = np.repeat(traj[:, None], 2, axis=1)
    p[[0, 1, 20, 21, 22], 0] = np.nan  # short gaps (one at the start: extrapolated)
    p[30:45, 1] = np.nan  # 15 frames > 10: kept missing
    filled, was = fill_gaps(p, "cubic", 10)
    np.testing.assert_allclose(filled[[0, 1, 20, 21, 22], 0], traj[[0, 1, 20, 21, 22]], rtol=1e-9, atol=1e-9)
    assert np.isnan(filled[30:45, 1]).all() and was[[0, 1, 20, 21, 22], 0].all() and not was[:, 1].any()
    lin, _ = fill_gaps(p, "linear", 10)
    np.testing.assert_allclose(lin[21, 0], 0.5 * (traj[19] + traj[23]), rtol=1e-12)
    none, was_none = fill_gaps(p, "none", 10)
    assert np.isnan(none[20, 0]).all() and not was_none.any()


# ------------------------------------------------------------------------------------------------
# CMU Panoptic: real HD cameras, 3D ground truth projected with distortion + 2 px noise
# ------------------------------------------------------------------------------------------------

# six HD cameras around the dome that see the whole body in these frames
PANOPTIC_CAMERAS = ["00_02", "00_05", "00_07", "00_12", "00_17", "00_22"]


def test_panoptic_hd_cameras_2px_noise(shared_data):
    from humar_jax.camera.io import read_calibration_world

    seq = shared_data / "panoptic" / "160906_band2"
    calib = require(seq / "calibration_160906_band2.json")
    gt_files = require_glob(seq / "hdPose3d_stage1_coco19", "body3DScene_*.json")[:8]
    rig, frame = read_calibration_world(calib, cameras=PANOPTIC_CAMERAS)
    joints = []
    for f in gt_files:
        bodies = json.loads(f.read_text())["bodies"]
        j = np.asarray(bodies[0]["joints19"], float).reshape(19, 4)
        # Panoptic's y-down cm -> the Z-up metre world; low GT confidence -> drop
        joints.append(np.where(j[:, 3:] > 0.1, frame.to_world(j[:, :3] * 0.01), np.nan))
    p_gt = np.stack(joints)  # (T, 19, 3)
    rng = np.random.default_rng(9)
    # the ground truth through OpenCV's camera model (with the real lens distortion), then 2 px noise
    K, D, R, t = (np.asarray(a, float) for a in (rig.K, rig.dist, rig.R_cam_world, rig.t_cam_world_m))
    pts = np.nan_to_num(p_gt).reshape(-1, 3)
    uv = np.stack([cv2.projectPoints(pts, cv2.Rodrigues(R[v])[0], t[v], K[v], D[v])[0][:, 0]
                   for v in range(len(PANOPTIC_CAMERAS))], axis=0).reshape(len(PANOPTIC_CAMERAS), -1, 19, 2)
    uv = np.swapaxes(uv, 0, 1) + rng.normal(scale=2.0, size=(len(gt_files), len(PANOPTIC_CAMERAS), 19, 2))
    depth = np.einsum("vj,tkj->tvk", R[:, 2], np.nan_to_num(p_gt)) + t[None, :, 2, None]  # camera z
    w, h = np.asarray(rig.size_wh).T
    inside = ((uv[..., 0] >= 0) & (uv[..., 0] < w[:, None]) & (uv[..., 1] >= 0) & (uv[..., 1] < h[:, None])
              & (depth > 0))
    conf = np.where(inside & np.isfinite(p_gt[:, None, :, 0]), 1.0, 0.0).astype(np.float32)
    res = triangulate(rig, uv.astype(np.float32), conf, TriangulationConfig(undistort=True, refine_steps=3))
    err_mm = 1000 * np.linalg.norm(np.asarray(res.p_world_m) - p_gt, axis=-1)
    keep = np.isfinite(p_gt[..., 0])
    assert np.asarray(res.valid)[keep].mean() > 0.95
    e = err_mm[keep & np.asarray(res.valid)]
    median, p95 = np.median(e), np.percentile(e, 95)
    print(f"Panoptic 160906_band2, {len(PANOPTIC_CAMERAS)} HD cams, {e.size} joints, 2 px noise: "
          f"median {median:.2f} mm, p95 {p95:.2f} mm")
    assert median < 8.0 and p95 < 16.0
    # the lens distortion (k1 ~ -0.2) matters: a pinhole DLT of the raw pixels is far off
    raw = triangulate(rig, uv.astype(np.float32), conf, TriangulationConfig())
    assert np.nanmedian(1000 * np.linalg.norm(np.asarray(raw.p_world_m) - p_gt, axis=-1)) > 4 * median


def test_spread_gate_removes_a_stereo_left_right_swap():
    """A left/right swap in one view of the default 30 cm rig is epipolar-consistent: the
    reprojection error stays tiny while the point moves by metres; the spread gate catches it."""
    rig = cameras.default_stereo_rig()
    rng = np.random.default_rng(3)
    # a 1.7 m tall "person" around (0, 0, 1): N_POINTS points, two of them a symmetric L/R pair
    p = np.c_[rng.uniform(-0.25, 0.25, N_POINTS), rng.uniform(-0.1, 0.1, N_POINTS), rng.uniform(0.1, 1.7, N_POINTS)]
    p[1] = [-0.2, 0.0, 1.0]
    p[2] = [0.2, 0.0, 1.0]
    uv, _ = cameras.project(rig, jnp.asarray(p, jnp.float32))  # (K, V, 2)
    uv = np.swapaxes(np.asarray(uv), 0, 1).copy()  # (V, K, 2)
    uv[0, [1, 2]] = uv[0, [2, 1]]  # swap the pair in camera 0 only
    conf = np.ones(uv.shape[:2], np.float32)
    plain = triangulate(rig, uv, conf, TriangulationConfig())
    gated = triangulate(rig, uv, conf, TriangulationConfig(max_spread_m=1.5))
    err = np.linalg.norm(np.asarray(plain.p_world_m) - p, axis=-1)
    # one swapped point lands behind a camera (already invalid); the other is valid, metres off,
    # at sub-pixel reprojection error
    bad = np.asarray(plain.valid) & (err > 1.0)
    assert bad.sum() == 1 and bad[[1, 2]].any()
    assert np.asarray(plain.reproj_px)[bad][0] < 1.0
    valid = np.asarray(gated.valid)
    np.testing.assert_array_equal(valid, np.asarray(plain.valid) & ~bad)
    assert valid[[0, *range(3, N_POINTS)]].all()
    np.testing.assert_array_equal(np.asarray(gated.p_world_m)[valid], np.asarray(plain.p_world_m)[valid])
