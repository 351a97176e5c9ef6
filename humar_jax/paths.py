"""Where humar-jax keeps user data (weights, caches). Nothing here is ever inside the repository."""

from __future__ import annotations

import os
from pathlib import Path


def cache_dir() -> Path:
    """User cache root: ``$HUMAR_CACHE`` or ``$XDG_CACHE_HOME/humar-jax`` (``~/.cache/humar-jax``)."""
    env = os.environ.get("HUMAR_CACHE")
    if env:
        return Path(env).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "humar-jax"


def shared_data_dir() -> Path:
    """The project's read-only real data (``../shared/data`` next to a checkout), or ``$HUMAR_SHARED_DATA``."""
    env = os.environ.get("HUMAR_SHARED_DATA")
    if env:
        return Path(env).expanduser()
    return Path(__file__).resolve().parents[2] / "shared" / "data"
