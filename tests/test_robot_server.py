"""The robot process (humar_jax.robot.server, `humar robot`) over real loopback UDP, in real time:
a scripted square through a lossy "network" (drops, reordering, duplicates, garbage) draws the
square the same label stream draws offline; a silent sender makes it hold, then pause, then resume
(with a new session); the CLI runs headless, writes its outputs and refuses bad input; `humar live`
on Pose2Sim's demo feeds it datagrams it accepts and decodes."""

from __future__ import annotations

import csv
import json
import os
import signal
import socket
import subprocess
import threading
import time

import numpy as np
from conftest import require
from test_bad_input import refused

from humar_jax.io.udp import ActionReceiver, ActionSender, results_from_probs
from humar_jax.robot import commands as C
from humar_jax.robot import control, decoders as D, trials as TR
from humar_jax.robot.server import RobotServer, ServerConfig

RATE_HZ = 10.0
CUSUM = D.CusumConfig(threshold_nats=8.0, evidence_clip_nats=2.0)  # docs/robot.md's recommended CUSUM
SIDE_S = 1.2  # 60 mm sides at 50 mm/s
#: The square without the final "walking" (PEN_UP would wipe the ink it draws).
SQUARE = (TR.Cue("standing", "idle", 0.4), TR.Cue("sitting down", "idle", 1.0),
          *(TR.Cue("sitting", u, SIDE_S) for u in ("left arm picking", "come sign two arms", "right arm picking",
                                                    "two arms picking")),
          TR.Cue("sitting", "stop sign", 0.9))
SQUARE_STATES = ["INIT", "PEN_DOWN", "RIGHT", "FORWARD", "LEFT", "BACKWARD", "PAUSE"]


def _probs(protocol, seed=0):
    """Per-frame probabilities of the cues' labels (no recognition error: the network is the noise)."""
    lo, up, _, _ = TR.protocol_frames(protocol, RATE_HZ)
    noise = TR.RecognitionNoise(tuple(map(tuple, np.eye(7))), tuple(map(tuple, np.eye(10))))
    return np.asarray(TR.synthesize_probs(seed, 1, lo, noise, "lower")[0][0]), \
        np.asarray(TR.synthesize_probs(seed, 1, up, noise, "upper")[0][0])


def _plan(n_frames, seed=1):
    """Per frame: ``send``, ``skip`` (lost: 10 %), ``swap`` (this frame and the next delivered in reverse
    order: the receiver drops this one as a replay), ``dup`` (delivered twice); and the accepted frames."""
    rng = np.random.default_rng(seed)
    plan, f = ["send"] * n_frames, 0
    while f < n_frames:
        r = rng.random()
        if r < 0.1:
            plan[f] = "skip"
        elif r < 0.2 and f + 1 < n_frames:
            plan[f], plan[f + 1] = "swap", "send"
            f += 1
        elif r < 0.3:
            plan[f] = "dup"
        f += 1
    accepted = [f for f, a in enumerate(plan) if a in ("send", "dup")]
    assert np.diff(np.r_[-1, accepted]).max() <= 4  # the longest gap stays below hold_s
    return plan, accepted


