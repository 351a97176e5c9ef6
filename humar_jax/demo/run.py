"""``run_demo``: synthesise the scripted session, run the fused pipeline, drive the robot, write
every output; a progress bar on stderr follows the stages."""

from __future__ import annotations

import json
import os
import sys
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from humar_jax.demo import config as CF
from humar_jax.demo import drawing as DR
from humar_jax.demo import perception as PE
from humar_jax.demo.session import synthesise

#: Share of the progress bar per stage (roughly their share of the run time on 2 CPU cores).
STAGE_WEIGHTS = {"synthesise": 8, "fused pipeline": 40, "robot": 7, "robot.gif": 30, "figures": 15}


class _Progress:
    """One bar over the stages: ``stage(name)`` starts one, ``set(fraction)`` moves within it."""

    def __init__(self, enabled: bool):
        from tqdm import tqdm

        self.bar = tqdm(total=sum(STAGE_WEIGHTS.values()), disable=not enabled, leave=False, unit="%",
                        bar_format="{desc:<16} {percentage:3.0f}%|{bar}| {elapsed}")
        self.base, self.weight, self.done = 0.0, 0.0, 0.0

    def stage(self, name: str) -> None:
        self.base += self.weight
        self.weight = STAGE_WEIGHTS[name]
        self.bar.set_description_str(name)
        self.set(0.0)

    def set(self, fraction: float) -> None:
        now = self.base + self.weight * min(max(fraction, 0.0), 1.0)
        self.bar.update(now - self.done)
        self.done = now

    def close(self) -> None:
        self.bar.close()


def _session_metrics(session) -> dict:
    from humar_jax.robot import trials as TR
    from humar_jax.robot.commands import Command

    want = TR.cue_commands(session.script.cues)
    on = session.cue_onsets_s()
    return {"duration_s": session.script.duration_s,
            "cues": [{"lower": c.lower, "upper": c.upper, "onset_s": float(on[i]), "duration_s": c.duration_s,
                      "command": Command(int(want[i])).name} for i, c in enumerate(session.script.cues)],
            "motion_onsets_s": {"lower": [round(s.onset_s, 2) for s in session.plan.lower],
                                "upper": [round(s.onset_s, 2) for s in session.plan.upper]}}


def _write_motion_files(out: Path, session, perception) -> None:
    from humar_jax.body.model import MARKER_NAMES
    from humar_jax.io.mot import write_mot
    from humar_jax.io.trc import write_trc
    from humar_jax.skeletons import HALPE26

    o, rate_hz = perception.out, float(perception.config.rate_hz)
    kp = np.asarray(o.kp_world_m, np.float64)
    write_trc(out / "keypoints_3d.trc", HALPE26.names, kp, rate_hz)
    write_trc(out / "markers_augmented.trc", list(HALPE26.names) + list(MARKER_NAMES),
              np.concatenate([kp, np.asarray(o.markers_world_m, np.float64)], axis=1), rate_hz)
    write_mot(out / "angles.mot", session.time_s, np.asarray(o.root, np.float64), np.asarray(o.q_rad, np.float64))


