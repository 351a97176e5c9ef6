"""The fused per-frame step (humar_jax.pipeline.fused): one jitted program with no host callback,
whose scan equals the stage-by-stage path (consistency.triangulate_stream -> augment_sequence ->
calibrated run_ik -> recognize_trial, each tested against its own reference elsewhere), vmapped
streams equal single ones, the live-style step calibrates on the standing start, and faulty input
(NaN views, a person leaving, garbage pixels) gives the right flags and no crash."""

from __future__ import annotations

import numpy as np
import pytest

from humar_jax.pipeline import fused as FU
from humar_jax.pipeline import state as ST
from humar_jax.recognition.vote import vote_sequence


@pytest.fixture(scope="module")
def setup(fused_setup):
    return fused_setup


@pytest.fixture(scope="module")
def fused_run(setup):
    s, tr = setup, setup["trial"]
    st = ST.init_state(s["par"], s["cfg"], s["subj"]["height_m"], s["subj"]["mass_kg"])
    return FU.run_sequence(s["par"], st, tr["kp2d_px"], tr["kp2d_conf"], tr["time_s"], s["cfg"])


def _finite_equal(a, b, tol):
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    np.testing.assert_array_equal(np.isfinite(a), np.isfinite(b))
    m = np.isfinite(a)
    assert np.abs(a[m] - b[m]).max(initial=0.0) <= tol, np.abs(a[m] - b[m]).max()


def test_the_scan_equals_the_stage_by_stage_path(setup, fused_run):
    from humar_jax.pipeline.derived import DerivedConfig, derive_trial
    from humar_jax.pipeline.recognize import recognize_trial

    s, tr = setup, setup["trial"]
    out, window = fused_run
    de = derive_trial(tr, s["ds"].rig(), s["subj"], s["aug"], DerivedConfig(fill_max_gap_s=0.0))
    ref = recognize_trial(s["rec"], tr, de, s["ds"].rate_hz)
    assert tuple(window) == tuple(de["static_window"])
    _finite_equal(out.kp_world_m, de["jcp_tri_m"], 1e-5)
    np.testing.assert_array_equal(out.kp_valid, de["jcp_tri_valid"])
    _finite_equal(out.markers_world_m, de["markers_aug_m"], 1e-5)
    # IK: the objective agrees to 1e-5 m; the angles too except along the flat directions of the
    # fit (a forearm's pronation seen by two wrist markers), where two compiled float32 programs
    # stop at different points of the valley (measured: 99 % of angles within 1e-5 rad, the
    # worst 0.03 rad, docs/pipeline.md)
    _finite_equal(out.ik_rms_m, de["ik_rms_m"], 1e-5)
    dq = np.abs(out.q_rad - de["ik_q_rad"])
    assert np.percentile(dq, 95) <= 1e-5 and np.median(np.abs(out.root - de["ik_root"])) <= 1e-5
    for i, g in enumerate(s["rec"].spec.groups):
        np.testing.assert_allclose(out.probs[i], ref[g.name]["probs"], atol=1e-4)
        np.testing.assert_array_equal(out.frame_label[:, i], ref[g.name]["y_pred"])
        voted = vote_sequence(ref[g.name]["y_pred"], s["cfg"].vote_frames, g.num_classes, s["cfg"].vote_threshold)
        np.testing.assert_array_equal(out.label[:, i], voted)


def test_the_step_is_one_program_without_host_callbacks(setup):
    s = setup
    st = ST.init_state(s["par"], s["cfg"], 1.7, 70.0)
    V = s["ds"].rig().num_views
    uv, conf = np.zeros((V, 26, 2), np.float32), np.ones((V, 26), np.float32)
    text = FU.step.lower(s["par"], st, uv, conf, np.float32(0.1), config=s["cfg"]).as_text()
    assert text.count("func.func public @main") == 1
    for bad in ("callback", "host_compute", "outfeed", "infeed", "send", "recv"):
        assert bad not in text.lower().replace("send_time", ""), bad


def test_live_style_stepping_calibrates_on_the_standing_start_and_labels(setup, fused_run):
    """The live path: step frame by frame, calibrate once the window is full, go on; after
    calibration it tracks the scan's angles (it started its IK later, so not bit for bit)."""
    s, tr = setup, setup["trial"]
    cfg, par = s["cfg"], s["par"]
    st = ST.init_state(par, cfg, s["subj"]["height_m"], s["subj"]["mass_kg"])
    dt = FU._dt(tr["time_s"])
    n = cfg.calibration_frames
    outs = []
    for t in range(n + 40):
        if t >= n and not bool(st.calibrated):
            st, why = FU.calibrate(par, st, cfg)
            assert why == "" and bool(st.calibrated)
        elif t < n:
            assert FU.calibrate(par, st, cfg)[1].startswith(f"{t} of {n}")
        st, o = FU.step(par, st, tr["kp2d_px"][t], tr["kp2d_conf"][t], dt[t], config=cfg)
        outs.append(o)
    flags = np.array([int(o.flags) for o in outs])
    calib_bit = ST.FLAG_BITS["calibrating"]
    assert np.all(flags[:n] & calib_bit) and not np.any(flags[n:] & calib_bit)
    q = np.stack([np.asarray(o.q_rad) for o in outs[n + 10:]])
    ref, _ = fused_run
    err = np.rad2deg(np.abs(q - ref.q_rad[n + 10:n + 40]))
    assert np.median(err) < 1.0
    labels = np.stack([np.asarray(o.frame_label) for o in outs[n:]])
    assert np.all(labels >= 0)


