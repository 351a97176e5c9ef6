"""Writing output files safely: whole or not at all, never over an input."""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

from humar_jax.errors import ConfigError, InputFileError


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file in the same folder and a rename, so a
    reader never sees a half-written file. An OS error (no space, no permission) becomes
    :class:`InputFileError` and leaves no temporary file behind."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp.write_text(text)
        os.replace(tmp, path)
    except OSError as exc:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
        raise InputFileError(f"cannot write {path}: {exc.strerror or exc}") from None
    return path


def refuse_overwrite(outputs: dict[str, str | Path | None], inputs: dict[str, str | Path | None]) -> None:
    """Raise :class:`ConfigError` when an output path (by option name) is an input path or another
    output's path (same file after resolving links and ``..``)."""

    def key(p):
        return os.path.normcase(os.path.realpath(os.path.expanduser(str(p))))

    seen = {key(p): f"input {opt}" for opt, p in inputs.items() if p is not None}
    for opt, p in outputs.items():
        if p is None:
            continue
        k = key(p)
        if k in seen:
            raise ConfigError(f"{opt} {p} is the same file as the {seen[k]}; choose another output path")
        seen[k] = f"output {opt}"
