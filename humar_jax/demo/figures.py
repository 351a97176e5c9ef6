"""The demo's figures: ``timeline.png`` (true vs recognised labels per group, and the commands each
decoder sent), ``board.png`` (the ink of every run against the ideal square) and ``stages.png``
(the camera view with its skeleton, per-frame stage errors on robust axes, joint angles, per-DoF
angle errors)."""

from __future__ import annotations

import textwrap
import warnings

import numpy as np

from humar_jax.demo.drawing import DECODER_TITLES, SHORT, all_ink, run_key

CMD_COLOURS = {"PEN_DOWN": "k", "PEN_UP": "0.5", "RIGHT": "C0", "FORWARD": "C2", "LEFT": "C1", "BACKWARD": "C4",
               "PAUSE": "C3"}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path, dpi=110) -> None:
    from humar_jax.safe_io import atomic_write

    with atomic_write(path, "wb") as fh:
        fig.savefig(fh, dpi=dpi, format="png")
    _plt().close(fig)


def _cue_lines(ax, onsets) -> None:
    for t in onsets[1:-1]:
        ax.axvline(t, color="0.35", lw=0.7, ls=":")


def timeline(path, session, labels: dict, drawing, rec_metrics: dict) -> None:
    plt = _plt()
    from matplotlib.patches import Patch

    from humar_jax.robot import trials as TR
    from humar_jax.robot.commands import Command

    t = session.time_s
    dt = t[1] - t[0]
    onsets = session.cue_onsets_s()
    cues = session.script.cues
    fig, axes = plt.subplots(4, 1, figsize=(13, 8.8), sharex=True,
                             gridspec_kw=dict(height_ratios=[0.55, 1, 1, 1.45]))
    # the cues: what the subject is asked to do, and the command it should give
    ax = axes[0]
    want = TR.cue_commands(cues)
    for i, c in enumerate(cues):
        ax.axvspan(onsets[i], onsets[i + 1], color="0.93" if i % 2 else "0.85", lw=0)
        name = c.upper if c.lower == "sitting" else c.lower
        cmd = Command(int(want[i])).name
        ax.text(0.5 * (onsets[i] + onsets[i + 1]), 0.5,
                textwrap.fill(name, 12 if onsets[i + 1] - onsets[i] < 5 else 30)
                + ("" if cmd == "NONE" else f"\n-> {cmd}"),
                ha="center", va="center", fontsize=7, color="k" if cmd == "NONE" else CMD_COLOURS[cmd])
    ax.set_yticks([0.5], ["cue"], fontsize=8)
    ax.set_ylim(0, 1)
    ax.set_title("the square protocol: the cue (seated from 'sitting down' until 'walking') and the command it asks "
                 "for", fontsize=9, loc="left")
    for ax, g in zip(axes[1:3], ("lower", "upper")):
        r = labels[g]
        C = len(r["class_names"])
        cmap = plt.get_cmap("tab10", C)
        rows = [("true", r["true"]), ("recognised (arg-max)", r["frame"]), ("voted (fused, 2 s)", r["voted"])]
        img = np.stack([np.where(v >= 0, v, -1) for _, v in rows[::-1]])
        ax.imshow(np.ma.masked_less(img, 0), aspect="auto", cmap=cmap, vmin=-0.5, vmax=C - 0.5,
                  extent=[t[0], t[-1] + dt, 0, len(rows)], interpolation="nearest", origin="lower")
        wrong = r["frame"] != r["true"]
        ax.fill_between(t, 1.0, 2.0, where=wrong, step="post", facecolor="none", edgecolor="k", hatch="////",
                        lw=0, alpha=0.35)
        ax.set_yticks(np.arange(len(rows)) + 0.5, [n for n, _ in rows[::-1]], fontsize=8)
        m = rec_metrics["groups"][g]
        ax.set_title(f"{g} body: frame accuracy {m['frame_acc']:.2f} (arg-max), {m['voted_acc']:.2f} (voted); "
                     "hatched = recognised wrong", fontsize=9, loc="left")
        present = sorted(set(r["true"]) | set(r["frame"][r["frame"] >= 0]))
        ax.legend(handles=[Patch(color=cmap(c), label=r["class_names"][c]) for c in present], fontsize=7,
                  loc="upper left", bbox_to_anchor=(1.0, 1.02), frameon=False)
        _cue_lines(ax, onsets)
    # commands
    ax = axes[3]
    runs = [("true", "vote"), ("true", "cusum"), ("recognised", "vote"), ("recognised", "cusum")]
    for row, (src, dec) in enumerate(runs[::-1]):
        k = run_key(src, dec)
        m = drawing.metrics[k]
        for e in m["emitted"]:
            ax.plot(e["t_s"], row, "v", ms=8, color=CMD_COLOURS[e["command"]])
            ax.text(e["t_s"], row + 0.18, SHORT[e["command"]], ha="center", fontsize=7)
        lat = m["median_latency_s"]
        tail = f"{m['late']} late, {m['never_sent']} never sent, {m['spurious']} spurious"
        ax.text(t[-1] + dt + 0.2, row, (f"median latency {lat:.1f} s\n" if lat is not None else "") + tail,
                va="center", fontsize=7)
    for i, w in enumerate(want):
        if w != Command.NONE:
            ax.axvspan(onsets[i], onsets[i] + 0.08, color=CMD_COLOURS[Command(int(w)).name], alpha=0.8)
    ax.set_yticks(range(len(runs)), [f"{s} labels\n{DECODER_TITLES[d]}" for s, d in runs[::-1]], fontsize=7)
    ax.set_ylim(-0.6, len(runs) - 0.2)
    ax.set_title("robot commands sent (triangles; coloured ticks at the bottom: the cue onset asking for that "
                 "command)", fontsize=9, loc="left")
    _cue_lines(ax, onsets)
    ax.set_xlabel("time (s)")
    ax.set_xlim(t[0], t[-1] + dt)
    fig.suptitle("humar demo: the square protocol, recognised online by the shipped AcT-mu-SAR, decoded into "
                 "robot commands", fontsize=11)
    fig.tight_layout(rect=(0, 0, 0.86, 0.97))
    _save(fig, path)


