"""Decoder sweep: command latency vs spurious commands for the paper's vote buffer, the CUSUM decoder
and the HMM forward filter, over many simulated square trials, plus a smaller physics run for the
square's closure.

Trials (:mod:`humar_jax.robot.trials`): the scripted square protocol (3 s per cue), recognition
errors injected with the confusion matrices of the default recogniser on HUMAR-S test trials
(``results/recognition/default_sequence_test.json``, 10 Hz, both label groups), probabilities
synthesised around the injected labels. Two error models: independent frames (what the confusion
matrix alone says) and runs of wrong frames (mean 3 frames, same per-class error rates; a guess at
how a causal recogniser errs, for robustness).

Grid: vote buffer ``buffer_s`` 0.5-3 s x ``threshold`` 50-90 %; CUSUM ``threshold_nats`` x
``evidence_clip_nats`` x ``drift_nats`` (refractory 0.5 s); HMM ``switch_rate_per_s`` x
``temperature`` x ``threshold`` x ``prob_floor`` (refractory 0.5 s, uniform class prior). The HMM
is not an inverse crime: its emissions are the probabilities it is fed (scaled likelihoods), never
the confusion matrices the trials' errors are drawn from; it knows the protocol no better than
its own sticky chain (no cue durations, no command order).

The recommended setting: over every decoder type, the setting with the lowest median latency whose
spurious rate and miss rate (independent errors) are no higher than the paper's 2 s / 50 % vote
buffer's (spurious: within the 95 % Poisson upper limit of the paper's count on the same trials);
also the least spurious one meeting the 0.3 s goal (with the paper's miss rate or lower); both also
per decoder type. The physics run (C MuJoCo) drives the robot with the paper's and the CUSUM and HMM
picks on the same trials.

Usage: ``python experiments/decoder_sweep.py [--trials 2000] [--physics-trials 64]``; writes
``results/decoder_sweep.json``, ``results/decoder_pareto.png`` and ``docs/decoder_pareto.png``.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import shutil
import time
from pathlib import Path

import jax.numpy as jnp
import numpy as np
from _bench import load_info, machine_info

from humar_jax.robot import decoders as D
from humar_jax.robot import rollouts, trials

EVAL_JSON = Path("results/recognition/default_sequence_test.json")
VOTE_BUFFERS_S = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0)
VOTE_THRESHOLDS = (0.5, 0.6, 0.7, 0.8, 0.9)
CUSUM_GRID = {"threshold_nats": (3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 12.0), "evidence_clip_nats": (1.5, 2.0, 2.5, 3.0),
              "drift_nats": (0.0, 0.5)}
CUSUM_REFRACTORY_S = 0.5
HMM_GRID = {"switch_rate_per_s": (0.1, 0.3, 1.0), "temperature": (0.5, 0.7, 1.0, 1.5),
            "threshold": (0.98, 0.99, 0.995, 0.999, 0.9995), "prob_floor": (0.01, 0.03, 0.06)}
HMM_REFRACTORY_S = 0.5
#: the fields that name a setting of each decoder type in the rows
KEYS = {"vote": ("buffer_s", "threshold"), "cusum": tuple(CUSUM_GRID), "hmm": tuple(HMM_GRID)}
TITLES = {"vote": "vote", "cusum": "CUSUM", "hmm": "HMM"}
BURSTS = (1.0, 3.0)


def _summary(cmds, proto) -> dict:
    m = trials.command_metrics(cmds, proto)
    lat = m["latency_s"][np.isfinite(m["latency_s"])]
    return {"median_latency_s": m["median_latency_s"], "p90_latency_s": float(np.percentile(lat, 90)) if lat.size
            else float("nan"), "mean_latency_s": float(lat.mean()) if lat.size else float("nan"),
            "spurious_per_min": m["mean_spurious_per_min"], "spurious_total": int(m["spurious"].sum()),
            "miss_rate": m["miss_rate"], "trials_with_spurious": float((m["spurious"] > 0).mean())}


def _stack(cfgs):
    """A batch of configs of one class (same static fields) as one config with array leaves."""
    fields = [f.name for f in dataclasses.fields(cfgs[0]) if not f.metadata.get("static")]
    kw = {f: jnp.asarray([getattr(c, f) for c in cfgs], jnp.float32) for f in fields}
    static = {f.name: getattr(cfgs[0], f.name) for f in dataclasses.fields(cfgs[0]) if f.metadata.get("static")}
    return type(cfgs[0])(**kw, **static)


def decode_grid(cfgs, pl, pu, tables, chunk: int = 8):
    """``(len(cfgs), W, F)`` commands for configs of one class and static fields."""
    import jax

    per_trial = jax.vmap(trials.decode_commands, (None, None, 0, 0, None, None))
    run = jax.jit(jax.vmap(per_trial, (0, 0, None, None, None, None)))
    out = []
    for i in range(0, len(cfgs), chunk):
        b = _stack(cfgs[i:i + chunk])
        out.append(np.asarray(run(b, b, pl, pu, *tables)))
    return np.concatenate(out)


def sweep(noise, proto, n_trials: int, seed: int, tables) -> dict:
    lo, up, _, _ = trials.protocol_frames(proto)
    pl, _ = trials.synthesize_probs(seed, n_trials, lo, noise, "lower")
    pu, _ = trials.synthesize_probs(seed, n_trials, up, noise, "upper")
    rows = []
    for b in VOTE_BUFFERS_S:
        cfgs = [D.VoteConfig(threshold=t, buffer_s=b) for t in VOTE_THRESHOLDS]
        for cfg, c in zip(cfgs, decode_grid(cfgs, pl, pu, tables)):
            rows.append({"decoder": "vote", "buffer_s": b, "threshold": cfg.threshold, **_summary(c, proto)})
    grid = [dict(zip(CUSUM_GRID, v)) for v in itertools.product(*CUSUM_GRID.values())]
    cfgs = [D.CusumConfig(refractory_s=CUSUM_REFRACTORY_S, **g) for g in grid]
    for g, c in zip(grid, decode_grid(cfgs, pl, pu, tables)):
        rows.append({"decoder": "cusum", **g, "refractory_s": CUSUM_REFRACTORY_S, **_summary(c, proto)})
    grid = [dict(zip(HMM_GRID, v)) for v in itertools.product(*HMM_GRID.values())]
    cfgs = [D.HmmConfig(refractory_s=HMM_REFRACTORY_S, **g) for g in grid]
    for g, c in zip(grid, decode_grid(cfgs, pl, pu, tables)):
        rows.append({"decoder": "hmm", **g, "refractory_s": HMM_REFRACTORY_S, **_summary(c, proto)})
    return {"rows": rows, "probs": (pl, pu)}


def config_of(row):
    """The decoder config of a sweep row."""
    if row["decoder"] == "vote":
        return D.VoteConfig(threshold=row["threshold"], buffer_s=row["buffer_s"])
    kw = {k: row[k] for k in KEYS[row["decoder"]]}
    return D.DECODERS[row["decoder"]](**kw, refractory_s=row["refractory_s"])


def same_setting(a, b) -> bool:
    return bool(a) and bool(b) and a["decoder"] == b["decoder"] and all(a[k] == b[k] for k in KEYS[a["decoder"]])


def describe(r) -> str:
    if r["decoder"] == "vote":
        return f"vote {r['buffer_s']:g} s, {100 * r['threshold']:g} %"
    if r["decoder"] == "cusum":
        return f"CUSUM h={r['threshold_nats']:g}, clip={r['evidence_clip_nats']:g}, drift={r['drift_nats']:g}"
    return (f"HMM switch={r['switch_rate_per_s']:g}/s, T={r['temperature']:g}, P>={r['threshold']:g}, "
            f"floor={r['prob_floor']:g}")


def _is_paper(r):
    return r["decoder"] == "vote" and r["buffer_s"] == 2.0 and r["threshold"] == 0.5


def spurious_limit(rows) -> float:
    """The one-sided 95 % Poisson upper limit of the paper's spurious count on these trials."""
    from scipy.stats import chi2

    paper = next(r for r in rows if _is_paper(r))
    return float(chi2.ppf(0.95, 2 * (paper["spurious_total"] + 1)) / 2)


