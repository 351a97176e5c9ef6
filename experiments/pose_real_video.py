"""Real video to 3D keypoints and angles: `humar run --video` (BlazePose, then the fused step) on the
Pose2Sim demo's four balancing-trial videos with its calibration, against Pose2Sim's own
OpenPose-based TRC and OpenSim's reference angles.

    python experiments/pose_real_video.py [--work out/pose_real_video]

Per joint (hips, knees, ankles, shoulders, elbows, wrists): median and p95 3D distance to Pose2Sim's
`S00_P00_T01_BalancingTrial_0-100.trc`, the share of frames triangulated, with all four cameras and
with two (cam01 + cam02; cam01 + cam03). Part of the distance is anatomical: BlazePose's and
OpenPose's hips are not the same point. Then the joint angles of the whole chain on video (the
static trial's videos calibrate the subject) against OpenSim's reference results: r per DoF.
Last, the same camera subsets triangulating Pose2Sim's own OpenPose keypoints (the reference's own
input, ``humar triangulate --cameras``): what dropping cameras costs with no detector difference.
Writes ``results/pose_real_video.{json,md}``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _bench import load_info, machine_info  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
JOINTS = ("RHip", "LHip", "RKnee", "LKnee", "RAnkle", "LAnkle", "RShoulder", "LShoulder", "RElbow", "LElbow",
          "RWrist", "LWrist")


def _cli(*argv) -> str:
    p = subprocess.run([sys.executable, "-m", "humar_jax.cli", *map(str, argv)], check=True, capture_output=True,
                       text=True)
    return p.stdout + p.stderr


def compare(trc: Path, ref: Path) -> dict:
    from humar_jax.io.trc import read_trc_world

    a, xa, _ = read_trc_world(trc)
    b, xb, _ = read_trc_world(ref)
    n = min(len(xa), len(xb))
    d = np.stack([np.linalg.norm(xa[:n, a.names.index(j)] - xb[:n, b.names.index(j)], axis=1) for j in JOINTS], 1)
    d *= 1e3
    return dict(frames=n, triangulated=float(np.mean(np.isfinite(d).all(axis=1))),
                median_mm=float(np.nanmedian(d)), p95_mm=float(np.nanpercentile(d, 95)),
                per_joint={j: dict(median_mm=float(np.nanmedian(d[:, i])), p95_mm=float(np.nanpercentile(d[:, i], 95)))
                           for i, j in enumerate(JOINTS)})


PAIRS = {f"{a}_{s}": f"{b}_{s}" for s in "rl" for a, b in (
    ("hip_flexion", "hip_flexion"), ("hip_adduction", "hip_adduction"), ("knee_flexion", "knee_angle"),
    ("ankle_dorsiflexion", "ankle_angle"))}


def run_chain(trial: Path, calib: Path, work: Path, cams, static: Path) -> dict:
    """`humar run --video` (BlazePose -> fused step) on ``cams``, the static trial's videos
    calibrating the subject; its TRC vs Pose2Sim's and its angles vs OpenSim's reference."""
    name = "cams" + "".join(map(str, cams))
    out = work / name
    if not (out / "summary.json").is_file():
        sel = [] if len(cams) == 4 else ["--cameras", ",".join(str(c - 1) for c in cams)]
        _cli("run", "--calib", calib, "--video", *[trial / "videos" / f"cam0{c}.mp4" for c in cams], "--static-video",
             *[static / "videos" / f"cam0{c}.mp4" for c in cams], "--height", "1.72", "--mass", "70", "--out", out,
             "--no-progress", *sel)
    s = json.loads((out / "summary.json").read_text())
    return dict(summary={k: s[k] for k in ("frames", "points_triangulated", "frames_all_points", "mean_reprojection_px",
                                          "ik_rms_mm", "ms_per_frame", "pose_seconds")},
                angles=angles_vs_reference(out / f"{name}.mot", trial), trc=str(out / f"{name}.trc"))


def openpose_subset(trial: Path, calib: Path, work: Path, cams, ref: Path) -> dict:
    """`humar triangulate` on Pose2Sim's own OpenPose JSON of ``cams``, against its 4-camera TRC ``ref``."""
    out = work / ("openpose_cams" + "".join(map(str, cams)) + ".trc")
    if not out.is_file():
        _cli("triangulate", "--calib", calib, "--pose", *[trial / "pose" / f"cam0{c}_json" for c in cams],
             "--cameras", ",".join(str(c - 1) for c in cams), "--out", out)
    return compare(out, ref)


def angles_vs_reference(mot: Path, trial: Path) -> dict:
    from humar_jax.io.mot import mot_column, read_mot

    ours_c, ours, _ = read_mot(mot)
    ref_path = trial.parent / "S00_P00_OpenSim_reference" / "S00_P00_T01_BalancingTrial_filt_butterworth_0-100_LSTM.mot"
    ref_c, ref, _ = read_mot(ref_path)
    t, tr = mot_column(ours_c, ours, "time"), mot_column(ref_c, ref, "time")
    out = {}
    for a, b in PAIRS.items():
        r_ref = np.interp(t, tr, mot_column(ref_c, ref, b), left=np.nan, right=np.nan)
        est = mot_column(ours_c, ours, a)
        ok = np.isfinite(r_ref) & np.isfinite(est)
        out[a] = dict(r=float(np.corrcoef(est[ok], r_ref[ok])[0, 1]), offset_deg=float(np.mean(est[ok] - r_ref[ok])),
                      rmse_deg=float(np.sqrt(np.mean((est[ok] - r_ref[ok]) ** 2))), frames=int(ok.sum()))
    return out


