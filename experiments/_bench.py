"""Shared helpers of the benchmark scripts: what machine ran them, and how a call is timed.

Scripts import it as ``from _bench import machine_info, time_call`` (they run as
``python experiments/<script>.py``, so this folder is on ``sys.path``).

Three ways of timing, for three questions:

* :func:`time_call`: back-to-back calls (throughput of a tight loop; caches and clocks stay warm).
* :func:`time_paced`: one call per camera frame at 10-30 Hz with the CPU idle in between, as a live
  camera drives the pipeline. Caches go cold and cores clock down between frames, so this latency
  is what a user sees; on this project's machines it has been several times the tight-loop figure.
* :func:`time_interleaved`: two or more peers (ours vs OpenSim, ours vs onnxruntime) called in
  alternation on the same inputs, so that load changes hit both alike; the comparison is the
  ratio of their medians, and the per-round ratios give its spread.

:func:`load_info` records the load average before and after, with :func:`machine_info`.
"""

from __future__ import annotations

import os
import platform
import time
from pathlib import Path


def cpu_model() -> str:
    """The CPU's marketing name from ``/proc/cpuinfo`` (or what ``platform`` knows)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


def machine_info(note: str = "") -> dict:
    """What a benchmark ran on: CPU, cores usable, Python, JAX version, backend and device."""
    import jax

    return {
        "cpu": cpu_model(),
        "cores": os.cpu_count(),
        "cores_usable": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "jax": jax.__version__,
        "backend": jax.default_backend(),
        "device": str(jax.devices()[0]),
        "note": note,
    }


def load_info() -> dict:
    """The 1/5/15-minute load averages and the number of usable cores, to store with the timings."""
    try:
        one, five, fifteen = os.getloadavg()
    except OSError:
        one = five = fifteen = float("nan")
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return {"loadavg_1m": one, "loadavg_5m": five, "loadavg_15m": fifteen, "cores_usable": cores}


def time_call(fn, min_repeats: int = 30, min_seconds: float = 1.0, max_repeats: int = 2000) -> list[float]:
    """Wall times (s) of ``fn()`` after two warm-up calls (compilation), blocking on JAX results.

    Repeats at least ``min_repeats`` times and for at least ``min_seconds``; report the median.
    """
    import jax

    jax.block_until_ready(fn())
    jax.block_until_ready(fn())
    times: list[float] = []
    t_end = time.perf_counter() + min_seconds
    while len(times) < min_repeats or time.perf_counter() < t_end:
        t0 = time.perf_counter()
        jax.block_until_ready(fn())
        times.append(time.perf_counter() - t0)
        if len(times) >= max_repeats:
            break
    return times


def time_paced(fn, rate_hz: float, frames: int, warmup: int = 3) -> list[float]:
    """Latency (s) of ``fn(i)`` called once per frame at ``rate_hz``, idle until the next frame.

    ``fn`` takes the frame index (so a stream can advance its state); results are blocked on.
    Frames whose start slipped past their slot (the call took longer than a period) start late
    rather than bunching up, as a camera driver drops to the next frame.
    """
    import jax

    for i in range(warmup):
        jax.block_until_ready(fn(i))
    period = 1.0 / float(rate_hz)
    times: list[float] = []
    next_t = time.perf_counter() + period
    for i in range(frames):
        delay = next_t - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
        t0 = time.perf_counter()
        jax.block_until_ready(fn(warmup + i))
        times.append(time.perf_counter() - t0)
        next_t = max(next_t + period, time.perf_counter())
    return times


def time_interleaved(fns: dict, rounds: int, warmup: int = 2) -> dict[str, list[float]]:
    """Wall times (s) of each ``fns[name](i)`` called in turn, round after round (``i`` = round).

    The peers share every load fluctuation; compare them by :func:`ratio_of_medians`.
    """
    import jax

    for i in range(warmup):
        for fn in fns.values():
            jax.block_until_ready(fn(i))
    out: dict[str, list[float]] = {name: [] for name in fns}
    for r in range(rounds):
        for name, fn in fns.items():
            t0 = time.perf_counter()
            jax.block_until_ready(fn(warmup + r))
            out[name].append(time.perf_counter() - t0)
    return out


def ratio_of_medians(times: dict[str, list[float]], num: str, den: str) -> dict:
    """``median(num) / median(den)`` and the p10-p90 of the per-round ratios."""
    import numpy as np

    a, b = np.asarray(times[num]), np.asarray(times[den])
    per_round = a / b
    return {"ratio": float(np.median(a) / np.median(b)), "per_round_p10": float(np.percentile(per_round, 10)),
            "per_round_p90": float(np.percentile(per_round, 90)), "rounds": int(a.size)}
