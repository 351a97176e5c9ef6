"""The atomic writers and Ctrl-C: a failed write names the file the user asked for and leaves the
old file and no temporary; several outputs are replaced all or none; writers that stage handed a
temporary of an enclosing ``staged`` write it directly; Ctrl-C is never lost, never lands in the
middle of a commit, and never reports outputs that were replaced as not written. Also: the NumPy-only
modules import no JAX. (Moved from ``test_bad_input.py``, which kept the refusals of bad input.)"""

from __future__ import annotations

import builtins
import errno
import gc
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from humar_jax import interrupts
from humar_jax import safe_io as safe
from humar_jax.errors import OutputFileError
from humar_jax.io.mot import write_mot
from humar_jax.io.trc import read_trc
from test_bad_input import _calib, _trc

ENV = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))


def _full(fd):
    """``os.fsync`` on a full disk."""
    raise OSError(errno.ENOSPC, "No space left on device")


# ------------------------------------------------------------------------------------------------
# a full disk
# ------------------------------------------------------------------------------------------------

def test_a_full_disk_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    target = tmp_path / "out.trc"
    target.write_text("old")
    monkeypatch.setattr(safe.os, "fsync", _full)
    with pytest.raises(OutputFileError, match=r"cannot write .*out.trc: the disk is full"):
        _trc(target)
    assert target.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["out.trc"]


def test_staged_outputs_are_all_or_nothing(tmp_path):
    a, b = tmp_path / "a.txt", tmp_path / "b.txt"
    a.write_text("old a")
    with pytest.raises(RuntimeError):
        with safe.staged(a, b) as (ta, tb):
            ta.write_text("new a")
            raise RuntimeError("the second writer failed")
    assert a.read_text() == "old a" and not b.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]
    with safe.staged(a, None, b) as (ta, none, tb):
        assert none is None
        ta.write_text("new a")
        tb.write_text("new b")
    assert a.read_text() == "new a" and b.read_text() == "new b" and len(list(tmp_path.iterdir())) == 2




def disk_full_on_write(monkeypatch, suffix: str = "") -> None:
    """Make every text write by ``safe_io`` to a file ending in ``suffix`` fail as on a full disk
    (``write`` raises ``ENOSPC``, as the kernel does; the exception carries no file name)."""
    real_open = builtins.open

    class Full:
        def __init__(self, fh):
            self.fh = fh

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.fh.close()

        def write(self, text):
            raise OSError(errno.ENOSPC, "No space left on device")

    def fake_open(file, mode="r", *args, **kwargs):
        fh = real_open(file, mode, *args, **kwargs)
        return Full(fh) if "w" in mode and str(file).endswith(suffix) else fh

    monkeypatch.setattr(safe, "open", fake_open, raising=False)


def _ik_like_outputs(mot_path: Path, osim_path: Path) -> None:
    """What ``humar ik --out --osim-out`` does: one ``staged`` for both, writers that stage themselves."""
    with safe.staged(mot_path, osim_path) as (mot_tmp, osim_tmp):
        safe.write_text(osim_tmp, "<OpenSimDocument/>\n")
        write_mot(mot_tmp, np.arange(3) / 60.0, np.zeros((3, 6)), np.zeros((3, 22)), model_file=osim_path)


@pytest.mark.parametrize("where", ["write", "fsync"])
def test_a_full_disk_under_nested_writers_names_the_output_not_a_temporary(tmp_path, monkeypatch, where):
    """``write_mot`` / ``write_text`` stage themselves; handed a temporary of ``staged`` they used to
    stage it again, and a full disk said ``cannot write .walk.x1y2.tmp.mot``."""
    mot, osim = tmp_path / "walk.mot", tmp_path / "walk.osim"
    mot.write_text("old mot")
    if where == "write":
        disk_full_on_write(monkeypatch, ".mot")  # the .osim is written, then the .mot fails
    else:
        monkeypatch.setattr(safe.os, "fsync", _full)  # both written; the commit's flush fails
    with pytest.raises(OutputFileError) as info:
        _ik_like_outputs(mot, osim)
    assert str(info.value) == f"cannot write {mot}: the disk is full; free some space or write elsewhere"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["walk.mot"] and mot.read_text() == "old mot"


def test_a_writer_handed_a_staged_temporary_writes_it_directly(tmp_path):
    out, csv = tmp_path / "o.trc", tmp_path / "o.csv"
    with safe.staged(out, csv) as (out_tmp, csv_tmp):
        _trc(out_tmp)  # write_trc -> write_text -> atomic_write on a temporary of this block
        with safe.atomic_write(csv_tmp) as fh:
            fh.write("a,b\n")
            assert sorted(tmp_path.iterdir()) == sorted([out_tmp, csv_tmp])  # no second temporary
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o.csv", "o.trc"]
    assert read_trc(out).num_frames == 10 and csv.read_text() == "a,b\n"



# ------------------------------------------------------------------------------------------------
# Ctrl-C
# ------------------------------------------------------------------------------------------------

def interrupt_during_renames(monkeypatch) -> list:
    """Press Ctrl-C (a real SIGINT) while ``staged`` renames its first output into place."""
    real_replace = os.replace
    renamed = []

    def replace(src, dst):
        if not renamed:
            os.kill(os.getpid(), signal.SIGINT)
            sum(range(1000))  # bytecode: the Python handler runs here, inside the commit
        real_replace(src, dst)
        renamed.append(Path(dst).name)

    monkeypatch.setattr(safe.os, "replace", replace)
    return renamed


