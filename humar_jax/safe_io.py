"""Files read and written without losing anything: the path half of the one validation layer
(:mod:`humar_jax.validate` holds the numbers).

* :func:`check_input_file` tells a missing file from a folder given where a file is expected.
* :func:`check_outputs` runs *before* any computation: every output differs from every input and
  from the other outputs (paths resolved, links followed), is not a folder, and its folder can be
  written; so a command never computes for minutes and then fails on the write, nor replaces its
  own input.
* :func:`atomic_write` / :func:`staged` write to a temporary file in the target's folder, flush it
  to disk and rename it over the target: a failure (full disk, Ctrl-C) leaves the old file as it
  was and no temporary behind. :func:`staged` writes *all* outputs of a command before renaming
  any, so a second output failing never leaves the first one half-updated. Writers that stage
  themselves (``write_trc`` through :func:`write_text`) may be handed one of :func:`staged`'s
  temporaries: it is written directly (no second temporary) and errors name the real target.

Every ``OSError`` becomes :class:`~humar_jax.errors.OutputFileError` naming the path and the cause.
"""

from __future__ import annotations

import contextlib
import errno
import os
import sys
import tempfile
from pathlib import Path
from typing import Iterator, Mapping

from humar_jax import interrupts
from humar_jax.errors import ConfigError, InputFileError, OutputFileError

_ADVICE = {
    errno.ENOSPC: "the disk is full; free some space or write elsewhere",
    errno.EDQUOT: "the disk quota is exceeded; free some space or write elsewhere",
    errno.EACCES: "permission denied; choose a folder you can write to",
    errno.EPERM: "permission denied; choose a folder you can write to",
    errno.EROFS: "the file system is read-only; choose another folder",
    errno.ENOTDIR: "a part of the path is a file, not a folder",
    errno.EISDIR: "it is a folder; give a file name",
    errno.ENAMETOOLONG: "the file name is too long",
}


def write_error(path, exc: OSError) -> OutputFileError:
    """A user-facing error for a failed write of ``path``."""
    why = _ADVICE.get(exc.errno) or f"{exc.strerror or exc}; choose a writable folder (or another file name)"
    return OutputFileError(f"cannot write {path}: {why}")


def check_input_file(path, what: str = "file") -> Path:
    """``path`` as a :class:`Path` if it is a readable file; else a clear :class:`InputFileError`."""
    p = Path(path)
    if p.is_dir():
        raise InputFileError(f"{what} {p} is a folder, not a file; give the path of the file itself")
    if not p.exists():
        hint = " (a broken link)" if p.is_symlink() else ""
        raise InputFileError(f"{what} not found: {p}{hint}")
    if not os.access(p, os.R_OK):
        raise InputFileError(f"cannot read {what} {p}: permission denied")
    return p


def _key(path) -> str:
    return os.path.normcase(os.path.realpath(os.path.expanduser(str(path))))


def _target(path) -> Path:
    """The file a write to ``path`` replaces: a link's target (the link stays); refuses folders and
    non-files (``/dev/stdout``, a pipe), which a rename would replace rather than write into."""
    p = Path(path)
    if p.is_symlink():
        p = Path(os.path.realpath(p))
    if p.is_dir():
        raise OutputFileError(f"cannot write {path}: it is a folder; give a file name")
    if p.exists() and not p.is_file():
        raise OutputFileError(f"cannot write {path}: it is not a regular file (a device or a pipe?); give a file path")
    return p


def _writable_folder(path: Path) -> None:
    """Refuse an output file whose folder cannot be created or written."""
    path = _target(path)
    probe_folder(path.parent, path)


def probe_folder(folder, name=None) -> None:
    """Refuse ``folder`` (to be written into; it may not exist yet) if it is a file or cannot be
    created or written there, probed with a temporary file in its nearest existing ancestor.
    Errors name ``name`` (default: the folder)."""
    folder = Path(folder)
    name = folder if name is None else name
    while not folder.exists():  # the writer creates missing folders; probe the nearest existing one
        if folder == folder.parent:
            break
        folder = folder.parent
    if not folder.is_dir():
        raise OutputFileError(f"cannot write {name}: {folder} is a file, not a folder")
    try:
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".humar-write-test-"):
            pass
    except OSError as exc:
        raise write_error(name, exc) from None


def _paths(value) -> list:
    return [p for p in (value if isinstance(value, (list, tuple)) else [value]) if p is not None]


def _parents(k: str):
    """Every folder above the (normalised) path ``k``."""
    d = os.path.dirname(k)
    while d and d != os.path.dirname(d):
        yield d
        d = os.path.dirname(d)
    if d:
        yield d