def board(path, drawing, script) -> None:
    plt = _plt()
    from humar_jax.robot import control

    ws = control.default_config().workspace_board_m
    fig, axes = plt.subplots(2, 2, figsize=(10, 8.6))
    side = script.side_m * 1e3
    x0, y0 = (1e3 * v for v in script.start_board_m)
    ideal = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0, 0]]) * side + (x0, y0)
    for ax, (src, dec) in zip(axes.ravel(), [("true", "vote"), ("true", "cusum"), ("recognised", "vote"),
                                             ("recognised", "cusum")]):
        k = run_key(src, dec)
        w = drawing.keys.index(k)
        m = drawing.metrics[k]
        ax.add_patch(plt.Rectangle((1e3 * ws[0], 1e3 * ws[2]), 1e3 * (ws[1] - ws[0]), 1e3 * (ws[3] - ws[2]),
                                   fill=False, ls="-", lw=0.8, color="0.6"))
        ax.plot(ideal[:, 0], ideal[:, 1], "--", color="0.55", lw=1.2, label=f"ideal square ({side:.0f} mm)")
        for i, s in enumerate(all_ink(drawing.result, w)):
            ax.plot(1e3 * s[:, 0], 1e3 * s[:, 1], "-", color="C0", lw=2.0, label="ink" if i == 0 else None)
        ax.plot(x0, y0, "o", color="k", ms=5, label="pen start (hovering)")
        res = drawing.result
        for e in drawing.metrics[k]["emitted"]:  # the pen where each side's command arrived
            if e["command"] in ("RIGHT", "FORWARD", "LEFT", "BACKWARD", "PAUSE"):
                j = min(int(np.searchsorted(res.t_s, e["t_s"] - 1e-9)), res.t_s.size - 1)
                p = 1e3 * res.p_board_tip_m[w, j, :2]
                ax.plot(*p, "s", ms=6, mfc="none", color=CMD_COLOURS[e["command"]])
                ax.annotate(f"{SHORT[e['command']]} {e['t_s']:.1f} s", p, textcoords="offset points",
                            xytext=(4, -11) if e["command"] == "PAUSE" else (4, 4),
                            fontsize=7, color=CMD_COLOURS[e["command"]])
        if m["square_drawn"]:
            msg = f"closure {m['closure_mm']:.1f} mm, corners off {m['corner_mm']:.1f} mm"
        else:
            msg = f"square not drawn: {m['not_drawn_because']}"
        ax.set_title(f"{src} labels, {DECODER_TITLES[dec]}\n{msg}", fontsize=9)
        ax.set_aspect("equal")
        ax.set_xlim(1e3 * ws[0] - 10, 1e3 * ws[1] + 10)
        ax.set_ylim(1e3 * ws[2] - 10, 1e3 * ws[3] + 10)
        ax.set_xlabel("board x, right (mm)", fontsize=8)
        ax.set_ylabel("board y, forward (mm)", fontsize=8)
        ax.tick_params(labelsize=7)
    handles, names = axes[0, 0].get_legend_handles_labels()
    handles.append(plt.Line2D([], [], marker="s", mfc="none", ls="", color="0.3"))
    names.append("pen when a side's command arrived (R, F, L, B; P = PAUSE)")
    fig.legend(handles, names, loc="lower center", ncol=4, fontsize=8, frameon=False)
    fig.suptitle("ink on the board before PEN_UP wipes it (grey box: the controller's workspace; the pen stops at "
                 "its edge)", fontsize=11)
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    _save(fig, path)


