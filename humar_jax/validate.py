"""The one validation layer for values that come from users: subject size, rates, sizes, finite
numbers (and, for files, :mod:`humar_jax.io.safe`). Each check raises a
:class:`~humar_jax.errors.HumarError` whose message names the value, the accepted range and the fix,
and runs *before* anything is allocated or computed. NumPy only (no JAX at import)."""

from __future__ import annotations

import numpy as np

from humar_jax.errors import HumarError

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