def _distance_row(name: str, r: dict, extra: str = "") -> str:
    """A Markdown row: share triangulated, median, p95, ``extra`` columns, then median / p95 per joint."""
    return (f"| {name} | {r['triangulated']:.0%} | {r['median_mm']:.0f} | {r['p95_mm']:.0f} | {extra}"
            + " | ".join(f"{r['per_joint'][j]['median_mm']:.0f} / {r['per_joint'][j]['p95_mm']:.0f}" for j in JOINTS) + " |")


def main() -> None:
    shared = Path(os.environ.get("HUMAR_SHARED_DATA", ROOT.parent / "shared" / "data"))
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--work", default=str(ROOT / "out" / "pose_real_video"))
    args = ap.parse_args()
    demo = shared / "pose2sim_demo"
    trial = demo / "S00_P00_SingleParticipant" / "S00_P00_T01_BalancingTrial"
    static = trial.parent / "S00_P00_T00_StaticTrial"
    calib = demo / "S00_Calibration" / "Calib_qualisys.toml"
    ref = trial / "pose-3d" / "S00_P00_T01_BalancingTrial_0-100.trc"
    work = Path(args.work)
    work.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    res = dict(machine=machine_info("humar run --video on real video"), load=load_info(), reference=str(ref), runs={})
    for name, cams in (("4 cameras", (1, 2, 3, 4)), ("cam01 + cam02", (1, 2)), ("cam01 + cam03", (1, 3))):
        r = run_chain(trial, calib, work, cams, static)
        r |= compare(Path(r.pop("trc")), ref)
        res["runs"][name] = r
        print(f"{name}: triangulated {r['triangulated']:.0%}, median {r['median_mm']:.0f} mm, p95 {r['p95_mm']:.0f} mm, "
              f"reprojection {r['summary']['mean_reprojection_px']:.1f} px; " +
              ", ".join(f"{k} r {v['r']:.2f}" for k, v in r["angles"].items()), flush=True)
    res["openpose_subsets"] = {}
    for name, cams in (("cam01 + cam02", (1, 2)), ("cam01 + cam03", (1, 3))):
        r = res["openpose_subsets"][name] = openpose_subset(trial, calib, work, cams, ref)
        print(f"OpenPose keypoints, {name}: triangulated {r['triangulated']:.0%}, median {r['median_mm']:.0f} mm, "
              f"p95 {r['p95_mm']:.0f} mm", flush=True)
    res["seconds"] = time.perf_counter() - t0
    out = ROOT / "results"
    (out / "pose_real_video.json").write_text(json.dumps(res, indent=1))
    lines = ["# Real video -> 3D keypoints and joint angles (experiments/pose_real_video.py)", "",
             f"Machine: {res['machine'].get('cpu')}; `humar run --video` (BlazePose, then the fused step: swap repair, "
             "view exclusion at 30 px, augmenter, IK on a body calibrated on the static trial's videos, recogniser) on "
             "the Pose2Sim demo's 1080 x 1920 60-fps balancing-trial videos, against Pose2Sim's OpenPose-based TRC "
             "(issue 11's bounds: >= 95 % of frames triangulated, median <= 50 mm, p95 <= 130 mm) and OpenSim's "
             "reference angles (`S00_P00_OpenSim_reference/*_LSTM.mot`).", "",
             "| cameras | triangulated | median (mm) | p95 (mm) | reprojection (px) | " + " | ".join(JOINTS) + " |",
             "|---|---|---|---|---|" + "---|" * len(JOINTS)]
    lines += [_distance_row(name, r, f"{r['summary']['mean_reprojection_px']:.1f} | ") for name, r in res["runs"].items()]
    lines += ["", "Per joint: median / p95 mm. Triangulated: frames with all twelve joints.", "",
              "## Joint angles vs OpenSim's reference: r (RMSE deg)", "",
              "| cameras | " + " | ".join(PAIRS) + " |", "|---|" + "---|" * len(PAIRS)]
    for name, r in res["runs"].items():
        lines.append(f"| {name} | " + " | ".join(f"{v['r']:.2f} ({v['rmse_deg']:.0f})" for v in r["angles"].values()) + " |")
    lines += ["", "## The same two cameras on Pose2Sim's own OpenPose keypoints", "",
              "`humar triangulate --cameras` on the reference's own 2D input (`pose/camXX_json`), against the "
              "reference TRC (all four cameras): the error two cameras cause with no detector difference.", "",
              "| cameras | triangulated | median (mm) | p95 (mm) | " + " | ".join(JOINTS) + " |",
              "|---|---|---|---|" + "---|" * len(JOINTS)]
    lines += [_distance_row(name, r) for name, r in res["openpose_subsets"].items()]
    (out / "pose_real_video.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