def _lossy_sender(port, plo, pup, t_start, plan, garbage_every=4):
    """Send frame f at ``t_start + f / RATE_HZ`` through ActionSender into a local socket that plays the
    network: it forwards, loses, swaps, duplicates per ``plan`` and interleaves garbage."""
    net = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    net.bind(("127.0.0.1", 0))
    tx = ActionSender(*net.getsockname())
    out = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    dst = ("127.0.0.1", port)
    rng = np.random.default_rng(2)
    held, garbage = None, 0
    try:
        for f, action in enumerate(plan):
            time.sleep(max(0.0, t_start + f / RATE_HZ - time.monotonic()))
            tx.send(results_from_probs(["lower", "upper"], {"lower": plo[f], "upper": pup[f]}), time.time_ns())
            data = net.recv(2048)
            if action == "swap":
                held = data
                continue
            if action != "skip":
                out.sendto(data, dst)
            if action == "dup":
                out.sendto(data, dst)
            if held is not None:
                out.sendto(held, dst)  # the older one arrives late
                held = None
            if f % garbage_every == 0:
                bad = [rng.bytes(int(rng.integers(1, 200))), data[: len(data) // 2], b"\x00" * 1300,
                       bytes([data[0] ^ 1]) + data[1:], data[:-1] + bytes([data[-1] ^ 0x10])][garbage % 5]
                out.sendto(bad, dst)
                garbage += 1
    finally:
        for s in (net, tx, out):
            s.close()
    return garbage


def _offline(plo, pup, accepted, n_frames, offset_steps, model):
    """The same accepted stream decoded and simulated offline: trials.decode_commands, each command at its
    frame's first step (plus the sender's start offset), control.simulate."""
    tables = TR.command_tables()
    emitted = np.asarray(TR.decode_commands(CUSUM, CUSUM, plo[accepted], pup[accepted], *tables))
    per_frame = np.zeros(n_frames, np.int32)
    per_frame[accepted] = emitted
    spf = int(round(1 / (RATE_HZ * model.opt.timestep)))
    steps = np.zeros(offset_steps + n_frames * spf + 250, np.int32)
    steps[offset_steps + np.arange(n_frames) * spf] = per_frame
    return control.simulate(model, steps, p_start_board_m=ServerConfig().p_start_board_m), per_frame


def _hausdorff(a, b):
    d = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=-1)
    return max(d.min(1).max(), d.min(0).max())


def _states(events):
    return [e.value for e in events if e.kind == "state"]


def test_loopback_square_through_a_lossy_network_matches_offline():
    plo, pup = _probs(SQUARE)
    n = plo.shape[0]
    plan, accepted = _plan(n)
    rx = ActionReceiver("127.0.0.1", 0)
    server = RobotServer(rx, CUSUM)
    result = {}
    lead_s = 0.3
    th = threading.Thread(target=lambda: result.update(garbage=_lossy_sender(
        rx.address[1], plo, pup, server_t0[0] + lead_s, plan)), daemon=True)
    server_t0 = [0.0]

    def start_sender(ev):
        if ev.value == "INIT" and not th.is_alive():
            server_t0[0] = server.t0
            th.start()

    server.on_event = start_sender
    summary = server.run(duration_s=n / RATE_HZ + lead_s + 0.5)
    th.join(5.0)
    rx.close()

    d = summary["datagrams"]
    swaps, dups = plan.count("swap"), plan.count("dup")
    assert d["accepted"] == len(accepted) and d["sessions"] == 1
    assert d["dropped"]["replayed"] == swaps + dups  # the late half of each swapped pair, the duplicates
    assert sum(d["dropped"].values()) - d["dropped"]["replayed"] == result["garbage"]  # every garbage datagram
    assert _states(server.events) == SQUARE_STATES, server.events
    assert summary["paused_s"] == 0 and summary["strokes"] == 1 and summary["slip_s"] == 0

    offset = int(round(lead_s / server.dt))
    ref, per_frame = _offline(plo, pup, accepted, n, offset, server.model)
    ref_modes = [C.State(m).name for i, m in enumerate(ref.mode) if i == 0 or m != ref.mode[i - 1]]
    assert ["INIT"] + ref_modes[ref_modes[0] == "INIT":] == SQUARE_STATES
    online_cmds = [e.value for e in server.events if e.kind == "command"]
    assert online_cmds == [C.Command(c).name for c in per_frame if c]  # the same decoded commands
    # each state change within 40 ms of the offline one: the sender's sleep jitter, loopback, the 2 ms step
    t_on = np.array([e.t_sim_s for e in server.events if e.kind == "state"][1:])
    t_off = ref.t_s[np.flatnonzero(np.diff(ref.mode))] + server.dt
    lag = t_on - t_off
    assert np.abs(lag).max() <= 0.04, lag
    ink, ref_ink = server.ink()[0], ref.strokes[0]
    assert len(ref.strokes) == 1
    # a square: the sides are speed x the time between the commands that start and end them (60 mm per
    # cue, +- the frames the lost datagrams moved a confirmation by); the pen lags <= 1 mm
    f = np.flatnonzero(per_frame)[1:] / RATE_HZ  # RIGHT, FORWARD, LEFT, BACKWARD, PAUSE
    sides = 0.05 * np.diff(f)
    assert np.all(np.abs(sides - 0.05 * SIDE_S) <= 0.0101), sides
    span = ink.max(0) - ink.min(0)
    np.testing.assert_allclose(span, [sides[[0, 2]].max(), sides[[1, 3]].max()], atol=0.0015)
    closure = np.linalg.norm(ink[-1] - ink[0] - [sides[0] - sides[2], sides[1] - sides[3]])
    assert closure < 0.0015
    # ... and it is the offline ink: 40 ms of jitter is 2 mm at 50 mm/s
    h = _hausdorff(ink, ref_ink)
    print(f"state change online - offline {np.round(lag * 1e3, 1)} ms; ink Hausdorff {h * 1e3:.2f} mm; sides "
          f"{np.round(sides * 1e3, 1)} mm, span {np.round(span * 1e3, 2)} mm, closure {closure * 1e3:.2f} mm")
    assert h < 0.002


