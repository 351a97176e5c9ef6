"""Forward kinematics of the 22-DoF model against independent references.

* a NumPy float64 re-implementation of the chain written here from the documented convention
  (ISB Z-X-Y joint sequences, signs, left = mirror of right), with SciPy rotation compositions;
* closed-form anatomical sign checks (knee flexion sends the ankle backwards, ...);
* central finite differences for the gradients (float64);
* the mirrored-motion sign test (``dofs.MIRROR_PERMUTATION``).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from humar_jax.body import topology as topo
from humar_jax.body.dofs import DOF_NAMES, MIRROR_PERMUTATION, dof_index
from humar_jax.body.fk import forward_kinematics, forward_kinematics_batch, forward_kinematics_jit
from humar_jax.body.segment_frames import angles_from_markers_jit
from humar_jax.body.limits import LIMITS_DEG, default_limits_deg
from humar_jax.body.model import MARKER_NAMES, default_model, to_numpy

# The convention as documented (docs/body_model.md): parent and (Z, X, Y) slots per segment, each a
# coordinate with its sign or a model constant (None) with the side's mirror sign.
_CHAIN = {"torso": ("pelvis", (("lumbar_flexion", -1), (None, 1), ("lumbar_rotation", 1)))}
for _s, _m in (("r", 1), ("l", -1)):
    _CHAIN[f"humerus_{_s}"] = ("torso", ((f"shoulder_flexion_{_s}", 1), (f"shoulder_abduction_{_s}", -_m),
                                         (f"shoulder_rotation_{_s}", _m)))
    _CHAIN[f"forearm_{_s}"] = (f"humerus_{_s}", ((f"elbow_flexion_{_s}", 1), (None, _m), (f"forearm_pronation_{_s}", _m)))
    _CHAIN[f"femur_{_s}"] = ("pelvis", ((f"hip_flexion_{_s}", 1), (f"hip_adduction_{_s}", _m), (f"hip_rotation_{_s}", _m)))
    _CHAIN[f"tibia_{_s}"] = (f"femur_{_s}", ((f"knee_flexion_{_s}", -1), (None, _m), (None, _m)))
    _CHAIN[f"foot_{_s}"] = (f"tibia_{_s}", ((f"ankle_dorsiflexion_{_s}", 1), (None, _m), (None, _m)))
_C = np.array([[0.0, 0, 1], [1, 0, 0], [0, 1, 0]])  # Y-up ground -> Z-up world


def fk_reference(m: dict, root: np.ndarray, q: np.ndarray):
    """NumPy float64 FK: returns (R (S,3,3), p (S,3), markers (43,3))."""
    names = topo.SEGMENT_NAMES
    R = {"pelvis": _C @ Rotation.from_euler("ZXY", root[3:6]).as_matrix()}
    p = {"pelvis": _C @ root[:3]}
    for seg in names[1:]:
        parent, slots = _CHAIN[seg]
        i = names.index(seg)
        ang = [sign * (q[dof_index(d)] if d is not None else m["joint_const_rad"][i, k]) for k, (d, sign) in enumerate(slots)]
        R[seg] = R[parent] @ Rotation.from_euler("ZXY", ang).as_matrix()
        p[seg] = p[parent] + R[parent] @ m["joint_offset_m"][i]
    Rs = np.stack([R[n] for n in names])
    ps = np.stack([p[n] for n in names])
    seg_of = topo.MARKER_SEGMENT
    mk = ps[seg_of] + np.einsum("nij,nj->ni", Rs[seg_of], m["marker_local_m"])
    return Rs, ps, mk


@pytest.fixture(scope="module")
def model64():
    with jax.enable_x64(True):
        yield default_model(1.80, 80.0).astype(jnp.float64)


def _random_pose(rng, model, scale=0.9):
    lim = np.asarray(model.q_limits_rad, dtype=np.float64)
    mid, half = lim.mean(1), 0.5 * (lim[:, 1] - lim[:, 0])
    q = mid + scale * half * rng.uniform(-1, 1, 22)
    root = np.concatenate([rng.normal(0, 0.5, 3), rng.uniform(-np.pi / 2, np.pi / 2, 3)])
    return root, q


def test_fk_matches_numpy_reference_float64(model64):
    rng = np.random.default_rng(0)
    m = to_numpy(model64)
    m["joint_const_rad"] = rng.normal(0, 0.15, m["joint_const_rad"].shape)  # exercise the constant slots
    with jax.enable_x64(True):
        model = jax.tree_util.tree_map(jnp.asarray, type(model64)(**m))
        for _ in range(4):
            root, q = _random_pose(rng, model)
            res = forward_kinematics_jit(model, jnp.asarray(root), jnp.asarray(q))
            R_ref, p_ref, mk_ref = fk_reference(m, root, q)
            assert res.markers_world_m.dtype == jnp.float64
            np.testing.assert_allclose(np.asarray(res.R_world_segment), R_ref, atol=1e-12)
            np.testing.assert_allclose(np.asarray(res.p_world_segment_m), p_ref, atol=1e-12)
            np.testing.assert_allclose(np.asarray(res.markers_world_m), mk_ref, atol=1e-12)


def _fk_at(model, **deg):
    q = np.zeros(22)
    for k, v in deg.items():
        q[dof_index(k)] = np.deg2rad(v)
    res = forward_kinematics_jit(model, jnp.zeros(6, jnp.float32), jnp.asarray(q, jnp.float32))
    return {n: np.asarray(res.joint_centres_world_m[i], np.float64) for i, n in enumerate(topo.JOINT_NAMES)}, res


def test_anatomical_signs_closed_form():
    """World: subject faces +Y, right = +X, up = +Z (docs/conventions.md)."""
    model = default_model()
    L_sh = float(model.segment_length_m("tibia_r"))
    L_th = float(model.segment_length_m("femur_r"))
    L_ua = float(model.segment_length_m("humerus_r"))
    for s, lat in (("r", 1.0), ("l", -1.0)):
        j, _ = _fk_at(model, **{f"knee_flexion_{s}": 90})
        np.testing.assert_allclose(j[f"ankle_{s}"] - j[f"knee_{s}"], [0, -L_sh, 0], atol=1e-5)  # shank backwards
        j, _ = _fk_at(model, **{f"hip_flexion_{s}": 90})
        np.testing.assert_allclose(j[f"knee_{s}"] - j[f"hip_{s}"], [0, L_th, 0], atol=1e-5)  # thigh forwards
        j, _ = _fk_at(model, **{f"hip_adduction_{s}": 90})
        np.testing.assert_allclose(j[f"knee_{s}"] - j[f"hip_{s}"], [-lat * L_th, 0, 0], atol=1e-5)  # towards midline
        j, _ = _fk_at(model, **{f"shoulder_abduction_{s}": 90})
        np.testing.assert_allclose(j[f"elbow_{s}"] - j[f"shoulder_{s}"], [lat * L_ua, 0, 0], atol=1e-5)  # away
        j, _ = _fk_at(model, **{f"shoulder_flexion_{s}": 90})
        np.testing.assert_allclose(j[f"elbow_{s}"] - j[f"shoulder_{s}"], [0, L_ua, 0], atol=1e-5)
        # Internal rotation with the elbow flexed 90 deg swings the forearm towards the midline.
        j, _ = _fk_at(model, **{f"elbow_flexion_{s}": 90, f"shoulder_rotation_{s}": 90})
        d = j[f"wrist_{s}"] - j[f"elbow_{s}"]
        assert -lat * d[0] > 0.9 * np.linalg.norm(d)
        # Internal hip rotation with the knee flexed: the foot swings outwards (laterally).
        j, _ = _fk_at(model, **{f"knee_flexion_{s}": 90, f"hip_rotation_{s}": 30})
        assert lat * (j[f"ankle_{s}"][0] - j[f"knee_{s}"][0]) > 0.4 * L_sh
        # Dorsiflexion lifts the toes; pronation turns the radial styloid from lateral to medial-anterior.
        _, r0 = _fk_at(model)
        _, r1 = _fk_at(model, **{f"ankle_dorsiflexion_{s}": 20})
        toe = MARKER_NAMES.index(f"{s if s == 'r' else 'L'}_toe_study")
        assert float(r1.markers_world_m[toe, 2] - r0.markers_world_m[toe, 2]) > 0.03
        _, r1 = _fk_at(model, **{f"forearm_pronation_{s}": 90})
        rs = MARKER_NAMES.index(f"{s if s == 'r' else 'L'}_lwrist_study")
        assert float(r1.markers_world_m[rs, 1] - r0.markers_world_m[rs, 1]) > 0.015  # radial styloid forwards
    _, r0 = _fk_at(model)
    _, r1 = _fk_at(model, lumbar_flexion=30)
    c7 = MARKER_NAMES.index("C7_study")
    assert float(r1.markers_world_m[c7, 1] - r0.markers_world_m[c7, 1]) > 0.15  # trunk leans forwards


def test_root_is_opensim_pelvis(model64):
    rng = np.random.default_rng(1)
    with jax.enable_x64(True):
        root, q = _random_pose(rng, model64)
        res = forward_kinematics_jit(model64, jnp.asarray(root), jnp.asarray(q))
    R_g = Rotation.from_euler("ZXY", root[3:]).as_matrix()  # OpenSim pelvis: tilt about Z, list X, rotation Y
    np.testing.assert_allclose(np.asarray(res.R_world_segment[0]), _C @ R_g, atol=1e-12)
    np.testing.assert_allclose(np.asarray(res.p_world_segment_m[0]), root[[2, 0, 1]], atol=1e-12)


def test_fk_gradients_match_central_differences(model64):
    rng = np.random.default_rng(2)
    with jax.enable_x64(True):
        root, q = _random_pose(rng, model64, 0.7)
        x0 = jnp.asarray(np.concatenate([root, q]))

        def f(x):
            r = forward_kinematics(model64, x[:6], x[6:])
            return jnp.concatenate([r.markers_world_m.ravel(), r.keypoints_world_m.ravel()])

        J = np.asarray(jax.jit(jax.jacfwd(f))(x0))
        f_jit = jax.jit(f)
        h = 1e-6
        J_fd = np.stack([(np.asarray(f_jit(x0.at[i].add(h))) - np.asarray(f_jit(x0.at[i].add(-h)))) / (2 * h)
                         for i in range(28)], axis=1)
        np.testing.assert_allclose(J, J_fd, atol=1e-7)
        # Reverse mode agrees with forward mode (a scalar loss).
        g = jax.grad(lambda x: jnp.sum(f(x) ** 2))(x0)
        np.testing.assert_allclose(np.asarray(g), 2 * J.T @ np.asarray(f(x0)), rtol=1e-10, atol=1e-10)


def test_fk_float32_vmap_and_no_recompile():
    rng = np.random.default_rng(3)
    m1, m2 = default_model(1.60, 55.0), default_model(1.90, 95.0)
    roots = np.stack([_random_pose(rng, m1)[0] for _ in range(3)]).astype(np.float32)
    qs = np.stack([_random_pose(rng, m1)[1] for _ in range(3)]).astype(np.float32)
    out = forward_kinematics_batch(m1, roots, qs)
    assert out.markers_world_m.shape == (3, 43, 3) and out.markers_world_m.dtype == jnp.float32
    assert out.keypoints_world_m.shape == (3, 26, 3) and out.joint_centres_world_m.shape == (3, 13, 3)
    for i in range(3):
        single = forward_kinematics_jit(m1, roots[i], qs[i])
        np.testing.assert_allclose(np.asarray(out.markers_world_m[i]), np.asarray(single.markers_world_m), atol=2e-6)
    n = forward_kinematics_jit._cache_size()
    forward_kinematics_jit(m2, roots[0], qs[0])
    assert forward_kinematics_jit._cache_size() == n  # a new subject does not recompile
    assert np.all(np.isfinite(np.asarray(out.markers_world_m)))


def test_mirrored_motion_gives_mirrored_markers(model64):
    """Mirror a pose across the sagittal plane: same angles on the other side (MIRROR_PERMUTATION)."""
    rng = np.random.default_rng(4)
    with jax.enable_x64(True):
        for _ in range(3):
            root, q = _random_pose(rng, model64)
            res = forward_kinematics_jit(model64, jnp.asarray(root), jnp.asarray(q))
            # Mirror of the root in OpenSim's ground: z -> -z, list and rotation change sign.
            root_m = root * np.array([1, 1, -1, 1, -1, -1])
            q_m = q[MIRROR_PERMUTATION]
            q_m[dof_index("lumbar_rotation")] *= -1  # axial trunk rotation is the one central odd coordinate
            res_m = forward_kinematics_jit(model64, jnp.asarray(root_m), jnp.asarray(q_m))
            flip = np.array([-1.0, 1.0, 1.0])  # world X = ground Z = subject's right
            np.testing.assert_allclose(np.asarray(res_m.markers_world_m),
                                       np.asarray(res.markers_world_m)[topo.MARKER_MIRROR] * flip, atol=1e-12)
            np.testing.assert_allclose(np.asarray(res_m.keypoints_world_m),
                                       np.asarray(res.keypoints_world_m)[topo.KEYPOINT_MIRROR] * flip, atol=1e-12)
            # The analytic inverse reads the mirrored markers as the mirrored angles.
            mirrored = np.asarray(res.markers_world_m)[topo.MARKER_MIRROR] * flip
            r2, q2 = angles_from_markers_jit(jnp.asarray(mirrored), model64)
            np.testing.assert_allclose(np.asarray(q2), q_m, atol=1e-9)
            np.testing.assert_allclose(np.asarray(r2), root_m, atol=1e-9)


def test_joint_limit_table():
    lim = default_limits_deg()
    assert lim.shape == (22, 2)
    assert np.all(lim[:, 0] < lim[:, 1])
    assert np.all(lim[:, 0] <= 0) and np.all(lim[:, 1] >= 0)  # the neutral (anatomical) pose is inside
    assert np.all(np.abs(lim) <= 180)
    np.testing.assert_array_equal(lim[MIRROR_PERMUTATION], lim)  # identical on both sides
    model = default_model()
    np.testing.assert_allclose(np.rad2deg(np.asarray(model.q_limits_rad, np.float64)), lim, atol=1e-4)
    # Spot values against the AAOS normative table.
    i = DOF_NAMES.index
    assert tuple(lim[i("hip_flexion_r")]) == (-30.0, 120.0)
    assert tuple(lim[i("shoulder_rotation_l")]) == (-90.0, 70.0)
    assert lim[i("knee_flexion_r"), 1] >= 135.0 and lim[i("elbow_flexion_l"), 1] == 150.0
    assert all(src for *_, src in LIMITS_DEG.values())


def test_body_plot_cli(tmp_path):
    from humar_jax.cli import main

    out = tmp_path / "model.png"
    assert main(["body", "plot", "--out", str(out), "--height", "1.80",
                 "--q", "knee_flexion_r=40,shoulder_flexion_l=90", "--view", "front"]) == 0
    import matplotlib.image as mpimg

    img = mpimg.imread(out)
    assert img.shape[0] > 500 and img.shape[1] > 500
    assert np.std(img[..., :3]) > 0.05  # something was drawn
    assert main(["body", "plot", "--out", str(out), "--q", "knee_flex=40"]) == 2  # unknown name
    assert main(["body", "plot", "--out", str(out), "--view", "sideways"]) == 2
    # a static TRC: truncated, in millimetres under a 'm' header, a window outside it
    from humar_jax.body.fk import forward_kinematics_jit, standing_root
    from humar_jax.body.model import MARKER_NAMES, default_model
    from humar_jax.io.trc import write_trc

    mdl = default_model()
    p = np.asarray(forward_kinematics_jit(mdl, standing_root(mdl), jnp.zeros(22)).markers_world_m)[None].repeat(4, 0)
    good = write_trc(tmp_path / "st.trc", MARKER_NAMES, p, rate_hz=30.0, up="z")
    lines = good.read_text().splitlines()
    (tmp_path / "cut.trc").write_text("\n".join(lines[:-2]) + "\n")
    mm = write_trc(tmp_path / "mm.trc", MARKER_NAMES, p * 1000.0, rate_hz=30.0, up="z")
    for extra in (["--static", str(tmp_path / "cut.trc")], ["--static", str(mm)],
                  ["--static", str(good), "--frames", "0:9"], ["--static", str(good), "--frames", "3:1"]):
        assert main(["body", "plot", "--out", str(tmp_path / "bad.png"), *extra]) == 2, extra
    assert not (tmp_path / "bad.png").exists()