def test_vmapped_streams_equal_single_streams(setup, fused_run):
    s, tr = setup, setup["trial"]
    cfg, par = s["cfg"], s["par"]
    rng = np.random.default_rng(0)
    uv2 = tr["kp2d_px"] + rng.normal(0, 1.0, tr["kp2d_px"].shape).astype(np.float32)
    h, m = s["subj"]["height_m"], s["subj"]["mass_kg"]
    st = ST.stack_states([ST.init_state(par, cfg, h, m), ST.init_state(par, cfg, h, m)])
    out, windows = FU.run_streams(par, st, np.stack([tr["kp2d_px"], uv2]), np.stack([tr["kp2d_conf"]] * 2),
                                  tr["time_s"], cfg)
    one, w0 = fused_run
    assert tuple(windows[0]) == tuple(w0)
    _finite_equal(out.kp_world_m[:, 0], one.kp_world_m, 1e-5)
    _finite_equal(out.markers_world_m[:, 0], one.markers_world_m, 1e-5)
    # the IK's per-frame choices (an arm re-seed taken or not) can differ at near-ties between
    # the vmapped and the single program (measured: one frame of 200, 0.8 mm of residual)
    np.testing.assert_array_equal(np.isfinite(out.ik_rms_m[:, 0]), np.isfinite(one.ik_rms_m))
    assert np.nanpercentile(np.abs(out.ik_rms_m[:, 0] - one.ik_rms_m), 95) <= 1e-5
    assert np.mean(out.frame_label[:, 0] == one.frame_label) >= 0.98
    # the other stream is its own computation: different pixels, different result
    assert np.nanmax(np.abs(out.kp_world_m[:, 1] - one.kp_world_m)) > 1e-3


def test_faulty_frames_are_flagged_and_never_crash(setup, fused_run):
    s, tr = setup, setup["trial"]
    cfg, par = s["cfg"], s["par"]
    st = ST.init_state(par, cfg, s["subj"]["height_m"], s["subj"]["mass_kg"])
    dt = FU._dt(tr["time_s"])
    n = cfg.calibration_frames
    for t in range(n):
        st, _ = FU.step(par, st, tr["kp2d_px"][t], tr["kp2d_conf"][t], dt[t], config=cfg)
    st, why = FU.calibrate(par, st, cfg)
    assert why == ""
    B = ST.FLAG_BITS
    uv, cf = tr["kp2d_px"][n].copy(), tr["kp2d_conf"][n].copy()
    # one view all NaN: still triangulated from the others (3 views here), flagged input_invalid
    uv_nan = uv.copy()
    uv_nan[0] = np.nan
    st1, o = FU.step(par, st, uv_nan, cf, dt[n], config=cfg)
    assert int(o.flags) & B["input_invalid"] and not int(o.flags) & B["person_lost"]
    assert np.isfinite(np.asarray(o.q_rad)).all()
    # the person leaves every view: person_lost, the IK holds its last pose, no NaN in the state
    st2, o = FU.step(par, st1, np.full_like(uv, np.nan), np.zeros_like(cf), dt[n], config=cfg)
    assert int(o.flags) & B["person_lost"] and int(o.flags) & B["ik_not_converged"]
    np.testing.assert_array_equal(np.asarray(st2.x_ik), np.asarray(st1.x_ik))
    # garbage pixels (huge, negative) with full confidence: no exception, no NaN carried into the state
    st3, o = FU.step(par, st2, np.full_like(uv, -1e9), np.ones_like(cf), dt[n], config=cfg)
    assert np.isfinite(np.asarray(st3.x_ik)).all() and np.isfinite(np.asarray(st3.aug.lstm[0])).all()
    # and it recovers: back on real frames the pose returns to the scan's within a second
    for t in range(n + 1, n + 11):
        st3, o = FU.step(par, st3, tr["kp2d_px"][t], tr["kp2d_conf"][t], dt[t], config=cfg)
    ref, _ = fused_run
    assert np.median(np.rad2deg(np.abs(np.asarray(o.q_rad) - ref.q_rad[n + 10]))) < 3.0


def test_configuration_errors_are_clear(setup):
    from humar_jax.errors import ConfigError

    with pytest.raises(ConfigError, match="integer multiple"):
        ST.make_config(setup["rec"], 25.0)
    with pytest.raises(ConfigError, match="vote threshold"):
        ST.make_config(setup["rec"], 30.0, vote_threshold=1.5)
    cfg = ST.make_config(setup["rec"], 30.0)
    assert cfg.decimation == 3 and cfg.calibration_frames == 45 and cfg.vote_frames == 20