def check_outputs(inputs: Mapping[str, object], outputs: Mapping[str, object],
                  input_folders: Mapping[str, object] | None = None) -> None:
    """Refuse, before any work, outputs that would replace an input, collide, or cannot be written.

    Args:
        inputs: option -> path (or list of paths, or ``None``) of everything the command reads.
        outputs: option -> path (or ``None``) of everything it writes.
        input_folders: option -> folder(s) read file by file (e.g. one JSON per frame): an output
            inside one would be read back as input next time; and one folder may not be given twice.
    """
    seen: dict[str, str] = {}
    for option, value in inputs.items():
        for p in _paths(value):
            seen[_key(p)] = f"the input {option} {p}"
    folders: dict[str, str] = {}
    for option, value in (input_folders or {}).items():
        for p in _paths(value):
            if _key(p) in folders:
                raise ConfigError(f"{option} {p} is given twice; give each camera's own folder once")
            folders[_key(p)] = f"the input folder {option} {p}"
    for option, p in outputs.items():
        if p is None:
            continue
        k = _key(p)
        if k in seen:
            why = ("writing it would destroy that input" if seen[k].startswith("the input")
                   else "one would overwrite the other")
            raise OutputFileError(f"{option} {p} is also {seen[k]}; {why}: choose another output path")
        inside = next((d for d in _parents(k) if d in folders), None)
        if inside is not None:
            raise OutputFileError(f"{option} {p} is inside {folders[inside]}; write it elsewhere, or it "
                                  "would be read as input next time")
        seen[k] = f"the output {option}"
        _writable_folder(Path(p))


def _temp_for(path: Path) -> Path:
    """A new, empty temporary file next to ``path`` (same suffix, so format-by-extension writers work)."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=f".tmp{path.suffix}")
    except FileExistsError:  # mkdir met a file where a folder should be
        raise OutputFileError(f"cannot write {path}: a part of its folder path is a file, not a folder") from None
    except OSError as exc:
        raise write_error(path, exc) from None
    os.close(fd)
    return Path(tmp)


def _finish(tmp: Path, path: Path) -> None:
    """fsync ``tmp``, give it the target's (or the default) permissions and rename it over ``path``."""
    with open(tmp, "rb+") as fh:
        os.fsync(fh.fileno())
    try:
        mode = path.stat().st_mode & 0o777
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        mode = 0o666 & ~umask
    os.chmod(tmp, mode)
    os.replace(tmp, path)


#: The temporaries of the :func:`staged` blocks now open (key -> the target each one replaces): a
#: writer handed one of them writes it directly and names the target in its errors.
_LIVE: dict[str, Path] = {}


@contextlib.contextmanager
def staged(*paths) -> Iterator[list[Path]]:
    """Temporary paths for ``paths`` (``None`` entries stay ``None``); when the block succeeds all are
    renamed into place together (Ctrl-C deferred meanwhile); on any error none is, and the temporaries
    are removed. ``OSError`` inside the block becomes :class:`OutputFileError` naming the target.

    A path that is itself a temporary of an enclosing ``staged`` (a writer that stages, called on it)
    is yielded as it is: the enclosing block renames it, and errors name its target."""
    targets: list[Path | None] = []
    temps: list[Path | None] = []
    own: list[Path] = []  # the temporaries this block made (and renames, or removes)
    try:
        for p in paths:
            outer = None if p is None else _LIVE.get(_key(p))
            if p is None or outer is not None:
                targets.append(outer)
                temps.append(None if p is None else Path(p))
                continue
            target = _target(p)
            tmp = _temp_for(target)
            targets.append(target)
            temps.append(tmp)
            own.append(tmp)
            _LIVE[_key(tmp)] = target
        current = None
        try:
            yield temps
            with interrupts.deferred():  # a Ctrl-C now is delivered after the renames, at the next checkpoint
                for current, tmp in zip(targets, temps):
                    if tmp in own:
                        _finish(tmp, current)
        except OSError as exc:
            if current is None:  # failed while writing: name the target of the temporary it names
                by_temp = {_key(tmp): t for tmp, t in zip(temps, targets) if tmp is not None}
                first = next((t for t in targets if t is not None), exc.filename)
                current = by_temp.get(_key(exc.filename) if exc.filename else None, first)
            raise write_error(current, exc) from None
    finally:
        for tmp in own:
            _LIVE.pop(_key(tmp), None)
            with contextlib.suppress(OSError):
                tmp.unlink(missing_ok=True)


@contextlib.contextmanager
def atomic_write(path, mode: str = "w", newline: str | None = None):
    """``with atomic_write(path) as fh: fh.write(...)``: the file appears complete or not at all."""
    with staged(path) as (tmp,):
        kwargs = {} if "b" in mode else {"newline": newline, "encoding": "utf-8"}
        with open(tmp, mode, **kwargs) as fh:
            yield fh


def write_text(path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically; returns the path."""
    with atomic_write(path) as fh:
        fh.write(text)
    return Path(path)


@contextlib.contextmanager
def native_stderr_silenced():
    """fd 2 pointed at /dev/null for the block (native libraries' log lines); Python's own
    ``sys.stderr`` writes are flushed first and restored after."""
    sys.stderr.flush()
    saved = os.dup(2)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)


def check_new_folder(out, option: str = "--out") -> Path:
    """``out`` must be absent or an empty folder (a new output folder cannot hold the inputs and
    replaces nothing); its parent must be writable (or creatable). Creates nothing."""
    out = Path(out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise ConfigError(f"{option} {out} exists and is not an empty folder; choose a new one (nothing is replaced, "
                          "and a new folder cannot hold the inputs)")
    probe_folder(out.parent, out)
    return out


@contextlib.contextmanager
def staged_folder(out) -> Iterator[Path]:
    """A temporary folder beside ``out`` (checked by :func:`check_new_folder`) that becomes ``out``
    when the block succeeds (Ctrl-C deferred during the rename) and is removed on any error."""
    import shutil

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=out.parent))
    try:
        yield tmp
        with interrupts.deferred():
            if out.exists():
                out.rmdir()  # empty (checked before)
            os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
