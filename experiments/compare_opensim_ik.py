"""Our IK vs OpenSim's IK on real data: per comparable DoF correlation, RMSE, mean offset; plots.

    python experiments/compare_opensim_ik.py            # both datasets below
    python experiments/compare_opensim_ik.py --only opencap_walk

Datasets (read-only, ``../shared/data``):

* ``opencap_walk``: OpenCap's augmented markers ``walk.trc`` vs OpenCap's OpenSim result
  ``walk.mot`` (scaled LaiArnold model); subject 1.86 m, 83 kg (``sessionMetadata.yaml``); our
  model from height and mass (no static trial in the set) unless ``--walk-static A:B``.
* ``opencap_walk_auto``: the same, our model from ``--static auto`` (8 windows of the walk itself,
  the one with the lowest IK marker RMS kept; see :func:`humar_jax.ik.run.auto_calibrate`).
* ``pose2sim``: Pose2Sim demo ``*_LSTM.trc`` of the balancing trial vs Pose2Sim's OpenSim
  reference ``*_LSTM.mot``; our model calibrated on the static trial's ``*_LSTM.trc``.
* ``pose2sim_auto``: the same, our model from ``--static auto`` on the balancing trial.
* ``opencap_walk_exported``: the walk again, but the reference is OpenSim 4.6's own IK
  (:func:`humar_jax.body.osim.opensim_ik`, OpenCap's marker weights, as ours) on *our* model
  exported by :func:`humar_jax.body.osim.write_osim` (the one ``humar ik --osim-out`` writes): the
  same model on both sides, so every one of the 28 coordinates is compared (translations in mm), and
  the difference is the solvers'. Also reports each solution's weighted marker RMS (our FK, which
  equals OpenSim's on that model to 1e-15 m) and, on that model, OpenSim's markers when it plays our
  ``.mot`` against our FK.
* ``pose2sim_exported``: the same on the Pose2Sim balancing trial (our model calibrated on the
  static trial and rescaled, as ``pose2sim``).

Every model is then rescaled to the trial's median marker distances, as ``humar ik`` does
(:func:`humar_jax.body.scaling.rescale_to_trial`); ``--no-rescale`` turns that off.

Writes ``results/ik_vs_opensim_<walk|walk_auto|pose2sim|pose2sim_auto|walk_exported|pose2sim_exported>.json``
and ``.png``. Different models, so offsets are
expected: OpenSim's pelvis/femur/tibia frames are placed by its scaled generic model, ours by
ISB landmarks; the difference in segment-frame definitions shows up as a near-constant offset
per DoF, while the correlation tells whether the motion itself agrees.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from humar_jax.body.dofs import DOF_NAMES  # noqa: E402
from humar_jax.io.mot import read_mot  # noqa: E402
from humar_jax.paths import shared_data_dir  # noqa: E402

DATA = shared_data_dir()
P2S = DATA / "pose2sim_demo" / "S00_P00_SingleParticipant"

#: ours -> (OpenSim columns summed, sign). Shoulder coordinates are not comparable (OpenSim's
#: shoulder is plane-of-elevation / elevation / axial rotation, a different Euler sequence), nor is
#: pronation (the OpenSim forearm axis is the radius-ulna axis of a different elbow model).
COMPARABLE: dict[str, tuple[tuple[str, ...], float]] = {
    "pelvis_tilt": (("pelvis_tilt",), 1.0),
    "pelvis_list": (("pelvis_list",), 1.0),
    "pelvis_rotation": (("pelvis_rotation",), 1.0),
    "lumbar_flexion": (("lumbar_extension",), -1.0),  # OpenSim: extension positive (checked: C7 moves back)
    **{f"{a}_{s}": ((f"{b}_{s}",), 1.0) for s in "rl" for a, b in (
        ("hip_flexion", "hip_flexion"), ("hip_adduction", "hip_adduction"),
        ("hip_rotation", "hip_rotation"), ("knee_flexion", "knee_angle"),
        ("ankle_dorsiflexion", "ankle_angle"), ("elbow_flexion", "elbow_flex"))},
}
ACCEPT = {"hip_flexion": 0.95, "knee_flexion": 0.95, "ankle_dorsiflexion": 0.8}


def reference_angles_deg(mot_path: Path, times_s: np.ndarray) -> dict[str, np.ndarray]:
    """OpenSim angles mapped onto our DoF names, interpolated to ``times_s`` (NaN outside)."""
    columns, data, in_degrees = read_mot(mot_path)
    t_ref = data[:, columns.index("time")]
    scale = 1.0 if in_degrees else 180.0 / np.pi
    out = {}
    for ours, (cols, sign) in COMPARABLE.items():
        if ours == "lumbar_flexion" and "lumbar_extension" not in columns:
            # Pose2Sim's spine has six coupled lumbar levels (CoordinateCouplerConstraints); its
            # .mot writes the dependent ones unconverted (OpenSim converts only free rotational
            # coordinates to degrees), so their sum has no single unit: not compared.
            continue
        if not all(c in columns for c in cols):
            continue
        v = sign * scale * sum(data[:, columns.index(c)] for c in cols)
        out[ours] = np.interp(times_s, t_ref, v, left=np.nan, right=np.nan)
    return out


def stats(ours_deg: np.ndarray, ref_deg: np.ndarray) -> dict[str, float]:
    ok = np.isfinite(ours_deg) & np.isfinite(ref_deg)
    a, b = ours_deg[ok], ref_deg[ok]
    d = a - b
    r = float(np.corrcoef(a, b)[0, 1]) if a.std() > 1e-9 and b.std() > 1e-9 else float("nan")
    return {
        "r": r,
        "rmse_deg": float(np.sqrt(np.mean(d**2))),
        "mean_offset_deg": float(d.mean()),
        "rmse_after_offset_deg": float(d.std()),
        "range_ours_deg": float(np.ptp(a)),
        "range_opensim_deg": float(np.ptp(b)),
        "frames": int(ok.sum()),
    }


def our_angles_deg(run) -> dict[str, np.ndarray]:
    out = {n: np.degrees(run.root[:, 3 + i]) for i, n in enumerate(("pelvis_tilt", "pelvis_list", "pelvis_rotation"))}
    out.update({n: np.degrees(run.q_rad[:, i]) for i, n in enumerate(DOF_NAMES)})
    return out


def compare_run(run, mot_path: Path) -> dict[str, dict[str, float]]:
    ours = our_angles_deg(run)
    ref = reference_angles_deg(mot_path, run.time_s)
    # pelvis rotation is an unbounded heading: unwrap both onto the same branch before comparing
    if "pelvis_rotation" in ref:
        ours["pelvis_rotation"] = np.degrees(np.unwrap(np.radians(ours["pelvis_rotation"])))
        k = np.round(np.nanmean(ref["pelvis_rotation"] - ours["pelvis_rotation"]) / 360.0)
        ours["pelvis_rotation"] = ours["pelvis_rotation"] + 360.0 * k
    return {n: stats(ours[n], ref[n]) for n in ref}, ours, ref


def compare_exported(run, trc_path: Path) -> tuple[dict, dict, dict, dict]:
    """Our IK vs OpenSim's IK on our exported model (all 28 coordinates; translations in mm)."""
    import tempfile

    import jax
    import jax.numpy as jnp
    import opensim as osim

    from humar_jax.body.dofs import ROOT_NAMES
    from humar_jax.body.fk import forward_kinematics_batch
    from humar_jax.body.osim import opensim_ik, write_osim
    from humar_jax.conventions import C_WORLD_YUP
    from humar_jax.ik.run import map_markers
    from humar_jax.ik.solve import OPENCAP_MARKER_WEIGHTS, opencap_marker_weights
    from humar_jax.io.mot import write_mot
    from humar_jax.io.trc import read_trc_world

    osim.Logger.removeFileSink()  # OpenSim would write opensim.log where it loads the model (the shared data)
    osim.Logger.setLevelString("warn")
    names = ROOT_NAMES + DOF_NAMES
    x_ours = np.concatenate([run.root, run.q_rad], 1)
    with tempfile.TemporaryDirectory(prefix="humar-osim-") as tmp:
        cwd = Path.cwd()
        os.chdir(tmp)  # opensim.log
        try:
            osim_path = write_osim(Path(tmp) / "walk.osim", run.model)
            _, x_osim = opensim_ik(osim_path, trc_path, OPENCAP_MARKER_WEIGHTS, len(run.time_s))
            # OpenSim plays our .mot (its Storage + degree rule) on the exported model
            mot = write_mot(Path(tmp) / "walk.mot", run.time_s, run.root, run.q_rad, model_file=osim_path)
            model = osim.Model(str(osim_path))
            state = model.initSystem()
            sto = osim.Storage(str(mot))
            model.getSimbodyEngine().convertDegreesToRadians(sto)
            coords, ms = model.getCoordinateSet(), model.getMarkerSet()
            played = []
            for i in range(sto.getSize()):
                row = sto.getStateVector(i).getData()
                for k, n in enumerate(names):
                    coords.get(n).setValue(state, row.get(k), False)
                model.realizePosition(state)
                played.append([[ms.get(j).getLocationInGround(state).get(c) for c in range(3)] for j in range(ms.getSize())])
            marker_names = [ms.get(j).getName() for j in range(ms.getSize())]
        finally:
            os.chdir(cwd)
    trc, p, _ = read_trc_world(trc_path)
    targets, _ = map_markers(p, trc.names)
    w = opencap_marker_weights().astype(np.float64)
    with jax.enable_x64(True):
        m64 = run.model.astype(jnp.float64)

        def fk(x):
            return np.asarray(forward_kinematics_batch(m64, jnp.asarray(x[:, :6]), jnp.asarray(x[:, 6:])).markers_world_m)

        fk_ours, fk_osim = fk(x_ours), fk(x_osim)
    from humar_jax.body.model import MARKER_NAMES

    order = [marker_names.index(n) for n in MARKER_NAMES]
    played_world = np.asarray(played)[:, order] @ C_WORLD_YUP.T
    wrms = {k: np.sqrt(np.sum(w * np.sum((f - targets) ** 2, -1), -1) / w.sum()) * 1e3 for k, f in
            (("ours", fk_ours), ("opensim", fk_osim))}
    extra = {
        "played_mot_marker_error_m_max": float(np.max(np.linalg.norm(played_world - fk_ours, axis=-1))),
        "weighted_marker_rms_mm_median": {k: float(np.median(v)) for k, v in wrms.items()},
        "frames_where_ours_fits_no_worse": float(np.mean(wrms["ours"] <= wrms["opensim"] + 1e-9)),
    }
    scale = np.array([1e3] * 3 + [180.0 / np.pi] * 25)
    ours = {n: x_ours[:, k] * scale[k] for k, n in enumerate(names)}
    ref = {n: x_osim[:, k] * scale[k] for k, n in enumerate(names)}
    return {n: stats(ours[n], ref[n]) for n in names}, ours, ref, extra


