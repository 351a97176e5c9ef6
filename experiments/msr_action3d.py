"""The recogniser on real Kinect skeletons: MSR Action3D (Li et al. 2010; the 557 clips of Wang et al.
2012), cross-subject (subjects 1, 3, 5, 7, 9 train; 2, 4, 6, 8, 10 test), with the test set rotated,
and online on continuous streams.

    python experiments/msr_action3d.py [--src ../shared/data/msr_action3d/real_world_coordinates] [--work out/msr]
                                       [--epochs 10] [--probe] [--skip-online]

Inputs (``humar_jax.recognition.data``): ``angles`` (the body model fitted to the 20 joints,
:mod:`humar_jax.ik.joints`: 20 joint angles + the pelvis orientation relative to the subject's
first 1.5 s), ``pose`` (the same angles posed on one standard body, 26 keypoints) and ``jcp`` (the
Kinect's 20 joints as recorded, camera frame: the Cartesian input).

1. **Clips** (the standard protocol, one label per clip): AcT-mu-SAR and AcT-mu (``humar train``'s
   trainer; every frame of a clip is its action; a clip's label is the arg-max of its frames' mean
   online probabilities), and as an independent reference a scikit-learn logistic
   regression on each clip's temporal-pyramid summary (means and low Fourier magnitudes over 1, 2 and 4
   segments, SD, range, 8 resampled frames).
2. **Rotations**: every test clip rotated about the vertical through its centroid (yaw) or about the
   camera's horizontal axis (a tilted camera), the models trained unrotated. The raw joints are used
   as they are; the angles are re-solved on the rotated joints with the clip's own calibrated body (a
   rigid motion changes no segment length or point placement), in one vmapped solve per clip.
3. **Online**: every subject's clips concatenated into streams (``humar dataset concat``: 10 clips a
   stream, 1-s background transitions that are linear blends, not recorded motion), AcT-mu-SAR trained
   per frame with the background class, frame accuracy, edit score, F1@{10,25,50} and the detection
   delay (frames from an action's start to its first correct online label).

Writes ``results/msr_action3d.{json,md}``, ``results/msr_action3d_rotation.png`` and
``results/msr_action3d_online.png``.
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
RESULTS = ROOT / "results"
INPUTS = ("angles", "pose", "jcp")
#: AcT-mu-SAR (per-frame labels, the project's default) and AcT-mu (class token, a label per window)
MODELS = ("sar", "act")
PUBLISHED = [  # skeleton-only cross-subject accuracies on MSR Action3D, as the papers report them
    ("Actionlet ensemble (Wang et al., CVPR 2012)", 0.882, "joint features + depth occupancy; all 20 actions"),
    ("Lie group (Vemulapalli et al., CVPR 2014)", 0.8948, "DTW + Fourier temporal pyramid + linear SVM; all 20 actions"),
    ("Hierarchical RNN (Du et al., CVPR 2015)", 0.9449, "AS1-AS3 subsets averaged (8 actions each), not the 20-way task"),
]


def _cli(*argv: str) -> None:
    subprocess.run([sys.executable, "-m", "humar_jax.cli", *argv], check=True)


def _ensure_dataset(src: Path, work: Path) -> Path:
    data = work / "msr557"
    if not (data / "manifest.json").is_file():
        _cli("dataset", "import", "--format", "msr-action3d", "--src", str(src), "--clips",
             str(src / "files_used_in_cvpr12_paper.txt"), "--out", str(data), "--no-progress")
    return data


def prepared_dataset(src: Path, work: Path):
    """The imported and derived 557-clip dataset under ``work`` (made once, then cached):
    ``(folder, derive summary, fit report)``."""
    from humar_jax.io.skeleton_streams import SkeletonDataset
    from humar_jax.pipeline.skeleton_derived import derive_skeletons

    work.mkdir(parents=True, exist_ok=True)
    RESULTS.mkdir(exist_ok=True)
    data = _ensure_dataset(src, work)
    summary, report = derive_skeletons(SkeletonDataset(data), progress=True)
    return data, summary, report


def write_report(res: dict, stem: str, md: str) -> None:
    """``results/<stem>.json`` (with the load after the run) and ``.md``."""
    res["load_after"] = load_info()
    (RESULTS / f"{stem}.json").write_text(json.dumps(res, indent=1))
    (RESULTS / f"{stem}.md").write_text(md)
    print(md)


# ------------------------------------------------------------------------------------------------
# the reference clip classifier (scikit-learn)
# ------------------------------------------------------------------------------------------------


def pyramid_segments(x: np.ndarray, counts) -> list[np.ndarray]:
    """The finite frames of ``x (T, F)`` split into ``n`` equal segments for every ``n`` of ``counts``
    (a temporal pyramid); a segment of one frame is replaced by the whole clip."""
    x = np.asarray(x, np.float64)
    x = x[np.isfinite(x).all(axis=1)]
    return [x[idx] if len(idx) > 1 else x for n in counts for idx in np.array_split(np.arange(len(x)), n)]


def low_fourier_magnitudes(seg: np.ndarray, keep: int, centred: bool) -> np.ndarray:
    """The magnitudes of the ``keep`` lowest Fourier coefficients of ``seg (L, F)`` divided by ``L``,
    zero-padded to ``keep``, flattened; ``centred``: of ``seg`` minus its mean, one-sided (``rfft``),
    else of ``seg`` itself, two-sided (``fft``)."""
    f = np.abs(np.fft.rfft(seg - seg.mean(0), axis=0) if centred else np.fft.fft(seg, axis=0))[:keep] / len(seg)
    return np.pad(f, ((0, keep - len(f)), (0, 0))).ravel()


def clip_summary(x: np.ndarray, levels=(1, 2, 4), fourier: int = 4, resampled: int = 8) -> np.ndarray:
    """A clip's frames ``(T, F)`` -> one vector: per segment of a 1/2/4 temporal pyramid the mean and
    the ``fourier`` lowest Fourier magnitudes, the SD and range, and ``resampled`` evenly resampled frames."""
    out = []
    for seg in pyramid_segments(x, levels):
        out += [seg.mean(0), low_fourier_magnitudes(seg, fourier, centred=True)]
    x = pyramid_segments(x, (1,))[0]
    t = np.linspace(0, len(x) - 1, resampled)
    out += [x.std(0), np.ptp(x, axis=0), np.stack([np.interp(t, np.arange(len(x)), c) for c in x.T], 1).ravel()]
    return np.concatenate(out)


def reference_classifier():
    from sklearn.linear_model import LogisticRegression
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    return make_pipeline(StandardScaler(), LogisticRegression(C=0.1, max_iter=5000))


# ------------------------------------------------------------------------------------------------
# features of (possibly rotated) clips
# ------------------------------------------------------------------------------------------------


def _rotation(kind: str, deg: float) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    # world Z up after the import; the Kinect looks along world +y, x is lateral
    return Rotation.from_euler("z" if kind == "yaw" else "x", deg, degrees=True).as_matrix()


def rotated_features(ds, keys, tests, group) -> dict:
    """``{(kind, deg): {input: [(name, features, labels)]}}`` for the test clips ``keys``."""
    from tqdm import tqdm

    from humar_jax.ik.joints import fit_joints, solve_joint_streams
    from humar_jax.pipeline.skeleton_derived import default_config, load_skeleton_derived
    from humar_jax.recognition.data import frame_features

    cfg, names = default_config(), ds.manifest["joint_names"]
    out = {t: {k: [] for k in INPUTS} for t in tests}
    Rs = [_rotation(kind, deg) for kind, deg in tests]
    for key in tqdm(keys, desc="rotated test clips", unit="clip"):
        tr, d0 = ds.trial(key), load_skeleton_derived(ds, key)
        joints = np.where(tr["valid"][..., None], tr["joints_m"], np.nan).astype(np.float64)
        c = np.nanmean(joints.reshape(-1, 3), axis=0)
        rot = np.stack([(joints - c) @ R.T + c for R in Rs])
        model = fit_joints(joints, names, tr["time_s"], cfg).model  # = the derived fit's calibration
        fits = solve_joint_streams(model, rot, names, cfg)
        y = group.classes_of(tr[group.label_key])
        for t, r, fit in zip(tests, rot, fits):
            d = dict(d0) if t[1] == 0 else dict(ik_q_rad=fit.q_rad, ik_root=fit.root)
            d["jcp_m"] = r
            for k in INPUTS:
                out[t][k].append((key, frame_features(tr, d, k, group), y))
    return out


# ------------------------------------------------------------------------------------------------
# evaluation
# ------------------------------------------------------------------------------------------------


def act_clip_accuracy(rec, trials) -> dict:
    """AcT: the arg-max of each clip's mean online probabilities; and the online frame accuracy."""
    from humar_jax.recognition.data import build_frames
    from humar_jax.recognition.train import online_probs

    m = rec.models[0]
    fr = build_frames(trials, rec.window).normalised(m.norm)
    probs = online_probs(m.params, m.config, fr)
    y = fr.y[fr.ends]
    pred = np.array([np.argmax(probs[fr.trial_of == i].mean(0)) for i in range(len(fr.names))])
    true = np.array([y[fr.trial_of == i][0] for i in range(len(fr.names))])
    keep = y >= 0
    return dict(clip_acc=float(np.mean(pred == true)), frame_acc=float(np.mean(np.argmax(probs[keep], -1) == y[keep])),
                clips=len(true), pred=pred.tolist(), true=true.tolist())


