"""How far whole-clip classifiers take the body fit's joint angles on MSR Action3D, and how far the
raw Kinect joints: the search behind issue 10's 0.85 bar (``experiments/msr_action3d.py`` has the
recogniser itself, the rotations and the online streams).

    python experiments/msr_classifiers.py [--src ../shared/data/msr_action3d/real_world_coordinates] [--work out/msr]

Every clip of the 557 (Wang et al. 2012's list) is one example; the 20-way cross-subject split
(subjects 1, 3, 5, 7, 9 train). Representations, the first six computed from the fitted angles
alone (``humar dataset derive``, cached in the work folder; forward kinematics of the angles on the
default body, ``msr_action3d.relative_geometry``):

- ``angles``: the recogniser's input (20 DoF + the pelvis orientation relative to the first 1.5 s);
- ``relative rotations``: the rotation of every pair of the model's 12 segments in each other's
  frame (66 pairs, first two columns: Lie-group style);
- ``relative rotations + velocity``: and their frame-to-frame change;
- ``segment directions``: each segment's long axis in every other segment's frame (no twist);
- ``relative poses (SE(3))``: the directions and each segment origin in every other's frame (the
  rotations and translations of Vemulapalli et al. 2014, on the standard body);
- ``pose``: the angles posed on one standard body (26 keypoints);
- ``joints the fit uses, hip-centred``: the Kinect joints the body fit targets (all but ``Spine`` and
  the hands) minus the hip joint: the information the fit is given, without the viewpoint;
- ``joints, hip-centred`` and ``joints``: the Kinect's 20 joints minus the hip joint, and as recorded.

Temporal encodings: the clip summary of ``msr_action3d.clip_summary`` and a Fourier temporal pyramid
(Vemulapalli et al.: 3 levels, each segment's 4 lowest Fourier magnitudes). Classifiers
(scikit-learn, standardised features): logistic regression C 0.01 / 0.1, linear SVM C 0.001. For each
representation the configuration is chosen by **leave-one-subject-out cross-validation on the five
training subjects**; its test accuracy is the result. The best test accuracy over the whole grid is
printed too, as an upper bound that *was* tuned on the test set. Also, with no search:
1-nearest-neighbour under dynamic time warping (PCA to 40 dimensions; the DTW in JAX);
Vemulapalli et al.'s temporal modelling (per-action nominal curves by DTW averaging, every clip
warped onto each, the pyramid, one-vs-all linear SVMs, C 0.001); and Li et al. 2010's original
protocol (the three 8-action subsets AS1-AS3, accuracy averaged) with the fixed reference
classifier of ``msr_action3d.py``.

Writes ``results/msr_classifiers.{json,md}`` and ``results/msr_classifiers.png``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _bench import load_info, machine_info  # noqa: E402
from msr_action3d import (clip_summary, low_fourier_magnitudes, prepared_dataset,  # noqa: E402
                          pyramid_segments, reference_classifier, relative_geometry, write_report)

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "results"
FROM_ANGLES = ("angles", "relative rotations", "relative rotations + velocity", "segment directions",
               "relative poses (SE(3))", "pose")
REPRESENTATIONS = FROM_ANGLES + ("joints the fit uses, hip-centred", "joints, hip-centred", "joints")
#: Li et al. 2010's action subsets (action numbers 1-20)
SUBSETS = {"AS1": (2, 3, 5, 6, 10, 13, 18, 20), "AS2": (1, 4, 7, 8, 9, 11, 12, 14),
           "AS3": (6, 14, 15, 16, 17, 18, 19, 20)}
BAR = 0.85


def fourier_pyramid(x: np.ndarray, levels: int = 3, keep: int = 4) -> np.ndarray:
    """``(T, F)`` -> the magnitudes of the ``keep`` lowest Fourier coefficients of every segment of a
    ``levels``-level temporal pyramid (1, 2, 4, ... equal segments), divided by the segment length."""
    segs = pyramid_segments(x, [2 ** level for level in range(levels)])
    return np.concatenate([low_fourier_magnitudes(seg, keep, centred=False) for seg in segs])


ENCODINGS = {"summary": clip_summary, "Fourier pyramid": fourier_pyramid}


def classifiers() -> dict:
    from sklearn.linear_model import LogisticRegression
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler
    from sklearn.svm import LinearSVC

    out = {f"logistic C {c}": (lambda c=c: make_pipeline(StandardScaler(), LogisticRegression(C=c, max_iter=3000)))
           for c in (0.01, 0.1)}
    out["linear SVM C 0.001"] = lambda: make_pipeline(StandardScaler(), LinearSVC(C=0.001, max_iter=20000))
    return out


def load_clips(data: Path) -> dict:
    """``{clip: dict(split, action, subject, rep -> (T, F) frames)}`` from the derived dataset."""
    from tqdm import tqdm

    from humar_jax.ik.joints import map_joints
    from humar_jax.io.skeleton_streams import SkeletonDataset
    from humar_jax.pipeline.recognition_data import skeleton_split_keys
    from humar_jax.pipeline.skeleton_derived import load_skeleton_derived
    from humar_jax.recognition.data import frame_features, skeleton_spec

    ds = SkeletonDataset(data)
    group = skeleton_spec(ds.manifest).groups[0]
    names = ds.manifest["joint_names"]
    hip = names.index("Hip")
    unused = map_joints(np.zeros((len(names), 3)), names)[2]  # the joints the body fit leaves out
    used = [i for i, n in enumerate(names) if n not in unused]
    split = {k: s for s, ks in skeleton_split_keys(ds, "subject").items() for k in ks}
    clips = {}
    for key in tqdm(sorted(split), desc="clips", unit="clip"):
        tr, d = ds.trial(key), load_skeleton_derived(ds, key)
        joints = np.where(tr["valid"][..., None], tr["joints_m"], np.nan)
        g = relative_geometry(d["ik_q_rad"])
        rr = g["rotations"]
        vel = np.vstack([np.zeros((1, rr.shape[1])), np.diff(rr, axis=0)]) * float(ds.manifest.get("fps", 15))
        clips[key] = {
            # the action number (1-20) from MSR's clip name aAA_sSS_eEE, for Li et al.'s subsets
            "split": split[key], "action": int(key[1:3]), "subject": int(tr["subject"]),
            "angles": frame_features(tr, dict(d), "angles", group),
            "relative rotations": rr,
            "relative rotations + velocity": np.hstack([rr, vel]),
            "segment directions": g["directions"],
            "relative poses (SE(3))": np.hstack([g["directions"], g["translations"]]),
            "pose": frame_features(tr, dict(d), "pose", group),
            "joints the fit uses, hip-centred": (joints - joints[:, hip:hip + 1])[:, used].reshape(len(joints), -1),
            "joints, hip-centred": (joints - joints[:, hip:hip + 1]).reshape(len(joints), -1),
            "joints": joints.reshape(len(joints), -1),
        }
    return clips


def _split(clips: dict):
    tr = [k for k, c in clips.items() if c["split"] == "train"]
    te = [k for k, c in clips.items() if c["split"] == "test"]
    return tr, te, np.array([clips[k]["action"] for k in tr]), np.array([clips[k]["action"] for k in te])


def grid_search(clips: dict) -> list[dict]:
    """Every representation x encoding x classifier: leave-one-subject-out CV accuracy on the training
    subjects and the test accuracy."""
    from sklearn.model_selection import LeaveOneGroupOut, cross_val_score
    from tqdm import tqdm

    tr, te, y_tr, y_te = _split(clips)
    groups = np.array([clips[k]["subject"] for k in tr])
    rows, clfs = [], classifiers()
    todo = [(r, e) for r in REPRESENTATIONS for e in ENCODINGS]
    for rep, enc in tqdm(todo, desc="representation x encoding", unit="pair"):
        X_tr = np.stack([ENCODINGS[enc](clips[k][rep]) for k in tr])
        X_te = np.stack([ENCODINGS[enc](clips[k][rep]) for k in te])
        for name, make in clfs.items():
            cv = cross_val_score(make(), X_tr, y_tr, groups=groups, cv=LeaveOneGroupOut(), n_jobs=2)
            rows.append(dict(representation=rep, encoding=enc, classifier=name, features=int(X_tr.shape[1]),
                             cv=float(cv.mean()), cv_per_subject=cv.tolist(),
                             test=float(make().fit(X_tr, y_tr).score(X_te, y_te))))
    return rows


def _accumulated_cost():
    """A jitted ``(a (T, F), B (N, T, F)) -> (T, N, T+1)``: the rows 1..T of the DTW accumulated
    cost of ``a`` against every ``B[n]`` (Euclidean frame cost; row 0 is ``[0, inf, ...]``).
    Any prefix pair's DTW cost is read off it, so zero-padded sequences of one length serve all."""
    import jax
    import jax.numpy as jnp

    @jax.jit
    def acc(a, B):
        sq = (a * a).sum(-1)[None, :, None] + (B * B).sum(-1)[:, None, :] - 2 * jnp.einsum("tf,nsf->nts", a, B)
        cost = jnp.sqrt(jnp.maximum(sq, 0.0))  # (N, T, T)
        inf = jnp.full(B.shape[0], jnp.inf)

        def row(prev, c):  # prev (N, T+1): the previous row
            def col(left, x):
                v = x[0] + jnp.minimum(jnp.minimum(x[1], x[2]), left)
                return v, v

            _, vals = jax.lax.scan(col, inf, (c.T, prev[:, 1:].T, prev[:, :-1].T))
            new = jnp.concatenate([inf[:, None], vals.T], axis=1)
            return new, new

        init = jnp.concatenate([jnp.zeros((B.shape[0], 1)), jnp.full((B.shape[0], a.shape[0]), jnp.inf)], axis=1)
        return jax.lax.scan(row, init, jnp.swapaxes(cost, 0, 1))[1]

    return acc