def _with_pelvis_inputs(rec):
    """The shipped recogniser with its first group re-made to also take the three pelvis-relative
    inputs (fresh random weights: only the inputs are under test)."""
    import dataclasses

    import jax

    from humar_jax.recognition.checkpoint import GroupModel
    from humar_jax.recognition.data import Normaliser
    from humar_jax.recognition.features import PELVIS_REL
    from humar_jax.recognition.model import init_params

    g0 = rec.spec.groups[0]
    g = dataclasses.replace(g0, angle_inputs=tuple(g0.angle_inputs) + PELVIS_REL)
    m0 = rec.model(g0.name)
    cfg = dataclasses.replace(m0.config, num_inputs=m0.config.num_inputs + 3)
    norm = Normaliser(np.r_[m0.norm.mean, 0.1, -0.1, 0.2].astype(np.float32),
                      np.r_[m0.norm.std, 0.5, 0.25, 2.0].astype(np.float32))
    model = GroupModel(g0.name, cfg, init_params(cfg, jax.random.PRNGKey(0)), norm)
    spec = dataclasses.replace(rec.spec, groups=(g,) + tuple(rec.spec.groups[1:]))
    return dataclasses.replace(rec, spec=spec, models=(model,) + tuple(rec.models[1:]))


def test_pelvis_relative_inputs_are_computed_in_the_step(setup):
    """A recogniser taking the pelvis orientation relative to the subject's reference: the step's
    ``pelvis_rel_rad`` equals SciPy on the step's own pelvis angles (the reference: the chordal mean
    of the first 1.5 s of calibrated frames, the running mean while it fills; the offline
    ``relative_pelvis`` with its final reference once it is full), and those values (normalised)
    are what enters the group's recogniser window."""
    from scipy.spatial.transform import Rotation

    from humar_jax.body.dofs import dof_indices
    from humar_jax.recognition.features import PELVIS_REL, relative_pelvis

    s, tr = setup, setup["trial"]
    rec = _with_pelvis_inputs(s["rec"])
    cfg = ST.make_config(rec, s["ds"].rate_hz)
    assert cfg.pelvis_rel and cfg.pelvis_ref_frames == 15  # 1.5 s at 10 Hz
    par = ST.make_params(rec, s["ds"].rig(), s["aug"])
    st = ST.init_state(par, cfg, s["subj"]["height_m"], s["subj"]["mass_kg"])
    out, _ = FU.run_sequence(par, st, tr["kp2d_px"], tr["kp2d_conf"], tr["time_s"], cfg)
    cal = np.flatnonzero(np.isfinite(np.asarray(out.root)[:, 0]))
    assert len(cal) > 60
    root = np.asarray(out.root, np.float64)[cal]  # a frame without IK targets holds the last pose
    ok = np.isfinite(np.asarray(out.ik_rms_m))[cal]  # ... and does not join the reference
    assert not ok.all()
    got = np.asarray(out.pelvis_rel_rad, np.float64)[cal]
    # independent reference: SciPy rotations, the running chordal mean of the reference frames
    R = Rotation.from_euler("ZXY", root[:, 3:6]).as_matrix()
    want = np.full_like(got, np.nan)
    acc, n = np.zeros((3, 3)), 0
    for t in range(len(root)):
        if ok[t] and (t < cfg.pelvis_ref_frames or n == 0):
            acc, n = acc + R[t], n + 1
        U, _, Vt = np.linalg.svd(acc if n else R[t])
        R_ref = U @ np.diag([1.0, 1.0, np.linalg.det(U @ Vt)]) @ Vt
        want[t] = Rotation.from_matrix(R_ref.T @ R[t]).as_euler("ZXY")
    assert np.abs(got - want).max() < 2e-5, np.abs(got - want).max()
    assert np.ptp(got[:, 2]) > 0.05  # the subject turns: not a constant
    late = np.arange(len(root)) >= cfg.pelvis_ref_frames
    offline = relative_pelvis(np.where(ok[:, None], root, np.nan), np.asarray(tr["time_s"])[cal])
    assert np.abs(got[late & ok] - offline[late & ok]).max() < 2e-5
    # the group's window holds (q[inputs], rel) normalised, in the checkpoint's order (stepped
    # live-style: at 10 Hz every calibrated frame is pushed)
    assert cfg.decimation == 1
    g, m = rec.spec.groups[0], rec.model(rec.spec.groups[0].name)
    st = ST.init_state(par, cfg, s["subj"]["height_m"], s["subj"]["mass_kg"])
    for t in range(cfg.calibration_frames + 20):
        st, o = FU.step(par, st, tr["kp2d_px"][t], tr["kp2d_conf"][t], np.float32(0.1), config=cfg)
        if t == cfg.calibration_frames - 1:
            st, why = FU.calibrate(par, st, cfg)
            assert not why, why
    x = np.r_[np.asarray(o.q_rad)[dof_indices([n for n in g.angle_inputs if n not in PELVIS_REL])],
              np.asarray(o.pelvis_rel_rad)]
    assert np.isfinite(x).all()
    np.testing.assert_allclose(np.asarray(st.rec_x[0])[-1], (x - m.norm.mean) / m.norm.std, atol=1e-5)
