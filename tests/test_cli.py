"""The `humar` command: every sub-command is registered and `--help` works without heavy imports."""

from __future__ import annotations

import subprocess
import sys

import pytest

from humar_jax import cli


def test_help_lists_every_subcommand(capsys):
    assert cli.main([]) == 0
    out = capsys.readouterr().out
    for name, _, _ in cli.COMMANDS:
        assert name in out, f"`humar --help` does not list {name}"


@pytest.mark.parametrize("name", [c[0] for c in cli.COMMANDS])
def test_subcommand_help(name, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main([name, "--help"])
    assert exc.value.code == 0
    assert "usage" in capsys.readouterr().out


def test_help_does_not_import_jax():
    code = "import sys; from humar_jax import cli; cli.build_parser(); print('jax' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False", "a sub-command module imports JAX at import time; import it inside run()"


def test_console_script_installed():
    out = subprocess.run(["humar", "--version"], capture_output=True, text=True)
    assert out.returncode == 0 and "humar-jax" in out.stdout