def _standardised(clips: dict, rep: str, train: list, dims: int | None = None) -> dict:
    """Each clip's finite frames of ``rep``, standardised on the training frames (and projected on
    their first ``dims`` principal axes)."""
    X = {k: (lambda v: v[np.isfinite(v).all(axis=1)])(np.asarray(c[rep], np.float64)) for k, c in clips.items()}
    frames = np.vstack([X[k] for k in train])
    mu, sd = frames.mean(0), frames.std(0) + 1e-6
    X = {k: (v - mu) / sd for k, v in X.items()}
    if not dims:
        return X
    P = np.linalg.svd((frames - mu) / sd, full_matrices=False)[2][:dims].T
    return {k: v @ P for k, v in X.items()}


def _padded(seqs: list, T: int):
    import jax.numpy as jnp

    return jnp.asarray(np.stack([np.pad(v, ((0, T - len(v)), (0, 0))) for v in seqs]).astype(np.float32))


def dtw_1nn(clips: dict, dims: int = 40) -> dict:
    """1-nearest-neighbour under dynamic time warping (path cost / (n + m)), features standardised
    and projected on the training frames' first ``dims`` principal axes."""
    acc = _accumulated_cost()
    tr, te, y_tr, y_te = _split(clips)
    out = {}
    for rep in REPRESENTATIONS:
        X = _standardised(clips, rep, tr, dims)
        T = max(len(v) for v in X.values())
        B, nb = _padded([X[k] for k in tr], T), np.array([len(X[k]) for k in tr])
        D = np.stack([np.asarray(acc(_padded([X[k]], T)[0], B))[len(X[k]) - 1, np.arange(len(tr)), nb] / (len(X[k]) + nb)
                      for k in te])
        out[rep] = float(np.mean(y_tr[np.argmin(D, axis=1)] == y_te))
    return out