def _summaries(trials):
    return np.stack([clip_summary(x) for _, x, _ in trials]), np.array([int(y[0]) for _, _, y in trials])


def clip_protocol(data: Path, work: Path, args, res: dict) -> None:
    from humar_jax.io.skeleton_streams import SkeletonDataset
    from humar_jax.pipeline.recognition_data import load_splits, skeleton_split_keys
    from humar_jax.pipeline.recognize import train_checkpoint
    from humar_jax.recognition import checkpoint as CK
    from humar_jax.recognition.data import skeleton_spec
    from humar_jax.recognition.train import TrainConfig

    ds = SkeletonDataset(data)
    group = skeleton_spec(ds.manifest).groups[0]
    tcfg = TrainConfig(epochs=args.epochs, batch_size=128, learning_rate=1e-3, patience=0, seed=0, time_scale=0.25,
                       noise=0.2)
    recs, refs = {}, {}
    for kind in INPUTS:
        for variant in MODELS:
            ck = work / f"clips_{kind}_{variant}_w{args.window}_e{args.epochs}.msgpack"
            if not ck.is_file():
                train_checkpoint(data, ck, variant=variant, input_kind=kind, split="subject", window=args.window,
                                 config=tcfg, progress=True)
            recs[(kind, variant)] = CK.load(ck)
        tr = load_splits(data, kind, 1, "subject", splits=("train",), progress=False).frames[("action", "train")]
        trials = [(n, tr.x[tr.ends[tr.trial_of == i]], tr.y[tr.ends[tr.trial_of == i]]) for i, n in enumerate(tr.names)]
        refs[kind] = reference_classifier().fit(*_summaries(trials))
    keys = skeleton_split_keys(ds, "subject")["test"]
    tests = [("none", 0.0)] + [("yaw", float(d)) for d in args.yaws.split(",")] + \
            [("tilt", float(d)) for d in args.tilts.split(",")]
    t0 = time.perf_counter()
    feats = rotated_features(ds, keys, tests, group)
    res["rotation_fit_seconds"] = time.perf_counter() - t0
    rows = []
    for t in tests:
        row = dict(rotation=t[0], deg=t[1])
        for kind in INPUTS:
            X, y = _summaries(feats[t][kind])
            row[kind] = dict(reference=float(refs[kind].score(X, y)))
            for variant in MODELS:
                a = act_clip_accuracy(recs[(kind, variant)], feats[t][kind])
                row[kind][variant], row[kind][f"{variant}_frame"] = a["clip_acc"], a["frame_acc"]
                if t == ("none", 0.0):
                    res["clips"].setdefault(kind, dict(reference=row[kind]["reference"]))[variant] = dict(
                        a, training=recs[(kind, variant)].training)
        rows.append(row)
        print(f"{t[0]} {t[1]:5.1f}: " + "  ".join(f"{k} " + " ".join(f"{v} {row[k][v]:.3f}" for v in MODELS + ("reference",))
                                                for k in INPUTS), flush=True)
    res["rotations"] = rows
    res["class_names"] = list(group.class_names)