def _robust_ylim(series, q=(1.0, 99.0), pad=0.12):
    y = np.concatenate([np.asarray(s, float).ravel() for s in series])
    y = y[np.isfinite(y)]
    if y.size == 0:
        return 0.0, 1.0
    lo, hi = np.percentile(y, q)
    span = max(hi - lo, 1e-6)
    return lo - pad * span, hi + pad * span


def _running_median(y, n: int):
    from scipy.ndimage import median_filter

    y = np.asarray(y, float)
    ok = np.isfinite(y)
    if not ok.any():
        return y
    filled = np.interp(np.arange(y.size), np.flatnonzero(ok), y[ok])
    return np.where(ok, median_filter(filled, size=n, mode="nearest"), np.nan)


def _mark_outliers(ax, t, ys, lim, colours) -> int:
    """Points above ``lim[1]`` drawn as triangles on the top edge; returns how many."""
    n = 0
    for y, c in zip(ys, colours):
        out = np.isfinite(y) & (y > lim[1])
        if out.any():
            ax.plot(t[out], np.full(out.sum(), lim[1]), "^", color=c, ms=6, clip_on=False, zorder=5)
            n += int(out.sum())
    return n


def stages(path, session, perception, errors: dict, stage_metrics: dict) -> None:
    plt = _plt()
    from humar_jax.body.dofs import DOF_NAMES, dof_index
    from humar_jax.demo.movie import TRUNK
    from humar_jax.skeletons import HALPE26, bones

    tr, t = session.trial, session.time_s
    onsets = session.cue_onsets_s()
    fig, axes = plt.subplots(2, 2, figsize=(14, 9))
    # (a) camera 1 during the come sign (arms up, the confusable trio), with bones
    ax = axes[0, 0]
    i_come = next((i for i, c in enumerate(session.script.cues) if c.upper == "come sign two arms"), 0)
    f = int(np.searchsorted(t, 0.5 * (onsets[i_come] + onsets[i_come + 1])))
    names = list(HALPE26.names)
    pairs = [(a, b) for a, b, _ in bones(names)] + [(names.index(a), names.index(b)) for a, b in TRUNK]
    gt, det, conf = tr["kp2d_gt_px"][f, 0], tr["kp2d_px"][f, 0], tr["kp2d_conf"][f, 0]
    for j, (a, b) in enumerate(pairs):
        ax.plot(gt[[a, b], 0], gt[[a, b], 1], "-", color="0.6", lw=4, alpha=0.6,
                label="ground truth" if j == 0 else None)
        ax.plot(det[[a, b], 0], det[[a, b], 1], "-", color="C0", lw=1.5, label="detector model" if j == 0 else None)
    sc = ax.scatter(det[:, 0], det[:, 1], s=22, c=conf, cmap="viridis", vmin=0, vmax=1, zorder=3)
    fig.colorbar(sc, ax=ax, label="detector confidence", shrink=0.8)
    box = np.r_[np.nanmin(gt, 0), np.nanmax(gt, 0)]
    c, h = 0.5 * (box[:2] + box[2:]), 0.62 * max(box[3] - box[1], (box[2] - box[0]) * 0.75)
    ax.set_xlim(c[0] - h * 4 / 3, c[0] + h * 4 / 3)
    ax.set_ylim(c[1] + h, c[1] - h)
    ax.set_aspect("equal")
    ax.set_title(f"camera 1 (of 2, 30 cm apart), t = {t[f]:.1f} s: {session.script.cues[i_come].upper}, seated",
                 fontsize=9)
    ax.set_xlabel("u (px)")
    ax.set_ylabel("v (px)")
    ax.legend(fontsize=8, loc="lower right")
    # (b) per-frame errors, robust limits
    ax = axes[0, 1]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        ys = [np.nanmedian(errors["tri_m"], 1) * 1e3, np.nanmedian(errors["aug_m"], 1) * 1e3, errors["ik_rms_m"] * 1e3]
    labels = ["triangulated keypoints (median of 26)", "augmented markers (median of 43)", "IK marker RMS"]
    cols = ["C0", "C1", "C2"]
    win = max(1, int(round(1.0 / (t[1] - t[0]))))  # 1 s running median on top of the raw series
    for y, lab, col in zip(ys, labels, cols):
        ax.plot(t, y, color=col, lw=0.6, alpha=0.35)
        ax.plot(t, _running_median(y, win), color=col, lw=1.8, label=lab + ", 1 s running median")
    hi = _robust_ylim(ys)[1]
    lim = (0.0, 1.3 * hi)  # the 1-99 % range, and headroom for the legend
    ax.set_ylim(*lim)
    n = _mark_outliers(ax, t, ys, lim, cols)
    if n:
        top = max(float(np.nanmax(y)) for y in ys)
        ax.text(0.99, 0.8, f"{n} value{'s' * (n != 1)} beyond the axis (1-99 % range): triangles on the edge; "
                f"max {top:.0f} mm",
                transform=ax.transAxes, fontsize=7, va="top", ha="right")
    _cue_lines(ax, onsets)
    sm = stage_metrics
    ax.set_title(f"per-frame errors vs ground truth: keypoints median {sm['triangulation']['median_mm']:.0f} mm, "
                 f"markers {sm['augmenter_vs_true_markers']['median_mm']:.0f} mm", fontsize=9)
    ax.set_xlabel("time (s; dotted: cue onsets)")
    ax.set_ylabel("error (mm)")
    ax.legend(fontsize=7, loc="upper left", ncol=2)
    # (c) joint angles
    ax = axes[1, 0]
    q_gt, q = np.degrees(tr["q_rad"]), np.degrees(np.asarray(perception.out.q_rad, float))
    show = (("knee_flexion_r", "C0"), ("hip_flexion_r", "C1"), ("shoulder_flexion_l", "C2"), ("elbow_flexion_r", "C3"))
    for name, col in show:
        i = dof_index(name)
        ax.plot(t, q_gt[:, i], color=col, lw=2.5, alpha=0.45)
        ax.plot(t, q[:, i], color=col, lw=1, ls="--",
                label=f"{name} (RMSE {sm['ik_joint_angle_rmse_deg'][name]:.0f} deg)")
    lo, hi = _robust_ylim([q[:, dof_index(n)] for n, _ in show] + [q_gt[:, dof_index(n)] for n, _ in show])
    lim = (lo, hi + 0.3 * (hi - lo))  # headroom for the legend
    ax.set_ylim(*lim)
    _mark_outliers(ax, t, [q[:, dof_index(n)] for n, _ in show], lim, [c for _, c in show])
    _cue_lines(ax, onsets)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("angle (deg)")
    ax.set_title("joint angles: ground truth (thick) vs fused pipeline (dashed)", fontsize=9)
    ax.legend(fontsize=7, ncol=2, loc="upper left")
    # (d) RMSE per DoF
    ax = axes[1, 1]
    chain = [sm["ik_joint_angle_rmse_deg"][n] for n in DOF_NAMES]
    ref = [sm["ik_on_true_markers_joint_angle_rmse_deg"][n] for n in DOF_NAMES]
    x = np.arange(len(DOF_NAMES))
    ax.bar(x - 0.2, chain, 0.4, color="C0", label=f"whole chain (mean {sm['ik_joint_angle_rmse_deg_mean']:.1f} deg)")
    ax.bar(x + 0.2, ref, 0.4, color="C2",
           label=f"IK on the true markers (mean {sm['ik_on_true_markers_joint_angle_rmse_deg_mean']:.1f} deg)")
    ax.set_xticks(x, [n.replace("_", " ") for n in DOF_NAMES], rotation=70, fontsize=7)
    ax.set_ylabel("RMSE (deg)")
    ax.set_title("joint-angle error per degree of freedom", fontsize=9)
    ax.legend(fontsize=8)
    fig.suptitle("humar demo, stage by stage: 2D detector model -> triangulation -> LSTM augmenter -> calibrated IK "
                 "(fused step)", fontsize=11)
    fig.tight_layout()
    _save(fig, path)