def warp_onto(acc, ref: np.ndarray, seqs: list, T: int) -> np.ndarray:
    """Every sequence ``(n_k, F)`` warped onto ``ref (L, F)`` along its DTW path (the frames matched
    to a reference frame averaged): ``(K, L, F)``."""
    L = len(ref)
    R = np.asarray(acc(_padded([ref], T)[0], _padded(seqs, T)))
    out = np.zeros((len(seqs), L, ref.shape[1]))
    for k, s in enumerate(seqs):
        D = np.vstack([np.r_[0.0, np.full(T, np.inf)], R[:, k, :]])
        i, j, cnt = L, len(s), np.zeros(L)
        while i > 0 and j > 0:  # backtrack the optimal path
            out[k, i - 1] += s[j - 1]
            cnt[i - 1] += 1
            step = int(np.argmin([D[i - 1, j - 1], D[i - 1, j], D[i, j - 1]]))
            i, j = (i - 1, j - 1) if step == 0 else (i - 1, j) if step == 1 else (i, j - 1)
        out[k] /= np.maximum(cnt, 1)[:, None]
    return out


def nominal_curves_svm(clips: dict, iterations: int = 3, C: float = 0.001) -> dict:
    """Vemulapalli et al. 2014's temporal modelling: per action a nominal curve (the training
    clips of the median length's clip warped onto it and averaged, ``iterations`` times), every
    clip warped onto every action's curve, the Fourier pyramid of each warp, one linear SVM per
    action (one-vs-all, ``C`` fixed) on its own warps; the prediction is the arg-max of the 20
    decision values."""
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler
    from sklearn.svm import LinearSVC

    acc = _accumulated_cost()
    tr, te, y_tr, y_te = _split(clips)
    actions, out = sorted(set(y_tr.tolist())), {}
    for rep in REPRESENTATIONS:
        X = _standardised(clips, rep, tr)
        T = max(len(v) for v in X.values())
        scores = []
        for a in actions:
            mine = [X[k] for k, y in zip(tr, y_tr) if y == a]
            ref = mine[int(np.argsort([len(m) for m in mine])[len(mine) // 2])]
            for _ in range(iterations):
                ref = warp_onto(acc, ref, mine, T).mean(0)
            F = {k: fourier_pyramid(w) for k, w in zip(tr + te, warp_onto(acc, ref, [X[k] for k in tr + te], T))}
            svm = make_pipeline(StandardScaler(), LinearSVC(C=C, max_iter=20000))
            svm.fit(np.stack([F[k] for k in tr]), (y_tr == a).astype(int))
            scores.append(svm.decision_function(np.stack([F[k] for k in te])))
        out[rep] = float(np.mean(np.asarray(actions)[np.argmax(np.stack(scores, 1), 1)] == y_te))
    return out


def subsets_protocol(clips: dict) -> dict:
    """Li et al. 2010: AS1-AS3 (8 actions each), cross-subject, the fixed reference classifier."""
    out = {}
    for rep in REPRESENTATIONS:
        S = {k: clip_summary(c[rep]) for k, c in clips.items()}
        accs = {}
        for name, acts in SUBSETS.items():
            tr = [k for k, c in clips.items() if c["split"] == "train" and c["action"] in acts]
            te = [k for k, c in clips.items() if c["split"] == "test" and c["action"] in acts]
            m = reference_classifier().fit(np.stack([S[k] for k in tr]), [clips[k]["action"] for k in tr])
            accs[name] = float(m.score(np.stack([S[k] for k in te]), [clips[k]["action"] for k in te]))
        out[rep] = dict(accs, mean=float(np.mean(list(accs.values()))))
    return out


def picks(rows: list[dict]) -> dict:
    """Per representation: the configuration of best CV accuracy, and the best test accuracy of the grid."""
    out = {}
    for rep in REPRESENTATIONS:
        mine = [r for r in rows if r["representation"] == rep]
        best = max(mine, key=lambda r: (r["cv"], -r["features"]))
        out[rep] = dict(pick=best, best_test=max(r["test"] for r in mine))
    return out


def markdown(res: dict) -> str:
    lines = ["# MSR Action3D: whole-clip classifiers on the fitted angles and on the raw joints "
             "(experiments/msr_classifiers.py)", "",
             f"Machine: {res['machine'].get('cpu')}, {res['machine'].get('cores_usable')} cores; {res['clips']} clips, "
             f"20 actions, cross-subject (subjects 1, 3, 5, 7, 9 train); {res['seconds']:.0f} s.", "",
             "## 20 actions: the configuration chosen by leave-one-subject-out CV on the training subjects", "",
             "| representation | from the angles alone | chosen (encoding, classifier) | CV | **test** | best test of the grid "
             "(tuned on the test set) | 1-NN DTW | nominal curves + SVM | AS1 / AS2 / AS3 (mean) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for rep, p in res["picks"].items():
        b, s = p["pick"], res["subsets"][rep]
        lines.append(f"| {rep} | {'yes' if rep in FROM_ANGLES else 'no'} | {b['encoding']}, {b['classifier']} | "
                     f"{b['cv']:.3f} | **{b['test']:.3f}** | {p['best_test']:.3f} | {res['dtw_1nn'][rep]:.3f} | "
                     f"{res['nominal_curves'][rep]:.3f} | "
                     f"{s['AS1']:.3f} / {s['AS2']:.3f} / {s['AS3']:.3f} ({s['mean']:.3f}) |")
    lines += ["", f"Issue 10's bar: {BAR} with joint angles on the 20 actions. AS1-AS3: Li et al. 2010's subsets, "
              "the reference classifier of msr_action3d.py (summary + logistic regression C 0.1), no search.", "",
              "## The whole grid (20 actions)", "", "| representation | encoding | classifier | features | CV | test |",
              "|---|---|---|---|---|---|"]
    lines += [f"| {r['representation']} | {r['encoding']} | {r['classifier']} | {r['features']} | {r['cv']:.3f} | "
              f"{r['test']:.3f} |" for r in res["grid"]]
    return "\n".join(lines) + "\n"


def plot(res: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    reps = list(res["picks"])
    x = np.arange(len(reps))
    fig, ax = plt.subplots(figsize=(12, 5), layout="constrained")
    series = (("CV-chosen, 20 actions (test)", [res["picks"][r]["pick"]["test"] for r in reps], "C0"),
              ("best of the grid on the test set", [res["picks"][r]["best_test"] for r in reps], "C9"),
              ("1-NN DTW", [res["dtw_1nn"][r] for r in reps], "C7"),
              ("nominal curves + one-vs-all SVMs", [res["nominal_curves"][r] for r in reps], "C1"),
              ("AS1-AS3 mean (8 actions each)", [res["subsets"][r]["mean"] for r in reps], "C2"))
    for i, (label, vals, colour) in enumerate(series):
        ax.bar(x + (i - 2) * 0.16, vals, 0.16, label=label, color=colour)
    ax.axhline(BAR, color="C3", ls="--", lw=1.2, label=f"issue 10's bar ({BAR}, angles, 20 actions)")
    ax.axvline(len(FROM_ANGLES) - 0.5, color="0.5", lw=0.8)
    ax.text(len(FROM_ANGLES) / 2 - 0.5, 0.98, "from the fitted angles alone", ha="center", fontsize=9)
    ax.text(len(FROM_ANGLES) + 1, 0.98, "raw Kinect joints", ha="center", fontsize=9)
    ax.set_xticks(x, [r.replace(" + ", "\n+ ").replace(", ", ",\n").replace(" the fit uses", "\nthe fit uses") for r in reps], fontsize=8)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("cross-subject clip accuracy")
    ax.set_title("MSR Action3D: whole-clip classifiers on the body fit's angles and on the raw joints", fontsize=10)
    fig.legend(fontsize=8, loc="outside lower center", ncol=3)
    ax.grid(alpha=0.3, axis="y")
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main() -> None:
    shared = Path(os.environ.get("HUMAR_SHARED_DATA", ROOT.parent / "shared" / "data"))
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--src", default=str(shared / "msr_action3d" / "real_world_coordinates"))
    ap.add_argument("--work", default=str(ROOT / "out" / "msr"))
    args = ap.parse_args()
    t0 = time.perf_counter()
    data = prepared_dataset(Path(args.src), Path(args.work))[0]
    clips = load_clips(data)
    res = dict(machine=machine_info("MSR Action3D classifiers"), load=load_info(), clips=len(clips), bar=BAR)
    res["grid"] = grid_search(clips)
    res["picks"] = picks(res["grid"])
    res["dtw_1nn"] = dtw_1nn(clips)
    res["nominal_curves"] = nominal_curves_svm(clips)
    res["subsets"] = subsets_protocol(clips)
    res["seconds"] = time.perf_counter() - t0
    write_report(res, "msr_classifiers", markdown(res))
    plot(res, RESULTS / "msr_classifiers.png")


if __name__ == "__main__":
    main()
