"""The live loop (humar_jax.pipeline.live and `humar live`) under faults, in real time: NaN keypoints
in one view, a person leaving every view, a camera that lags, one that stops, out-of-order
timestamps, garbage datagrams at the receiver. No crash, the right flags, bounded latency, labels
over UDP that a receiver accepts."""

from __future__ import annotations

import json
import socket
import threading
import time

import numpy as np
import pytest
from conftest import require

from humar_jax.io.udp import ActionReceiver
from humar_jax.pipeline import live as L
from humar_jax.pipeline import state as ST

B = ST.FLAG_BITS


@pytest.fixture(scope="module")
def setup(fused_setup):
    return fused_setup


def _faulty_sources(trial, n):
    """Per view an iterator of (index, t_rel_s, (uv, conf)), with the faults of the module docstring."""
    uv, conf, t = trial["kp2d_px"], trial["kp2d_conf"], trial["time_s"] - trial["time_s"][0]
    V = uv.shape[1]

    def view(v):
        for k in range(n):
            u, c, tk = uv[k, v].copy(), conf[k, v].copy(), float(t[k])
            if v == 1 and 22 <= k < 25:
                u[:] = np.nan  # this view's detector gives NaN
            if 28 <= k < 31:
                u[:], c[:] = np.nan, 0.0  # the person left every view
            if v == 1 and 34 <= k < 36:
                tk += 0.3  # this camera lags 0.3 s: its frames miss their sets (then come out of order)
            if v == 0 and k == 40:
                tk -= 0.25  # a stamp before the previous one
            if v == V - 1 and k >= 45:
                return  # this camera stops
            yield k, tk, (u, c)

    return [view(v) for v in range(V)]


def test_live_loop_survives_faults_with_the_right_flags_and_bounded_latency(setup):
    s = setup
    cfg, par = s["cfg"], s["par"]
    state = ST.init_state(par, cfg, s["subj"]["height_m"], s["subj"]["mass_kg"])
    L.warm_up(par, cfg, state, par.rig.num_views)
    n = 52
    cv, stop = threading.Condition(), threading.Event()
    boxes = [L.Mailbox(cv) for _ in range(par.rig.num_views)]
    got = []
    loop = L.LiveLoop(par, cfg, state, boxes, cv, on_frame=lambda i, t, out, flags: got.append((t, flags, out)))
    t0 = time.perf_counter() + 0.1
    prods = [L.Producer(b, src, t0, stop) for b, src in zip(boxes, _faulty_sources(s["trial"], n))]
    for p in prods:
        p.start()
    stats = loop.run(stop, duration_s=12.0)
    stop.set()
    for p in prods:
        p.join(2.0)
    assert all(p.error is None for p in prods)
    times = np.array([g[0] - t0 for g in got])
    flags = np.array([g[1] for g in got])
    frame = np.rint(times * 10).astype(int)  # which recording frame each set was stamped with

    def at(k):
        return flags[np.nonzero(frame == k)[0]]

    assert stats.calibrated_at is not None and stats.calibrated_at <= 20  # calibrated on the standing start
    assert all(f & B["input_invalid"] for k in (22, 23, 24) for f in at(k))
    assert all(f & B["person_lost"] for k in (28, 29, 30) for f in at(k))
    assert any(f & B["view_missing"] for k in (34, 35) for f in at(k))
    assert all(f & B["view_missing"] for k in range(46, n) for f in at(k))  # the stopped camera
    assert sum(b.out_of_order for b in boxes) >= 1
    # it recovered: after the person came back the pose is tracked and labels are given
    back = [g for g, k in zip(got, frame) if 32 <= k < 34]
    assert back and all(np.isfinite(np.asarray(g[2].q_rad)).all() for g in back)
    assert np.asarray(got[-1][2].frame_label).min() >= 0
    lat = stats.latency()
    assert lat["end_to_end"]["p95"] < 250.0 and lat["step"]["p50"] < 100.0, lat  # ms, a loaded 2-core CI machine


def test_humar_live_sends_labels_a_receiver_accepts_among_garbage(shared_data, tmp_path, augmenter_weights):
    from humar_jax.cli import main

    d = shared_data / "pose2sim_demo"
    trial = d / "S00_P00_SingleParticipant" / "S00_P00_T01_BalancingTrial"
    pose = [require(trial / "pose" / f"cam0{c}_json") for c in (1, 2, 3, 4)]
    rx = ActionReceiver("127.0.0.1", 0)
    got, done = [], threading.Event()

    def listen():
        while not done.is_set():
            m = rx.receive(timeout_s=0.1)
            if m is not None:
                got.append(m)

    th = threading.Thread(target=listen, daemon=True)
    th.start()
    junk = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    for data in (b"", b"HUMA", b"\x00" * 2000, b"HUMA\x01" + b"\xff" * 60):
        junk.sendto(data, rx.address)
    summary = tmp_path / "live.json"
    try:
        rc = main([str(a) for a in ["live", "--calib", require(d / "S00_Calibration" / "Calib_qualisys.toml"),
                                    "--pose", *pose, "--skeleton", "body25b", "--rate", "60", "--height", "1.72",
                                    "--mass", "70", "--calibration-s", "0.5", "--udp", f"127.0.0.1:{rx.address[1]}",
                                    "--summary", summary, "--log", tmp_path / "live.csv", "--quiet"]])
        time.sleep(0.3)
    finally:
        done.set()
        th.join(2.0)
        rx.close()
    assert rc == 0
    s = json.loads(summary.read_text())
    assert s["frame_sets"] >= 80 and s["udp"]["sent"] == s["frame_sets"] and s["calibrated_at_set"] is not None
    assert len(got) >= 0.9 * s["frame_sets"]
    assert rx.counts["received"] - rx.counts["accepted"] >= 4  # the garbage, dropped and counted
    seq = [m.sequence for m in got]
    assert seq == sorted(seq) and len({m.session for m in got}) == 1
    assert [g.name for g in got[-1].groups] == ["lower", "upper"]
    assert (tmp_path / "live.csv").read_text().count("\n") == s["frame_sets"] + 1