def online_protocol(data: Path, work: Path, args, res: dict) -> None:
    from humar_jax.pipeline.recognize import evaluate_checkpoint, train_checkpoint
    from humar_jax.recognition.train import TrainConfig

    streams = work / "streams"
    if not (streams / "manifest.json").is_file():
        _cli("dataset", "concat", "--data", str(data), "--out", str(streams), "--clips-per-stream", "10",
             "--gap", "1.0", "--seed", "0")
    t0 = time.perf_counter()
    _cli("dataset", "derive", "--data", str(streams))
    res["online_fit_seconds"] = time.perf_counter() - t0
    tcfg = TrainConfig(epochs=args.epochs, batch_size=128, learning_rate=1e-3, patience=0, seed=0, time_scale=0.25,
                       noise=0.2)
    for kind in INPUTS:
        ck = work / f"online_{kind}_w{args.window}_e{args.epochs}.msgpack"
        if not ck.is_file():
            train_checkpoint(streams, ck, variant="sar", input_kind=kind, split="subject", window=args.window,
                             config=tcfg, progress=True)
        ev = evaluate_checkpoint(streams, ck, split="subject", progress=False, latency=False)
        g = ev["groups"]["action"]
        res["online"][kind] = dict(acc=ev["acc"], macro_f1=ev["macro_f1"], segments=g["segments"],
                                   detection=g["detection"], frames=g["frames"])
        print(f"online {kind}: acc {ev['acc']:.3f} edit {g['segments']['edit']:.1f} F1@10/25/50 "
              f"{g['segments']['f1@10']:.1f}/{g['segments']['f1@25']:.1f}/{g['segments']['f1@50']:.1f} detection "
              f"median {g['detection']['median_s']:.2f} s, missed {g['detection']['missed']:.2f}", flush=True)
    res["online_streams"] = str(streams)
    plot_online(streams, work / f"online_angles_w{args.window}_e{args.epochs}.msgpack", RESULTS / "msr_action3d_online.png")