def _send(tx, plo, pup, frames, t_start):
    """Send ``frames`` of the probabilities at 10 Hz from ``t_start``; returns the last send's time."""
    for k, f in enumerate(frames):
        time.sleep(max(0.0, t_start + k / RATE_HZ - time.monotonic()))
        tx.send(results_from_probs(["lower", "upper"], {"lower": plo[f], "upper": pup[f]}), time.time_ns())
    return time.monotonic()


def test_silent_sender_holds_then_pauses_then_resumes_with_a_new_session():
    proto = (TR.Cue("standing", "idle", 0.3), TR.Cue("sitting down", "idle", 1.2),
             TR.Cue("sitting", "left arm picking", 2.6))
    plo, pup = _probs(proto, seed=3)
    first, silence_s, second = 31, 1.5, range(31, 41)  # 3.1 s, then nothing for 1.5 s, then 1 s (new sender)
    cfg = ServerConfig(hold_s=0.3, pause_s=1.0)
    rx = ActionReceiver("127.0.0.1", 0)
    server = RobotServer(rx, D.paper_vote_config(), config=cfg)
    seen, times = [], {}

    def on_event(ev):
        seen.append((time.monotonic(), ev))
        if ev.value == "INIT" and ev.detail == "start":
            threading.Thread(target=sender, daemon=True).start()

    def sender():
        t = server.t0 + 0.2
        with ActionSender(*rx.address) as tx1:
            times["last"] = _send(tx1, plo, pup, range(first), t) - server.t0
        with ActionSender(*rx.address) as tx2:  # the sender restarted: a new session
            _send(tx2, plo, pup, second, t + first / RATE_HZ + silence_s)

    server.on_event = on_event
    summary = server.run(duration_s=0.2 + first / RATE_HZ + silence_s + len(second) / RATE_HZ + 0.1)
    rx.close()
    ev = server.events
    assert _states(ev) == ["INIT", "PEN_DOWN", "RIGHT", "PAUSE", "RIGHT"]
    link = [(e.value, e.t_s) for e in ev if e.kind == "link"]
    assert [v for v, _ in link] == ["ok", "hold", "paused", "ok"]
    sessions = [e for e in ev if e.kind == "session"]
    assert len(sessions) == 2 and "restarted" in sessions[1].detail and summary["datagrams"]["sessions"] == 2
    last = times["last"]  # the last datagram before the silence (s since the server started)
    t_pause = next(e.t_sim_s for e in ev if e.kind == "state" and e.value == "PAUSE")
    t_resume = [e.t_sim_s for e in ev if e.kind == "state" and e.value == "RIGHT"][1]
    # PAUSE takes effect pause_s after the last datagram, to the 2 ms step (+ the datagram's flight)
    assert cfg.pause_s - 0.002 <= t_pause - last <= cfg.pause_s + 0.006, t_pause - last
    # ... and the loop saw the silence within one loop period (+ 50 ms for a busy shared CPU's scheduling)
    wall = next(t for t, e in seen if e.kind == "link" and e.value == "paused") - server.t0
    assert wall - last <= cfg.pause_s + cfg.loop_period_s + 0.05, wall - last
    tr = np.array(server.track)
    t, x, mode, touching = tr[:, 0], tr[:, 1], tr[:, 4], tr[:, 5].astype(bool)
    held = (t > last + cfg.hold_s) & (t < t_pause)
    assert np.all(mode[held] == C.State.RIGHT) and np.ptp(x[held]) > 0.05 * 0.6  # still drawing while held
    stopped = (t > t_pause + 0.2) & (t < t_resume)
    assert np.all(mode[stopped] == C.State.PAUSE) and np.ptp(x[stopped]) < 5e-4  # motion stopped ...
    assert touching[(t > t_pause) & (t < t_resume)].all()  # ... the pen stays on the board
    assert x[-1] - x[stopped].mean() > 0.05 * 0.7  # drawing again after the datagrams returned
    gap = silence_s + 1 / RATE_HZ  # the first sender's last frame to the second sender's first
    assert abs(summary["paused_s"] - (t_resume - t_pause)) < 0.01
    assert abs(summary["paused_s"] - (gap - cfg.pause_s)) < 0.02
    assert summary["strokes"] == 1 and summary["slip_s"] == 0
    print(f"silent sender: PAUSE applied {t_pause - last:.3f} s after the last datagram, seen after {wall - last:.3f} s "
          f"(wall); moved {np.ptp(x[held]) * 1e3:.1f} mm while held, {np.ptp(x[stopped]) * 1e3:.3f} mm while paused; "
          f"paused {summary['paused_s']:.3f} s")