def recommend(rows, goal_latency_s: float = 0.3, decoder: str | None = None) -> tuple[dict, dict]:
    """(the setting of lowest median latency whose spurious count is within the one-sided 95 %
    Poisson upper limit of the paper's count on the same trials (not significantly more) and whose
    miss rate is no higher; the setting of fewest spurious commands among those meeting the latency
    goal, with the paper's miss rate or lower), over every decoder type, or over ``decoder``'s
    settings only. Ties: fewer spurious, then lower mean latency. ``{}`` where none qualifies."""
    paper = next(r for r in rows if _is_paper(r))
    limit = spurious_limit(rows)
    cand = [r for r in rows if (decoder is None or r["decoder"] == decoder) and r["miss_rate"] <= paper["miss_rate"]]
    ok = [r for r in cand if r["spurious_total"] <= limit]
    fast = [r for r in cand if r["median_latency_s"] <= goal_latency_s + 1e-9]
    strict = min(ok, key=lambda r: (r["median_latency_s"], r["spurious_per_min"], r["mean_latency_s"])) if ok else {}
    quick = min(fast, key=lambda r: (r["spurious_per_min"], r["mean_latency_s"])) if fast else {}
    return strict, quick


def _pareto(xs, ys):
    idx = sorted(range(len(xs)), key=lambda i: (xs[i], ys[i]))
    front, best = [], np.inf
    for i in idx:
        if ys[i] < best:
            front.append(i)
            best = ys[i]
    return front


