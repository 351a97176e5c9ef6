"""Shared helpers of the benchmark scripts: what machine ran them, and how a call is timed.

Scripts import it as ``from _bench import machine_info, time_call`` (they run as
``python experiments/<script>.py``, so this folder is on ``sys.path``).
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