def plot(name: str, ours: dict, ref: dict, table: dict, time_s: np.ndarray, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(table)
    cols = 4
    rows = int(np.ceil(len(names) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 2.4 * rows), sharex=True, squeeze=False)
    for ax, n in zip(axes.ravel(), names):
        ax.plot(time_s, ref[n], "k-", lw=1.2, label="OpenSim")
        ax.plot(time_s, ours[n], "C1-", lw=1.2, label="humar-jax")
        s = table[n]
        unit = " mm" if n.endswith(("_tx", "_ty", "_tz")) else "°"
        ax.set_title(f"{n}  r={s['r']:.3f}  off={s['mean_offset_deg']:+.1f}{unit}", fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in axes.ravel()[len(names):]:
        ax.axis("off")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(f"{name}: joint angles [deg] (pelvis translations [mm]), humar-jax IK vs OpenSim IK", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def datasets(walk_static: str | None):
    walk = DATA / "opencap_walk"
    yield "opencap_walk", dict(trc=walk / "walk.trc", mot=walk / "walk.mot", height=1.86, mass=83.0,
                                static=walk_static, static_trc=None)
    yield "opencap_walk_auto", dict(trc=walk / "walk.trc", mot=walk / "walk.mot", height=1.86, mass=83.0,
                                     static="auto", static_trc=None)
    trc = next(iter(sorted((P2S / "S00_P00_T01_BalancingTrial" / "pose-3d").glob("*_LSTM.trc"))), None)
    mot = next(iter(sorted((P2S / "S00_P00_OpenSim_reference").glob("*LSTM.mot"))), None)
    st = next(iter(sorted((P2S / "S00_P00_T00_StaticTrial" / "pose-3d").glob("*_LSTM.trc"))), None)
    yield "pose2sim", dict(trc=trc, mot=mot, height=1.72, mass=70.0, static=None, static_trc=st)
    yield "pose2sim_auto", dict(trc=trc, mot=mot, height=1.72, mass=70.0, static="auto", static_trc=None)
    yield "opencap_walk_exported", dict(trc=walk / "walk.trc", mot=walk / "walk.trc", height=1.86, mass=83.0,
                                         static=walk_static, static_trc=None, exported=True)
    yield "pose2sim_exported", dict(trc=trc, mot=trc, height=1.72, mass=70.0, static=None, static_trc=st,
                                     exported=True)


def run_dataset(spec: dict, rescale: bool = True):
    from humar_jax.io.trc import read_trc_world
    from humar_jax.ik.run import auto_calibrate, build_model, run_ik
    from humar_jax.validate import parse_frame_range

    trc, p, _ = read_trc_world(spec["trc"])
    model = None
    if spec["static"] == "auto":
        model, label = auto_calibrate(p, trc.names, trc.time_s, spec["height"], spec["mass"], rescale=rescale)
        spec["static"] = None
        spec["auto_label"] = label
    if spec["static_trc"] is not None:
        st, ps, _ = read_trc_world(spec["static_trc"])
        model = build_model(ps, st.names, spec["height"], spec["mass"], (0, st.num_frames))
    static = parse_frame_range(spec["static"], trc.num_frames) if spec["static"] else None
    return run_ik(p, trc.names, trc.time_s, height_m=spec["height"], mass_kg=spec["mass"],
                  static=static, model=model, rescale=rescale)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", choices=("opencap_walk", "opencap_walk_auto", "pose2sim", "pose2sim_auto",
                                        "opencap_walk_exported", "pose2sim_exported"), default=None)
    ap.add_argument("--walk-static", default=None, help="frame range A:B of walk.trc to calibrate on")
    ap.add_argument("--out-dir", default=str(REPO / "results"))
    ap.add_argument("--no-rescale", action="store_true", help="keep the calibrated segment lengths")
    args = ap.parse_args(argv)
    out_dir = Path(args.out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    failed = False
    for name, spec in datasets(args.walk_static):
        if args.only and name != args.only:
            continue
        if spec["trc"] is None or not Path(spec["trc"]).exists() or not Path(spec["mot"]).exists():
            print(f"{name}: data not found, skipped")
            continue
        run = run_dataset(spec, rescale=not args.no_rescale)
        if spec.get("exported"):
            table, ours, ref, extra = compare_exported(run, Path(spec["trc"]))
        else:
            (table, ours, ref), extra = compare_run(run, Path(spec["mot"])), {}
        rms_mm = run.residual_rms_m * 1e3
        print(f"\n{name}: {len(run.time_s)} frames, marker RMS median {np.nanmedian(rms_mm):.1f} mm")
        print(f"{'DoF':24s} {'r':>7s} {'RMSE':>7s} {'offset':>7s} {'sd(d)':>7s}  range ours/OpenSim [deg]")
        for n, s in table.items():
            gate = next((v for k, v in ACCEPT.items() if n.startswith(k)), None)
            flag = "" if gate is None else ("  ok" if s["r"] >= gate else f"  BELOW {gate}")
            failed |= gate is not None and not s["r"] >= gate
            print(f"{n:24s} {s['r']:7.3f} {s['rmse_deg']:7.2f} {s['mean_offset_deg']:+7.2f} "
                  f"{s['rmse_after_offset_deg']:7.2f}  {s['range_ours_deg']:6.1f}/{s['range_opensim_deg']:6.1f}{flag}")
        result = {
            "dataset": name,
            "trc": str(spec["trc"]), "opensim_mot": str(spec["mot"]),
            "calibration": ("static trial " + str(spec["static_trc"])) if spec["static_trc"]
            else (f"static frames {spec['static']}" if spec["static"]
                  else (f"--static auto: {spec['auto_label']}" if "auto_label" in spec
                        else f"height {spec['height']} m, mass {spec['mass']} kg")),
            "frames": len(run.time_s),
            "marker_rms_mm": {"median": float(np.nanmedian(rms_mm)), "mean": float(np.nanmean(rms_mm)),
                              "p95": float(np.nanpercentile(rms_mm, 95))},
            "converged_fraction": float(np.mean(run.converged)),
            "segment_scale_factors": run.scale_factors,
            "acceptance_r": ACCEPT,
            "dofs": table,
            **extra,
        }
        if spec.get("exported"):
            result["opensim_mot"] = "OpenSim 4.6 InverseKinematicsSolver on the exported model (same weights)"
            result["units"] = "pelvis_tx/ty/tz in mm, the rest in degrees"
        stem = out_dir / f"ik_vs_opensim_{name.replace('opencap_', '')}"  # walk, walk_auto, pose2sim, ...
        stem.with_suffix(".json").write_text(json.dumps(result, indent=2))
        plot(name, ours, ref, table, run.time_s, stem.with_suffix(".png"))
        print(f"wrote {stem}.json and .png")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