def pick_marks(best: dict) -> list:
    """``(name, row, marker, colour)`` of the CUSUM and HMM picks (recommended, least spurious at the goal)."""
    out = []
    for dec, (c1, c2) in (("cusum", ("tab:red", "tab:purple")), ("hmm", ("darkgreen", "tab:cyan"))):
        b = best.get(dec, {})
        out.append((f"recommended {TITLES[dec]}", b.get("recommended"), "D", c1))
        if not same_setting(b.get("fewest_spurious_within_0_3_s"), b.get("recommended")):
            out.append((f"least spurious {TITLES[dec]} at <= 0.3 s", b.get("fewest_spurious_within_0_3_s"), "o", c2))
    return out


def plot(results, picks: list, path: Path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(results), figsize=(8.0 * len(results), 7.6), squeeze=False)
    for ax, (burst, res) in zip(axes[0], results.items()):
        rows = res["rows"]
        for dec, marker, colr, front in (("vote", "o", None, "tab:blue"), ("cusum", "s", "tab:orange", "tab:red"),
                                         ("hmm", "^", "tab:green", "darkgreen")):
            rr = [r for r in rows if r["decoder"] == dec]
            x = np.array([r["spurious_per_min"] for r in rr])
            y = np.array([r["median_latency_s"] for r in rr])
            if dec == "vote":
                sc = ax.scatter(x, y, c=[r["buffer_s"] for r in rr], cmap="viridis", marker=marker, s=30, alpha=0.85,
                                edgecolors="k", linewidths=0.3, label="vote buffer (colour: length)")
                fig.colorbar(sc, ax=ax, pad=0.01, fraction=0.04).set_label("vote buffer length (s)", fontsize=8)
            else:
                ax.scatter(x, y, c=colr, marker=marker, s=22, alpha=0.55, edgecolors="k", linewidths=0.3,
                           label=f"{TITLES[dec]} settings")
            f = _pareto(list(x), list(y))
            ax.plot(x[f], y[f], "-", color=front, lw=1.2, label=f"{TITLES[dec]} Pareto front")
        p = next(r for r in rows if _is_paper(r))
        ax.scatter([p["spurious_per_min"]], [p["median_latency_s"]], marker="*", s=320, c="gold", edgecolors="k",
                   zorder=5, label=f"paper: 2 s, 50 % ({p['median_latency_s']:.1f} s, {p['spurious_per_min']:.3f}/min)")
        for name, pick, mk, colr in picks:
            r = next((r for r in rows if same_setting(r, pick)), None)
            if r is None:
                continue
            ax.scatter([r["spurious_per_min"]], [r["median_latency_s"]], marker=mk, s=150, facecolors="none",
                       edgecolors=colr, linewidths=2, zorder=6,
                       label=f"{name}: {describe(r)} ({r['median_latency_s']:.1f} s, {r['spurious_per_min']:.3f}/min)")
        ax.axhline(0.3, color="grey", ls=":", lw=1)
        ax.text(0.0, 0.31, " goal: 0.3 s", color="grey", fontsize=8, va="bottom")
        ax.set_xscale("symlog", linthresh=0.01)
        ax.set_xlim(-0.002, max(r["spurious_per_min"] for r in rows) * 1.5)
        ax.set_xlabel("spurious commands per minute (symlog; 0 at the left)")
        ax.set_ylabel("median command latency, cue onset to command (s)")
        kind = "independent frame errors" if burst == 1.0 else f"errors in runs (mean {burst:g} frames)"
        ax.set_title(f"{kind}, {res['n_trials']} trials x {res['trial_s']:.0f} s", fontsize=10)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2, frameon=False)
    fig.suptitle("Square protocol, default recogniser's confusion (HUMAR-S test): latency vs spurious commands",
                 fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def physics(noise_probs, proto, cfgs: dict, n: int, tables, side_m: float) -> dict:
    pl, pu = noise_probs
    setup = rollouts.prepare(config=rollouts.RolloutConfig(record_every_steps=10))
    out = {}
    for name, cfg in cfgs.items():
        c = np.asarray(trials.decode_batch(cfg, cfg, pl[:n], pu[:n], *tables))
        t0 = time.perf_counter()
        r = rollouts.rollout(c, "c", setup=setup)
        sq = rollouts.square_metrics(r, c, side_m)
        done = np.isfinite(sq["closure_m"])
        out[name] = {"trials": n, "complete_squares": float(done.mean()), "wall_s": time.perf_counter() - t0,
                     "closure_mm_median": float(np.median(sq["closure_m"][done]) * 1e3) if done.any() else None,
                     "closure_mm_p90": float(np.percentile(sq["closure_m"][done], 90) * 1e3) if done.any() else None,
                     "corner_mm_median": float(np.median(sq["corner_m"][done]) * 1e3) if done.any() else None,
                     "corner_mm_p90": float(np.percentile(sq["corner_m"][done], 90) * 1e3) if done.any() else None}
        print(f"physics {name}: {out[name]}", flush=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=2000)
    ap.add_argument("--physics-trials", type=int, default=64)
    ap.add_argument("--side-s", type=float, default=3.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--eval-json", default=str(EVAL_JSON))
    ap.add_argument("--replot", action="store_true", help="redraw the plots from results/decoder_sweep.json")
    args = ap.parse_args()
    if args.replot:
        d = json.loads(Path("results/decoder_sweep.json").read_text())
        res = {float(b): {"rows": rows, "n_trials": d["trials"], "trial_s": d["trial_s"]} for b, rows in d["sweep"].items()}
        plot(res, pick_marks(d["best_per_decoder"]), Path("results/decoder_pareto.png"))
        shutil.copy("results/decoder_pareto.png", "docs/decoder_pareto.png")
        return
    t_start = time.perf_counter()
    proto = trials.square_protocol(side_s=args.side_s)
    tables = trials.command_tables()
    trial_s = sum(c.duration_s for c in proto)
    results = {}
    for burst in BURSTS:
        noise = trials.noise_from_eval_json(args.eval_json, mean_error_burst_frames=burst)
        res = sweep(noise, proto, args.trials, args.seed, tables)
        res.update(n_trials=args.trials, trial_s=trial_s)
        results[burst] = res
        print(f"burst {burst}: {len(res['rows'])} settings in {time.perf_counter() - t_start:.0f} s", flush=True)
    rows1 = results[1.0]["rows"]
    rec, quick = recommend(rows1)
    paper = next(r for r in rows1 if _is_paper(r))
    print("paper:", paper, f"\nspurious limit: {spurious_limit(rows1):.2f}\nrecommended:", rec,
          "\nleast spurious within the 0.3 s goal:", quick)

    def under_bursts(r):
        return next((b for b in results[3.0]["rows"] if same_setting(b, r)), None)

    best = {}
    for dec in KEYS:
        r, q = recommend(rows1, decoder=dec)
        best[dec] = {"recommended": r, "recommended_under_bursts": under_bursts(r),
                     "fewest_spurious_within_0_3_s": q, "fewest_spurious_within_0_3_s_under_bursts": under_bursts(q)}
        print(f"{dec}: recommended {r}\n  under bursts {best[dec]['recommended_under_bursts']}\n"
              f"  least spurious at <= 0.3 s {q}\n  under bursts {best[dec]['fewest_spurious_within_0_3_s_under_bursts']}")
    phys = {}
    if args.physics_trials > 0:
        cfgs = {"paper_vote_2s_50pct": D.paper_vote_config()}
        for dec in ("cusum", "hmm"):
            r, q = best[dec]["recommended"], best[dec]["fewest_spurious_within_0_3_s"]
            if r:
                cfgs[f"recommended_{dec}"] = config_of(r)
            if q and not same_setting(q, r):
                cfgs[f"fast_{dec}"] = config_of(q)
        for burst in BURSTS:
            noise_probs = results[burst]["probs"]
            phys[str(burst)] = physics(noise_probs, proto, cfgs, args.physics_trials, tables, 0.05 * args.side_s)
    Path("results").mkdir(exist_ok=True)
    png = Path("results/decoder_pareto.png")
    plot(results, pick_marks(best), png)
    shutil.copy(png, "docs/decoder_pareto.png")
    out = {"machine": machine_info("decoder sweep"), "load": load_info(), "eval_json": args.eval_json,
           "protocol": [dataclasses.asdict(c) for c in proto], "trials": args.trials, "trial_s": trial_s,
           "seed": args.seed, "noise": {"concentration_peak": noise.concentration_peak,
                                        "concentration_other": noise.concentration_other,
                                        "mean_error_burst_frames": list(BURSTS)},
           "mean_class_error_rate": {g: float(1 - np.mean(np.diag(noise.rates(g)))) for g in ("lower", "upper")},
           "paper": {str(b): next(r for r in results[b]["rows"] if _is_paper(r)) for b in BURSTS},
           "spurious_limit": spurious_limit(rows1), "recommended": rec, "fewest_spurious_within_0_3_s": quick,
           "recommended_under_bursts": under_bursts(rec),
           "goal_0_3_s_met": bool(rec) and rec["median_latency_s"] <= 0.3 + 1e-9, "best_per_decoder": best,
           "physics": phys, "sweep": {str(b): results[b]["rows"] for b in BURSTS},
           "wall_s": time.perf_counter() - t_start}
    Path("results/decoder_sweep.json").write_text(json.dumps(out, indent=1))
    print(f"wrote results/decoder_sweep.json, {png}, docs/decoder_pareto.png in {out['wall_s']:.0f} s")


if __name__ == "__main__":
    main()