# ------------------------------------------------------------------------------------------------
# report
# ------------------------------------------------------------------------------------------------


def markdown(res: dict) -> str:
    rep = res["fit_report"]
    lines = ["# MSR Action3D (experiments/msr_action3d.py)", "",
             f"Machine: {res['machine'].get('cpu')}, {res['machine'].get('cores_usable')} cores; 557 clips (Wang et al. "
             "2012's list), cross-subject: subjects 1, 3, 5, 7, 9 train, 2, 4, 6, 8, 10 test.", "",
             f"Joint fit: {rep['trials']} clips, residual median {rep['median_mm']:.1f} mm, p95 {rep['p95_mm']:.1f} mm; "
             f"not observable: {', '.join(rep['unobservable']) or 'none'}.", "",
             *([f"Diagnostics: fitted shoulder rotation steps > 20 deg between frames in "
                f"{res['diagnostics']['share_of_steps_over_20deg']['shoulder_rotation_r']:.0%} of frames (right), "
                f"{res['diagnostics']['share_of_steps_over_20deg']['shoulder_rotation_l']:.0%} (left); reference "
                f"classifier on the raw joints without the hands: {res['diagnostics']['reference_jcp_without_hands']:.3f}; "
                f"on the fit's angles re-encoded as the relative rotations of all 66 segment pairs (Lie-group style): "
                f"{res['diagnostics'].get('reference_angles_as_relative_rotations', float('nan')):.3f}.",
                ""] if "diagnostics" in res else []),
             "## Clips (one label per clip)", "",
             "| input | AcT-mu-SAR clip acc (online frame acc) | AcT-mu clip acc (online frame acc) | reference "
             "(logistic regression on clip summaries) |", "|---|---|---|---|"]
    for k, v in res["clips"].items():
        lines.append(f"| {k} | " + " | ".join(f"{v[m]['clip_acc']:.3f} ({v[m]['frame_acc']:.3f})" for m in MODELS)
                     + f" | {v['reference']:.3f} |")
    lines += ["", "Published (skeleton only, cross-subject):", ""]
    lines += [f"- {n}: {a:.3f} ({note})" for n, a, note in res["published"]]
    lines += ["", "## Rotated test set (trained unrotated): clip accuracy, AcT-mu-SAR / AcT-mu / reference", "",
              "| rotation | " + " | ".join(INPUTS) + " |", "|---|" + "---|" * len(INPUTS)]
    for r in res["rotations"]:
        name = "none" if r["rotation"] == "none" else f"{r['rotation']} {r['deg']:.0f} deg"
        lines.append(f"| {name} | " + " | ".join(" / ".join(f"{r[k][m]:.3f}" for m in MODELS + ("reference",))
                                              for k in INPUTS) + " |")
    if res.get("online"):
        lines += ["", "## Online (streams of 10 clips, 1-s background blends)", "",
                  "| input | frame acc | macro F1 | edit | F1@10 | F1@25 | F1@50 | detection median (s) | p90 (s) | missed |",
                  "|---|---|---|---|---|---|---|---|---|---|"]
        for k, v in res["online"].items():
            s, d = v["segments"], v["detection"]
            lines.append(f"| {k} | {v['acc']:.3f} | {v['macro_f1']:.3f} | {s['edit']:.1f} | {s['f1@10']:.1f} | "
                         f"{s['f1@25']:.1f} | {s['f1@50']:.1f} | {d['median_s']:.2f} | {d['p90_s']:.2f} | {d['missed']:.2f} |")
    return "\n".join(lines) + "\n"