def test_ctrl_c_during_the_renames_completes_them_and_waits_for_the_next_checkpoint(tmp_path, monkeypatch):
    """Raising the interrupt as the commit ended made the console say "nothing was written or
    replaced" with every output replaced. It now stays recorded for the next unit of work."""
    a, b = tmp_path / "a.txt", tmp_path / "b.txt"
    a.write_text("old a")
    renamed = interrupt_during_renames(monkeypatch)
    with interrupts.handle_sigint():
        try:
            with safe.staged(a, b) as (ta, tb):
                ta.write_text("new a")
                tb.write_text("new b")
        except KeyboardInterrupt:
            pytest.fail("Ctrl-C raised as the commit ended: exit 130 would say the replaced outputs were not written")
        assert renamed == ["a.txt", "b.txt"] and interrupts.interrupted()
        assert a.read_text() == "new a" and b.read_text() == "new b"
        assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "b.txt"]
        with pytest.raises(KeyboardInterrupt):
            interrupts.checkpoint()  # the next unit of work stops, before writing anything


def test_sigint_swallowed_by_a_gc_callback_is_not_lost(monkeypatch):
    """JAX's ``_xla_gc_callback`` swallowed Ctrl-C: an exception raised inside a gc callback is
    printed ("Exception ignored in ...") and dropped. The handler does not raise there: it records
    the interrupt (the next checkpoint raises it) and sends SIGINT again once the callback is over."""
    unraisable = []
    monkeypatch.setattr(sys, "unraisablehook", unraisable.append)
    fired = []

    def callback(phase, info):
        if phase == "start" and not fired:
            fired.append(1)
            os.kill(os.getpid(), signal.SIGINT)
            sum(range(1000))  # bytecode inside the callback: the Python handler runs here

    with interrupts.handle_sigint():
        gc.callbacks.append(callback)
        try:
            gc.collect()
        finally:
            gc.callbacks.remove(callback)
        assert fired and interrupts.interrupted() and not unraisable
        with pytest.raises(KeyboardInterrupt):
            interrupts.checkpoint()
    with interrupts.handle_sigint():  # the re-sent SIGINT raises outside the callback by itself
        gc.callbacks.append(callback)
        fired.clear()
        try:
            gc.collect()
        finally:
            gc.callbacks.remove(callback)
        with pytest.raises(KeyboardInterrupt):
            for _ in range(200):
                time.sleep(0.01)
    assert not unraisable


def test_sigint_after_the_outputs_are_complete_does_not_fail_the_command():
    with interrupts.handle_sigint():
        interrupts.done()
        os.kill(os.getpid(), signal.SIGINT)
        sum(range(1000))
        assert interrupts.interrupted()
        interrupts.checkpoint()  # recorded, not raised


def test_ctrl_c_stops_synth_with_130_and_leaves_nothing(tmp_path):
    code = textwrap.dedent("""
        import sys
        from humar_jax.cli import console
        sys.argv = ["humar"] + sys.argv[1:]
        console()
    """)
    results = []
    for i in range(4):
        out = tmp_path / f"ds{i}"
        p = subprocess.Popen([sys.executable, "-c", code, "synth", "--out", str(out), "--subjects", "2", "--trials", "10",
                              "--duration-s", "60", "--no-progress"], env=ENV, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 60
        while not list(out.glob(".synth-staging-*")) and p.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)
        time.sleep(0.3 * i)  # at different points of the rendering
        p.send_signal(signal.SIGINT)
        try:
            rc = p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()
            rc = "still running 10 s after Ctrl-C"
        err = p.stderr.read()
        results.append((rc, sorted(str(q.relative_to(tmp_path)) for q in out.rglob("*")) if out.exists() else []))
        assert "ignored" not in err and "Traceback" not in err, err
    assert results == [(130, [])] * 4, results


def test_ctrl_c_after_a_clean_finish_exits_0(tmp_path):
    """A Ctrl-C that lands after the command returned (the flush, the interpreter's teardown) used to
    turn a complete run into a failure; the console ignores it once the command is over."""
    calib = _calib(tmp_path / "c.toml")
    code = textwrap.dedent(f"""
        import atexit, os, signal, sys, time
        atexit.register(lambda: (os.kill(os.getpid(), signal.SIGINT), time.sleep(0.2)))
        from humar_jax.cli import console
        sys.argv = ["humar", "calibrate", "show", {str(calib)!r}]
        console()
    """)
    r = subprocess.run([sys.executable, "-c", code], env=ENV, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and "KeyboardInterrupt" not in r.stderr and "cam_01" in r.stdout, r.stderr


def test_numpy_only_modules_import_no_jax():
    """The file and validation layer is imported by every command (and ``humar --help``): no JAX."""
    code = ("import sys; import humar_jax.io.trc, humar_jax.validate, humar_jax.conventions, humar_jax.safe_io; "
            "print(sorted(m for m in sys.modules if m == 'jax' or m.startswith(('jax.', 'jaxlib'))))")
    r = subprocess.run([sys.executable, "-c", code], env=ENV, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.strip() == "[]", r.stdout + r.stderr
