"""``report.md`` and the console summary of the demo, from its metrics (``demo_metrics.json``)."""

from __future__ import annotations

from humar_jax.demo.drawing import DECODER_TITLES, DECODERS, SOURCES, run_key


def _f(v, fmt=".1f", none="-") -> str:
    return none if v is None else format(v, fmt)


def _stage_rows(m: dict) -> list[tuple[str, dict]]:
    s = m["stages"]
    return [("triangulated keypoints vs ground truth (mm)", s["triangulation"]),
            ("augmented markers vs true markers (mm)", s["augmenter_vs_true_markers"]),
            ("  same, augmenter fed the true keypoints (mm)", s["augmenter_on_true_keypoints_vs_true_markers"]),
            ("IK marker RMS per frame (mm)", s["ik_marker_rms"]),
            ("  same, IK on the true markers (mm)", s["ik_on_true_markers_marker_rms"])]


def markdown(m: dict) -> str:
    c, s, r = m["config"], m["stages"], m["recognition"]
    L = ["# humar demo", "",
         f"A scripted session of {m['session']['duration_s']:g} s: a {m['subject']['height_m']:.2f} m, "
         f"{m['subject']['mass_kg']:.0f} kg subject performs the paper's square protocol in front of the default "
         f"stereo rig (two cameras 30 cm apart), {m['frames']} frames at {c['rate_hz']:g} Hz, seed {c['seed']}. "
         "The HUMAR-S generator renders the two cameras' noisy 2D keypoints; the fused pipeline "
         "(triangulation, LSTM augmenter, IK calibrated on frames "
         f"{m['calibration_window'][0]}-{m['calibration_window'][1] - 1} of the standing start, the shipped "
         "recogniser at 10 Hz) labels every frame; two decoders turn the labels into commands for the simulated "
         "KUKA pen, for the recognised labels and for the true ones.", "",
         "| cue | from (s) | for (s) | command |", "|---|---|---|---|"]
    for q in m["session"]["cues"]:
        L.append(f"| {q['lower']} / {q['upper']} | {q['onset_s']:.1f} | {q['duration_s']:.1f} | {q['command']} |")
    L += ["", "## Stage errors against the ground truth", "", "| stage | median | p95 | max |", "|---|---|---|---|"]
    for name, d in _stage_rows(m):
        L.append(f"| {name.strip()} | {d['median_mm']:.1f} | {d['p95_mm']:.1f} | {d['max_mm']:.0f} |")
    L += ["", f"{100 * s['triangulation']['valid_fraction']:.1f} % of the keypoints triangulated. Joint-angle RMSE, "
          f"mean over the 22 DoF: **{s['ik_joint_angle_rmse_deg_mean']:.1f} deg** (IK alone on the true markers: "
          f"{s['ik_on_true_markers_joint_angle_rmse_deg_mean']:.2f} deg; the generator body is not the fitting model). "
          "IK on the true markers leaves a median marker RMS of "
          f"{s['ik_on_true_markers_marker_rms_median_mm']['standing']:.1f} mm standing and "
          f"{_f(s['ik_on_true_markers_marker_rms_median_mm']['sitting'])} mm seated: the generator's soft-tissue "
          "artefact grows with hip and knee flexion, and most of this session is seated. "
          "`stages.png` shows the errors per frame and per DoF.", "",
          "## Recognition (shipped AcT-mu-SAR, online)", "",
          "| group | frame accuracy (arg-max) | voted (2 s, 50 %) | class: recall (frames) |", "|---|---|---|---|"]
    for g, d in r["groups"].items():
        per = "; ".join(f"{k} {v['recall']:.2f} ({v['frames']})" for k, v in d["per_class"].items())
        L.append(f"| {g} | {d['frame_acc']:.3f} | {d['voted_acc']:.3f} | {per} |")
    L += ["", "Recall counts camera frames from the label's onset in the ground truth (labels change at motion "
          "onset); a 2 s recogniser window and the 2 s vote lag every change, so short labels score low. "
          "`timeline.png` shows where it is wrong.", "",
          "## Robot", "",
          f"Square side asked for: {1e3 * m['robot']['side_m']:.0f} mm ({m['robot']['side_s']:g} s at "
          f"{1e3 * m['robot']['speed_m_s']:.0f} mm/s). Latency = cue onset to the command (includes the subject's "
          "reaction, the motion, the recogniser and the decoder); late = sent only after its cue had ended; "
          "spurious = sent but answering no cue; closure = pen at PAUSE to pen at RIGHT; corners = mean distance of "
          "the pen at the four corner commands from the ideal square.", "",
          "| labels | decoder | square | closure (mm) | corners (mm) | median latency (s) | late | never sent | "
          "spurious |", "|---|---|---|---|---|---|---|---|---|"]
    for src in SOURCES:
        for dec in DECODERS:
            d = m["robot"]["runs"][run_key(src, dec)]
            sq = "drawn" if d["square_drawn"] else f"not drawn ({d['not_drawn_because']})"
            L.append(f"| {src} | {DECODER_TITLES[dec]} | {sq} | {_f(d['closure_mm'])} | {_f(d['corner_mm'])} | "
                     f"{_f(d['median_latency_s'], '.2f')} | {d['late']} | {d['never_sent']} | {d['spurious']} |")
    L += ["", "Latency per cue (s):", "", "| cue -> command | " + " | ".join(
        f"{s} / {d}" for s in SOURCES for d in DECODERS) + " |", "|---|" + "---|" * (len(SOURCES) * len(DECODERS))]
    first = m["robot"]["runs"][run_key(SOURCES[0], DECODERS[0])]["latency_s"]
    for cue in first:
        L.append(f"| {cue} | " + " | ".join(_f(m["robot"]["runs"][run_key(s, d)]["latency_s"][cue], ".1f", "never")
                                           for s in SOURCES for d in DECODERS) + " |")
    g = m["robot"]["gif"]
    if g.get("error"):
        L += ["", f"`robot.gif` was not written: {g['error']}"]
    else:
        L += ["", f"`robot.gif`: the recognised-labels run with the paper's vote buffer, {g['frames']} frames at "
              f"{g['fps']:g} fps, {g['wh'][0]}x{g['wh'][1]}; its MuJoCo run (`control.simulate`, float64) stays "
              f"within {m['robot']['gif_vs_rollout_mm']:.2f} mm of the batched rollout's (float32 controller)."]
    L += ["`board.png`: every run's ink.", "", "## Timings (s)", "", "| step | s |", "|---|---|"]
    L += [f"| {k} | {v:.1f} |" for k, v in m["timings_s"].items()]
    L += ["", "First runs include JIT compilation (cached in the user cache afterwards)."]
    return "\n".join(L) + "\n"


