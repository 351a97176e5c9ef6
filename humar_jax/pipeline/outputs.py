"""What ``humar run`` writes for a recording: TRCs (Halpe-26 keypoints, and keypoints + augmented
markers as Pose2Sim's ``*_LSTM.trc``), the joint angles (OpenSim ``.mot``), a per-frame labels CSV,
a summary JSON and a summary plot."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from humar_jax.io.udp import FLAGS

#: The angles the summary plot shows (the legs and the elbows: what a user checks first).
PLOT_DOFS = ("hip_flexion_r", "hip_flexion_l", "knee_flexion_r", "knee_flexion_l", "elbow_flexion_r", "elbow_flexion_l")


def flag_names(flags: int) -> str:
    """``"calibrating|person_lost"`` of a flags word (empty: none)."""
    return "|".join(name for bit, name in FLAGS.items() if int(flags) & bit)


def summary(out, rec, spec, config, window, seconds: float) -> dict:
    """Numbers a person reads first: frames, triangulated share, IK residual, labels, flags."""
    valid = np.asarray(out.kp_valid)
    rms = np.asarray(out.ik_rms_m, np.float64)
    flags = np.asarray(out.flags)
    labels = {}
    for i, g in enumerate(spec.groups):
        lab = np.asarray(out.label)[:, i]
        changes = int(np.sum(lab[1:] != lab[:-1])) if len(lab) > 1 else 0
        counts = {g.class_names[c]: int(np.sum(lab == c)) for c in np.unique(lab[lab >= 0])}
        labels[g.name] = dict(confirmed_frames=counts, changes=changes)
    return dict(
        frames=rec.num_frames, views=rec.num_views, rate_hz=rec.rate_hz, source=rec.source,
        calibration_window=None if window is None else [int(window[0]), int(window[1])],
        points_triangulated=float(valid.mean()), frames_all_points=float(valid.all(-1).mean()),
        mean_reprojection_px=float(np.nanmean(np.asarray(out.reproj_px))) if valid.any() else None,
        ik_rms_mm=dict(median=float(np.nanmedian(rms) * 1e3) if np.isfinite(rms).any() else None,
                       p95=float(np.nanpercentile(rms, 95) * 1e3) if np.isfinite(rms).any() else None),
        flags={name: int(np.sum(flags & bit > 0)) for bit, name in FLAGS.items()}, labels=labels,
        recogniser=dict(input=config.input_kind, window=config.window, decimation=config.decimation,
                        vote_frames=config.vote_frames, vote_threshold=config.vote_threshold),
        seconds=seconds, ms_per_frame=1e3 * seconds / max(rec.num_frames, 1),
    )  # fmt: skip


def write_labels_csv(path: Path, out, rec, spec) -> None:
    """Per frame: ``frame, time_s, flags, flag_names``, then per label group ``<g>_frame_label``
    (this frame's arg-max class), ``<g>_label`` (the voted, confirmed class) and ``<g>_p`` (the
    frame label's probability); empty where there is none yet."""
    head = ["frame", "time_s", "flags", "flag_names"]
    for g in spec.groups:
        head += [f"{g.name}_frame_label", f"{g.name}_label", f"{g.name}_p"]
    fl, lab = np.asarray(out.frame_label), np.asarray(out.label)
    probs = [np.asarray(p) for p in out.probs]
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(head)
        for t in range(rec.num_frames):
            row = [int(rec.frame_numbers[t]), f"{rec.time_s[t]:.6f}", int(out.flags[t]), flag_names(out.flags[t])]
            for i, g in enumerate(spec.groups):
                a, b = int(fl[t, i]), int(lab[t, i])
                row += [g.class_names[a] if a >= 0 else "", g.class_names[b] if b >= 0 else "",
                        f"{probs[i][t, a]:.4f}" if a >= 0 else ""]
            w.writerow(row)


def _robust_limits(y: np.ndarray, pad: float = 0.1):
    y = y[np.isfinite(y)]
    if y.size == 0:
        return None
    lo, hi = np.percentile(y, [1, 99])
    span = max(hi - lo, 1e-6)
    return lo - pad * span, hi + pad * span


def plot_summary(path: Path, out, rec, spec, title: str) -> None:
    """Angles, labels and quality over time, on robust axis limits (outliers clipped and marked)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from humar_jax.body.dofs import dof_indices

    t = rec.time_s
    G = len(spec.groups)
    fig, axes = plt.subplots(2 + G, 1, figsize=(11, 2.2 * (2 + G) + 0.6), sharex=True,
                             gridspec_kw=dict(height_ratios=[2.2] + [1.0] * G + [1.4]))
    ax = axes[0]
    q = np.rad2deg(np.asarray(out.q_rad, np.float64))
    cols = dof_indices(PLOT_DOFS)
    for name, c in zip(PLOT_DOFS, cols):
        ax.plot(t, q[:, c], lw=1.2, label=name.replace("_", " "), ls="-" if name.endswith("_r") else "--")
    lim = _robust_limits(q[:, cols])
    if lim:
        ax.set_ylim(*lim)
        out_of = (q[:, cols] < lim[0]) | (q[:, cols] > lim[1])
        if out_of.any():
            rows = np.nonzero(out_of.any(1))[0]
            ax.plot(t[rows], np.full(rows.size, lim[1]), "v", color="k", ms=4, label="clipped (outside the 1-99 % range)")
    ax.set_ylabel("angle (deg)")
    ax.legend(ncol=4, fontsize=7, loc="upper right")
    ax.set_title(title, fontsize=10)
    for i, g in enumerate(spec.groups):
        ax = axes[1 + i]
        fl = np.asarray(out.frame_label)[:, i].astype(float)
        lab = np.asarray(out.label)[:, i].astype(float)
        ax.plot(t, np.where(fl >= 0, fl, np.nan), ".", ms=2.5, color="0.6", label="frame label (arg-max)")
        ax.step(t, np.where(lab >= 0, lab, np.nan), where="post", lw=2.0, color="C3", label="voted label")
        ax.set_yticks(range(g.num_classes))
        ax.set_yticklabels(g.class_names, fontsize=6)
        ax.set_ylim(-0.5, g.num_classes - 0.5)
        ax.set_ylabel(g.name, fontsize=8)
        ax.legend(fontsize=7, loc="upper right")
    ax = axes[-1]
    ax.plot(t, 100 * np.asarray(out.kp_valid).mean(-1), lw=1, color="C0", label="keypoints triangulated (%)")
    ax.set_ylim(-5, 105)
    ax.set_ylabel("%", color="C0")
    ax2 = ax.twinx()
    rms = 1e3 * np.asarray(out.ik_rms_m, np.float64)
    ax2.plot(t, rms, lw=1, color="C1", label="IK marker RMS (mm)")
    lim = _robust_limits(rms)
    if lim:
        ax2.set_ylim(0, lim[1])
    ax2.set_ylabel("IK RMS (mm)", color="C1")
    flags = np.asarray(out.flags)
    for k, (bit, name) in enumerate(FLAGS.items()):
        on = (flags & bit) > 0
        if on.any():
            ax.plot(t[on], np.full(on.sum(), 100 - 8 * k), "|", ms=5, label=name)
    ax.legend(fontsize=6, loc="lower left", ncol=4)
    ax.set_xlabel("time (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_all(folder: Path, stem: str, out, rec, spec, config, window, seconds: float, title: str,
              extra: dict | None = None) -> dict:
    """Every output of one recording into ``folder`` (a staging folder: nothing is renamed here)."""
    from humar_jax.body.model import MARKER_NAMES
    from humar_jax.io.mot import write_mot
    from humar_jax.io.trc import write_trc
    from humar_jax.skeletons import HALPE26

    kp = np.asarray(out.kp_world_m, np.float64)
    mk = np.asarray(out.markers_world_m, np.float64)
    start = int(rec.frame_numbers[0]) + 1
    write_trc(folder / f"{stem}.trc", HALPE26.names, kp, rec.rate_hz, start_frame=start)
    write_trc(folder / f"{stem}_LSTM.trc", tuple(HALPE26.names) + tuple(MARKER_NAMES), np.concatenate([kp, mk], 1),
              rec.rate_hz, start_frame=start)
    write_mot(folder / f"{stem}.mot", rec.time_s, np.asarray(out.root, np.float64), np.asarray(out.q_rad, np.float64),
              name=stem)
    write_labels_csv(folder / f"{stem}_labels.csv", out, rec, spec)
    plot_summary(folder / "summary.png", out, rec, spec, title)
    s = summary(out, rec, spec, config, window, seconds) | (extra or {})
    (folder / "summary.json").write_text(json.dumps(s, indent=1))
    return s