def run_demo(config: CF.DemoConfig, out_dir: str | Path) -> dict:
    """Run the demo, write its files to ``out_dir`` and return the metrics (also printed)."""
    from humar_jax import interrupts
    from humar_jax.demo import figures, movie, report
    from humar_jax.safe_io import check_outputs, write_text

    config.validate()
    os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen rendering (robot.gif); read when MuJoCo is imported
    script = CF.script(config)
    out = Path(out_dir)
    check_outputs({}, {"--out": out / "demo_metrics.json"})  # a writable folder, before the minutes of work
    out.mkdir(parents=True, exist_ok=True)
    timings: dict[str, float] = {}
    bar = _Progress(config.progress)
    try:
        t0 = time.perf_counter()
        bar.stage("synthesise")
        session = synthesise(config, script)
        timings["synthesise_s"] = time.perf_counter() - t0
        interrupts.checkpoint()

        t0 = time.perf_counter()
        bar.stage("fused pipeline")
        n = len(session.time_s)
        done = [0]

        def on_chunk(frames):
            done[0] += frames
            bar.set(0.9 * done[0] / n)

        perception = PE.run(config, session, on_chunk=on_chunk)
        stage = PE.stage_errors(session, perception)
        labels = PE.group_labels(session, perception)
        rec_metrics = PE.recognition_metrics(labels)
        timings["fused_pipeline_s"] = time.perf_counter() - t0
        interrupts.checkpoint()

        t0 = time.perf_counter()
        bar.stage("robot")
        drawing = DR.run(script, labels, perception.decimation)
        # the fused step's own vote and robot.decoders' vote buffer read the same 10 Hz frames
        vote_agrees = {g: bool(np.array_equal(labels[g]["voted"][::perception.decimation],
                                              _vote_10hz(labels[g]["probs"][::perception.decimation])))
                       for g in labels}
        timings["robot_s"] = time.perf_counter() - t0
        interrupts.checkpoint()

        t0 = time.perf_counter()
        bar.stage("robot.gif")
        try:
            gif, sim = movie.write_gif(out / "robot.gif", session, labels, drawing.commands["recognised/vote"],
                                       script, drawing.setup, config.fps, on_frame=lambda i, k: bar.set(i / k))
            # the rendered run (control.simulate, float64 controller) against the batched rollout's world
            w, rec = drawing.keys.index("recognised/vote"), drawing.result
            k = np.minimum(np.round(rec.t_s / float(sim.t_s[1] - sim.t_s[0])).astype(int), len(sim.t_s) - 1)
            gif_vs_rollout_mm = float(np.max(np.linalg.norm(sim.p_board_tip_m[k] - rec.p_board_tip_m[w], axis=-1)))
            gif_vs_rollout_mm *= 1e3
        except movie.RenderingUnavailable as exc:  # everything else is still written; the reason is printed
            gif, gif_vs_rollout_mm = {"frames": 0, "error": str(exc)}, None
        timings["robot_gif_s"] = time.perf_counter() - t0

        t0 = time.perf_counter()
        bar.stage("figures")
        metrics = {
            "config": asdict(config),
            "subject": {"height_m": session.subject.height_m, "mass_kg": session.subject.mass_kg,
                        "sex": session.subject.sex, "reaction_s": session.subject.reaction_s},
            "session": _session_metrics(session),
            "frames": int(n),
            "calibration_window": list(perception.window),
            "stages": stage["metrics"],
            "recognition": {**rec_metrics, "fused_vote_equals_decoder_vote": vote_agrees},
            "robot": {"side_s": script.side_s, "side_m": script.side_m, "speed_m_s": script.speed_m_s,
                      "start_board_m": list(script.start_board_m), "decoders": DR.DECODER_TITLES,
                      "runs": drawing.metrics, "gif": gif, "gif_vs_rollout_mm": gif_vs_rollout_mm},
            "timings_s": timings,
        }
        figures.timeline(out / "timeline.png", session, labels, drawing, rec_metrics)
        bar.set(0.35)
        figures.board(out / "board.png", drawing, script)
        bar.set(0.6)
        figures.stages(out / "stages.png", session, perception, stage["errors"], stage["metrics"])
        bar.set(0.9)
        _write_motion_files(out, session, perception)
        timings["figures_s"] = time.perf_counter() - t0
        timings["total_s"] = sum(v for k, v in timings.items() if k != "total_s")
        write_text(out / "demo_metrics.json", json.dumps(metrics, indent=2))
        write_text(out / "report.md", report.markdown(metrics))
        bar.set(1.0)
    finally:
        bar.close()
    report.console(metrics, out)
    if gif.get("error"):
        print(f"warning: robot.gif not written: {gif['error']}", file=sys.stderr)
    return metrics


def _vote_10hz(probs: np.ndarray) -> np.ndarray:
    from humar_jax.robot import decoders as D

    return np.asarray(D.decode(DR.decoder_config("vote"), probs.astype(np.float32)))