def console(m: dict, out) -> None:
    c, s, r = m["config"], m["stages"], m["recognition"]
    print(f"\nhumar demo: the square protocol, {m['session']['duration_s']:g} s, {m['frames']} frames at "
          f"{c['rate_hz']:g} Hz, subject {m['subject']['height_m']:.2f} m / {m['subject']['mass_kg']:.0f} kg, "
          "default stereo rig\n")
    print(f"{'stage':<48}{'median':>9}{'p95':>9}")
    for name, d in _stage_rows(m):
        print(f"{name:<48}{d['median_mm']:>9.1f}{d['p95_mm']:>9.1f}")
    print(f"joint-angle RMSE, mean over 22 DoF: {s['ik_joint_angle_rmse_deg_mean']:.1f} deg (IK on the true markers "
          f"{s['ik_on_true_markers_joint_angle_rmse_deg_mean']:.2f}); {100 * s['triangulation']['valid_fraction']:.1f} "
          "% of keypoints triangulated")
    print("recognised (shipped AcT-mu-SAR, online, 10 Hz): frame accuracy "
          + ", ".join(f"{g} {d['frame_acc']:.3f} (voted {d['voted_acc']:.3f})" for g, d in r["groups"].items()))
    print(f"\n{'robot run':<34}{'square':<10}{'closure':>9}{'corners':>9}{'latency':>9}{'late':>6}{'never':>7}"
          f"{'spurious':>9}")
    for src in SOURCES:
        for dec in DECODERS:
            d = m["robot"]["runs"][run_key(src, dec)]
            print(f"{src + ' labels, ' + dec:<34}{'drawn' if d['square_drawn'] else 'NOT':<10}"
                  f"{_f(d['closure_mm']) + ' mm':>9}{_f(d['corner_mm']) + ' mm':>9}"
                  f"{_f(d['median_latency_s'], '.2f') + ' s':>9}{d['late']:>6}{d['never_sent']:>7}{d['spurious']:>9}")
    t = m["timings_s"]
    print("\ntimes (s): " + ", ".join(f"{k.removesuffix('_s')} {v:.1f}" for k, v in t.items()))
    print(f"wrote {out}/: robot.gif, timeline.png, board.png, stages.png, report.md, demo_metrics.json, "
          "keypoints_3d.trc, markers_augmented.trc, angles.mot")