def plot_rotation(res: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(14, 3.9), sharey=True, constrained_layout=True)
    colours = dict(angles="C0", pose="C2", jcp="C3")
    for ax, who, title in ((axes[0], "sar", "AcT-mu-SAR (per-frame labels)"),
                           (axes[1], "act", "AcT-mu (a label per window)"),
                           (axes[2], "reference", "reference: logistic regression on clip summaries")):
        for k in INPUTS:
            for kind, style in (("yaw", "o-"), ("tilt", "s--")):
                pts = sorted((r["deg"], r[k][who]) for r in res["rotations"] if r["rotation"] in ("none", kind))
                ax.plot(*zip(*pts), style, color=colours[k], label=f"{k}, {'yaw' if kind == 'yaw' else 'camera tilt'}")
        ax.set_xlabel("rotation of the test skeletons (deg)")
        ax.set_title(title, fontsize=10)
        ax.set_xlim(0, 180)
        ax.set_ylim(0, 1)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("cross-subject clip accuracy")
    axes[2].legend(fontsize=8, loc="lower left")
    fig.suptitle("MSR Action3D, trained unrotated: joint angles hold, camera-frame joints do not")
    fig.savefig(path, dpi=130)
    plt.close(fig)


def plot_online(streams: Path, ckpt: Path, path: Path) -> None:
    """True versus online labels of the test stream of median frame accuracy, angles input."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from humar_jax.pipeline.recognition_data import load_splits
    from humar_jax.recognition import checkpoint as CK
    from humar_jax.recognition.train import online_probs

    rec = CK.load(ckpt)
    m = rec.models[0]
    fr = load_splits(streams, rec.input_kind, rec.window, "subject", splits=("test",), progress=False).frames[("action", "test")]
    fr = fr.normalised(m.norm)
    probs = online_probs(m.params, m.config, fr)
    acc = [np.mean(np.argmax(probs[fr.trial_of == i], -1) == fr.y[fr.ends][fr.trial_of == i]) for i in range(len(fr.names))]
    pick = int(np.argsort(acc)[len(acc) // 2])  # the median stream, not the best
    sel = fr.trial_of == pick
    y, p = fr.y[fr.ends][sel], np.argmax(probs[sel], -1)
    t = np.arange(len(y)) / rec.rate_hz
    names = rec.spec.groups[0].class_names
    fig, ax = plt.subplots(figsize=(11, 3.6), constrained_layout=True)
    ax.step(t, y, where="post", lw=2.5, color="0.6", label="true")
    ax.step(t, p, where="post", lw=1.0, color="C0", label="online (angles)")
    used = sorted(set(y.tolist()) | set(p.tolist()))
    ax.set_yticks(used, [names[i] for i in used], fontsize=7)
    ax.set_xlabel("time (s)")
    ax.set_title(f"MSR Action3D online, test stream {fr.names[pick]} (the median of {len(acc)} test streams): frame "
                 f"accuracy {np.mean(p == y):.2f}", fontsize=10)
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)
    fig.savefig(path, dpi=130)
    plt.close(fig)


def diagnostics(data: Path) -> dict:
    """Why the angles carry less than the raw joints: frame-to-frame steps of the fitted angles, the
    reference classifier on the raw joints without the Kinect's hands (which the fit leaves unused),
    and on the same fitted angles encoded as relative segment rotations instead of coordinates."""
    from humar_jax.body.dofs import DOF_NAMES
    from humar_jax.io.skeleton_streams import SkeletonDataset
    from humar_jax.pipeline.recognition_data import load_splits, skeleton_split_keys
    from humar_jax.pipeline.skeleton_derived import load_skeleton_derived

    ds = SkeletonDataset(data)
    steps = np.degrees(np.concatenate([np.abs(np.diff(load_skeleton_derived(ds, k)["ik_q_rad"], axis=0)) for k in ds.keys]))
    share = {n: float(np.nanmean(steps[:, i] > 20)) for i, n in enumerate(DOF_NAMES)}
    names = ds.manifest["joint_names"]
    keep = [i for i, n in enumerate(names) if n not in ("LHand", "RHand")]
    d = load_splits(data, "jcp", 1, "subject", splits=("train", "test"), progress=False)
    X = {}
    for s in ("train", "test"):
        fr = d.frames[("action", s)]
        X[s] = _summaries([(n, fr.x[fr.ends[fr.trial_of == i]].reshape(-1, len(names), 3)[:, keep].reshape(
            int((fr.trial_of == i).sum()), -1), fr.y[fr.ends[fr.trial_of == i]]) for i, n in enumerate(fr.names)])
    no_hands = float(reference_classifier().fit(*X["train"]).score(*X["test"]))
    keys = skeleton_split_keys(ds, "subject")
    R = {s: _summaries([(k, relative_rotations(load_skeleton_derived(ds, k)["ik_q_rad"]), ds.trial(k)["labels_action"])
                        for k in keys[s]]) for s in ("train", "test")}
    pairs = float(reference_classifier().fit(*R["train"]).score(*R["test"]))
    print(f"diagnostics: steps > 20 deg: shoulder rotation r {share['shoulder_rotation_r']:.3f}; reference on "
          f"joints without hands {no_hands:.3f}; on the fit's angles as relative segment rotations {pairs:.3f}", flush=True)
    return dict(share_of_steps_over_20deg=share, reference_jcp_without_hands=no_hands,
                reference_angles_as_relative_rotations=pairs)


def relative_rotations(q_rad: np.ndarray) -> np.ndarray:
    """The fitted angles re-encoded, Lie-group style: for every pair of the model's 12 segments the
    rotation of one in the other's frame (forward kinematics of the angles alone, pelvis fixed),
    as its first two columns: ``(T, 22) -> (T, 66 * 6)``; frames with NaN angles dropped."""
    return relative_geometry(q_rad)["rotations"]


def relative_geometry(q_rad: np.ndarray) -> dict:
    """Forward kinematics of the angles alone (the default body, pelvis fixed; frames with NaN
    angles dropped) and, for the 66 pairs ``i < j`` of its 12 segments: ``rotations`` ``(T, 396)``
    (the first two columns of ``R_i^T R_j``), ``directions`` ``(T, 198)`` (segment ``j``'s long
    axis Y in ``i``'s frame) and ``translations`` ``(T, 396)`` (each origin in the other's frame,
    both ways: the SE(3) part)."""
    import jax.numpy as jnp

    from humar_jax.body import fk
    from humar_jax.body.model import default_model

    q = np.asarray(q_rad, np.float32)
    q = q[np.isfinite(q).all(axis=1)]
    root = np.broadcast_to(np.asarray(fk.neutral_root(0.0)), (len(q), 6))
    f = fk.forward_kinematics_batch(default_model(), jnp.asarray(root), jnp.asarray(q))
    Rw, p = np.asarray(f.R_world_segment), np.asarray(f.p_world_segment_m)
    i, j = np.triu_indices(Rw.shape[1], 1)
    rel = np.einsum("tnba,tnbc->tnac", Rw[:, i], Rw[:, j])
    t_ij = np.einsum("tnba,tnb->tna", Rw[:, i], p[:, j] - p[:, i])
    t_ji = np.einsum("tnba,tnb->tna", Rw[:, j], p[:, i] - p[:, j])
    T = len(q)
    return dict(rotations=rel[..., :2].reshape(T, -1), directions=rel[..., 1].reshape(T, -1),
                translations=np.concatenate([t_ij, t_ji], axis=2).reshape(T, -1))


def probe(data: Path) -> dict:
    """Only the reference classifier, per input: a few minutes (the joint fit is cached)."""
    from humar_jax.pipeline.recognition_data import load_splits

    out = {}
    for kind in INPUTS:
        d = load_splits(data, kind, 1, "subject", splits=("train", "test"), progress=False)
        X = {}
        for s in ("train", "test"):
            fr = d.frames[("action", s)]
            X[s] = _summaries([(n, fr.x[fr.ends[fr.trial_of == i]], fr.y[fr.ends[fr.trial_of == i]])
                               for i, n in enumerate(fr.names)])
        out[kind] = float(reference_classifier().fit(*X["train"]).score(*X["test"]))
        print(f"{kind}: reference clip accuracy {out[kind]:.3f}", flush=True)
    return out


def main() -> None:
    shared = Path(os.environ.get("HUMAR_SHARED_DATA", ROOT.parent / "shared" / "data"))
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--src", default=str(shared / "msr_action3d" / "real_world_coordinates"))
    ap.add_argument("--work", default=str(ROOT / "out" / "msr"))
    ap.add_argument("--epochs", type=int, default=10)
    ap.add_argument("--window", type=int, default=20, help="frames (default 20: 1.33 s at 15 fps)")
    ap.add_argument("--yaws", default="30,60,90,120,150,180")
    ap.add_argument("--tilts", default="15,30")
    ap.add_argument("--probe", action="store_true", help="only the reference classifier per input")
    ap.add_argument("--skip-online", action="store_true")
    args = ap.parse_args()
    work = Path(args.work)
    t0 = time.perf_counter()
    data, summary, report = prepared_dataset(Path(args.src), work)
    res = dict(machine=machine_info("MSR Action3D"), load=load_info(), data=str(data), fit_report=report,
               fit_seconds=time.perf_counter() - t0, failed=summary.failed, published=PUBLISHED, clips={}, online={})
    if args.probe:
        res["reference"] = probe(data)
        (RESULTS / "msr_action3d_probe.json").write_text(json.dumps(res, indent=1))
        return
    res["diagnostics"] = diagnostics(data)
    clip_protocol(data, work, args, res)
    if not args.skip_online:
        online_protocol(data, work, args, res)
    res["seconds"] = time.perf_counter() - t0
    write_report(res, "msr_action3d", markdown(res))
    plot_rotation(res, RESULTS / "msr_action3d_rotation.png")


if __name__ == "__main__":
    main()
