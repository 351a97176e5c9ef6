"""The one validation layer for values that come from users: subject size, rates, sizes, finite
numbers, frame ranges (and, for files, :mod:`humar_jax.safe_io`). Each check raises a
:class:`~humar_jax.errors.HumarError` whose message names the value, the accepted range and the fix,
and runs *before* anything is allocated or computed. NumPy only (no JAX at import)."""

from __future__ import annotations

import numpy as np

from humar_jax.errors import ConfigError, HumarError

#: Plausible human stature and mass; outside them the value is almost surely in the wrong unit.
HEIGHT_RANGE_M = (0.5, 2.6)
MASS_RANGE_KG = (10.0, 300.0)


def _is_traced(value) -> bool:
    """A JAX tracer (inside ``jit``), recognised without importing JAX."""
    return any(c.__name__ == "Tracer" for c in type(value).__mro__)


def check_subject(height_m, mass_kg) -> None:
    """Refuse heights/masses in the wrong unit (e.g. 172 cm passed as metres) with a clear message.

    Scalars or arrays (every element is checked). Only concrete values are checked; traced values
    (inside ``jit``) pass through.
    """
    for value, (lo, hi), what, hint in (
        (height_m, HEIGHT_RANGE_M, "height", "metres: 1.72, not 172 (cm) or 1720 (mm)"),
        (mass_kg, MASS_RANGE_KG, "mass", "kilograms, e.g. 70"),
    ):
        if isinstance(value, (int, float)) and lo <= value <= hi:  # the common case, kept cheap
            continue
        if _is_traced(value):
            continue
        v = np.asarray(value, dtype=float)
        if not np.all(np.isfinite(v)):
            raise HumarError(f"subject {what} must be a finite number, got {value!r}")
        if np.any(v < lo) or np.any(v > hi):
            bad = v[(v < lo) | (v > hi)].ravel()[0]
            raise HumarError(f"subject {what} {bad:g} is outside [{lo:g}, {hi:g}]: give it in {hint}")


def _number(name: str, value, error=ConfigError) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise error(f"{name} must be a number, got {value!r}") from None
    if not np.isfinite(v):
        raise error(f"{name} must be a finite number, got {value!r}")
    return v


#: Frame rates accepted by default, Hz (narrower bounds where a command needs them).
RATE_RANGE_HZ = (1e-3, 1e4)


def check_rate_hz(name: str, value, lo: float = RATE_RANGE_HZ[0], hi: float = RATE_RANGE_HZ[1], hint: str = "",
                  error=ConfigError) -> float:
    """A frame rate: finite, positive and in ``[lo, hi]`` Hz; returns it as a float. The one rate check
    (options, config fields and file headers: a file passes ``error=InputFileError``)."""
    if not lo > 0:
        raise ValueError(f"a frame rate's lower bound must be positive, got {lo!r}")
    return check_range(name, value, lo, hi, hint, what="a frame rate", unit=" Hz", error=error)


def check_range(name: str, value, lo: float = -np.inf, hi: float = np.inf, hint: str = "", what: str = "",
                unit: str = "", error=ConfigError) -> float:
    """A finite number in ``[lo, hi]`` (``inf`` bounds allowed); returns it as a float. The message reads
    ``NAME must be [WHAT ]in [LO, HI][UNIT], got VALUE[; HINT]``."""
    v = _number(name, value, error)
    if not lo <= v <= hi:
        raise error(f"{name} must be {what + ' ' if what else ''}in [{lo:g}, {hi:g}]{unit}, got {value!r}"
                    + (f"; {hint}" if hint else ""))
    return v


def check_nonnegative(name: str, value) -> float:
    """A weight or threshold: finite and ``>= 0``."""
    return check_range(name, value, 0.0, np.inf)


def check_positive_or_inf(name: str, value) -> float:
    """A threshold where ``inf`` means off: ``> 0``, not NaN."""
    v = float(value)
    if not v > 0:
        raise ConfigError(f"{name} must be positive (or inf to disable), got {value!r}")
    return v


def check_count(name: str, value, lo: int, hi: int, hint: str = "") -> int:
    """A size (frames, subjects, iterations): an integer in ``[lo, hi]``. The upper bound keeps a
    typo from asking for hours of work or more memory than the machine has; the message states it."""
    v = _number(name, value)
    if v != int(v) or not lo <= v <= hi:
        raise ConfigError(f"{name} must be a whole number in [{lo}, {hi}], got {value!r}" + (f"; {hint}" if hint else ""))
    return int(v)


def check_finite_array(name: str, values, limit: float = np.inf) -> np.ndarray:
    """An array whose every entry is finite with ``|x| <= limit``; returns it as float64."""
    a = np.asarray(values, dtype=float)
    bad = ~np.isfinite(a) | (np.abs(a) > limit)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        raise ConfigError(f"{name} holds {a[idx]!r} at index {idx}: every value must be finite"
                         + (f" and within +-{limit:g}" if np.isfinite(limit) else ""))
    return a


#: Seeds NumPy's generators accept: non-negative integers (64-bit here, so they print and store).
SEED_RANGE = (0, 2**63 - 1)


def check_seed(name: str, value) -> int:
    """A random seed: a whole number in :data:`SEED_RANGE`."""
    if not isinstance(value, (int, np.integer)) or not SEED_RANGE[0] <= value <= SEED_RANGE[1]:
        raise ConfigError(f"{name} must be a whole number in [0, 2**63 - 1], got {value!r}")
    return int(value)


def parse_frame_range(text: str, n_frames: int, option: str = "--static") -> tuple[int, int]:
    """``"A:B"`` (0-based, end exclusive; ``":B"``, ``"A:"`` allowed) -> ``(A, B)`` checked against
    ``n_frames``; errors name the command-line ``option``."""
    try:
        a, b = text.split(":")
        start = int(a) if a.strip() else 0
        stop = int(b) if b.strip() else n_frames
    except ValueError:
        raise ConfigError(f"{option} must look like START:STOP (frames, e.g. 0:10), got {text!r}") from None
    if start >= stop:
        raise ConfigError(f"{option} {text} is empty: START must be below STOP (0-based, stop exclusive)")
    if not 0 <= start < stop <= n_frames:
        raise ConfigError(f"{option} {text} is outside the file's {n_frames} frames (0-based, stop exclusive)")
    return start, stop