def _free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_cli_runs_headless_writes_its_outputs_and_refuses_bad_input(tmp_path, capsys, monkeypatch):
    from humar_jax.cli import main

    rc = main(["robot", "--udp-port", "0", "--duration", "0.2", "--trace", str(tmp_path / "t0.csv"), "--quiet"])
    out = capsys.readouterr().out
    assert rc == 0 and int(out.split("listening on 127.0.0.1:")[1].split()[0]) > 0  # port 0: a free one, printed
    assert (tmp_path / "t0.csv").read_text().splitlines() == ["stroke,x_m,y_m"]

    port = _free_port()
    plo, pup = _probs((TR.Cue("sitting down", "idle", 5.0),))
    done = threading.Event()

    def sender():  # sitting down -> PEN_DOWN, from before the server listens until it stopped
        with ActionSender("127.0.0.1", port) as tx:
            for f in range(50):
                if done.is_set():
                    return
                tx.send(results_from_probs(["lower", "upper"], {"lower": plo[f], "upper": pup[f]}), time.time_ns())
                time.sleep(0.1)

    th = threading.Thread(target=sender, daemon=True)
    th.start()
    files = {k: tmp_path / f"r.{k}" for k in ("csv", "json", "png")}
    try:
        rc = main(["robot", "--udp-port", str(port), "--duration", "2", "--decoder", "cusum", "--log", str(files["csv"]),
                   "--trace", str(files["json"]), "--png", str(files["png"])])
    finally:
        done.set()
        th.join(2.0)
    out = capsys.readouterr().out
    assert rc == 0 and "stopped (--duration 2 s)" in out and "commands: PEN_DOWN 1" in out
    rows = list(csv.DictReader(files["csv"].open()))
    assert [(r["kind"], r["value"]) for r in rows if r["kind"] in ("command", "state")] == [
        ("state", "INIT"), ("command", "PEN_DOWN"), ("state", "PEN_DOWN")]
    trace = json.loads(files["json"].read_text())
    assert trace["units"] == "m" and trace["summary"]["datagrams"]["accepted"] >= 5
    assert files["png"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    bad_map = tmp_path / "map.json"
    bad_map.write_text(json.dumps({"walking": "JUMP"}))
    good_map = tmp_path / "good.json"
    good_map.write_text(json.dumps({"walking": "PEN_UP", "sitting down": "PEN_DOWN"}))
    log = tmp_path / "x.csv"
    base = ["robot", "--duration", "1"]
    refused(capsys, [*base, "--udp-port", "70000"], outputs=[log], expect="--udp-port")
    refused(capsys, [*base[:1], "--udp-port", "0", "--duration", "-1"], expect="--duration")
    refused(capsys, [*base, "--udp-port", "0", "--commands", bad_map], inputs=[bad_map], expect="JUMP")
    refused(capsys, [*base, "--udp-port", "0", "--commands", good_map, "--log", good_map], inputs=[good_map],
            expect="--log")
    refused(capsys, [*base, "--udp-port", "0", "--hold-s", "1", "--pause-s", "0.5"], expect="--pause-s")
    refused(capsys, [*base, "--udp-port", "0", "--trace", tmp_path / "t.txt"], expect="--trace")
    refused(capsys, [*base, "--udp-port", "0", "--decoder", "cusum", "--cusum-clip", "0"], expect="--cusum-clip")
    refused(capsys, [*base, "--udp-port", "0", "--decoder", "hmm", "--hmm-switch-rate", "20"], expect="half a switch")
    refused(capsys, [*base, "--udp-port", "0", "--decoder", "hmm", "--hmm-threshold", "1"], expect="--hmm-threshold")
    refused(capsys, [*base, "--udp-port", "0", "--ignore-flags", "sleepy"], expect="sleepy")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    refused(capsys, [*base, "--udp-port", "0", "--viewer"], expect="display")
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken:
        taken.bind(("127.0.0.1", 0))
        refused(capsys, [*base, "--udp-port", taken.getsockname()[1]], expect="cannot listen")
    assert not log.exists()


def test_humar_live_feeds_the_robot_server(shared_data, augmenter_weights, tmp_path):
    from humar_jax.cli import main

    d = shared_data / "pose2sim_demo"
    trial = d / "S00_P00_SingleParticipant" / "S00_P00_T01_BalancingTrial"
    pose = [require(trial / "pose" / f"cam0{c}_json") for c in (1, 2, 3, 4)]
    rx = ActionReceiver("127.0.0.1", 0)
    # the 1.65 s demo never fills the recogniser's window: every frame after the calibration is flagged
    # recognizer_warming, which the server skips by default; decode those here
    config = ServerConfig(hold_s=5.0, pause_s=30.0, ignore_flags=("calibrating",))
    server = RobotServer(rx, D.VoteConfig(frame_rate_hz=60.0), config=config)
    stop, result = threading.Event(), {}
    th = threading.Thread(target=lambda: result.update(server.run(stop=stop)), daemon=True)
    th.start()
    try:
        rc = main([str(a) for a in ["live", "--calib", require(d / "S00_Calibration" / "Calib_qualisys.toml"),
                                    "--pose", *pose, "--skeleton", "body25b", "--rate", "60", "--height", "1.72",
                                    "--mass", "70", "--calibration-s", "0.5", "--udp", f"127.0.0.1:{rx.address[1]}",
                                    "--summary", tmp_path / "live.json", "--quiet"]])
        time.sleep(0.3)
    finally:
        stop.set()
        th.join(5.0)
        rx.close()
    assert rc == 0 and not th.is_alive()
    sent = json.loads((tmp_path / "live.json").read_text())["udp"]["sent"]
    dg = result["datagrams"]
    assert sent >= 80 and dg["accepted"] >= 0.9 * sent and dg["sessions"] == 1
    decoded = dg["accepted"] - sum(dg["not_decoded"].values())
    confirms = [e for e in server.events if e.kind == "confirm"]
    print(f"live -> robot: sent {sent}, accepted {dg['accepted']}, decoded {decoded}, not decoded "
          f"{dg['not_decoded']}, flags {dg['flags']}; confirmed {[(e.value, e.detail) for e in confirms]}")
    assert decoded > 0 and confirms  # the decoder confirmed labels from the pipeline's probabilities


def test_ctrl_c_stops_cleanly_writes_the_outputs_and_prints_the_summary(tmp_path):
    log = tmp_path / "ctrl_c.csv"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(["humar", "robot", "--udp-port", "0", "--log", str(log), "--quiet"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)
    try:
        line = proc.stdout.readline()  # "listening on ...": the loop is about to start
        assert line.startswith("listening on 127.0.0.1:"), line + proc.stderr.read()
        port = int(line.split(":")[1].split()[0])
        with ActionSender("127.0.0.1", port) as tx:
            plo, pup = _probs((TR.Cue("standing", "idle", 1.0),))
            for f in range(3):
                tx.send(results_from_probs(["lower", "upper"], {"lower": plo[f], "upper": pup[f]}), time.time_ns())
        time.sleep(0.5)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert "stopped (Ctrl-C)" in out and "accepted 3 from 1 session(s)" in out and "Traceback" not in err
    rows = list(csv.DictReader(log.open()))
    assert rows[0]["value"] == "INIT" and any(r["kind"] == "session" for r in rows)
