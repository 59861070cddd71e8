"""The command group: version, help, and how it ends on errors, broken pipes and bad options."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from click.testing import CliRunner

from termesc import __version__
from termesc.cli import COMMAND_MODULES, main
from termesc.errors import EXIT_BROKEN_PIPE, EXIT_USAGE

ROOT = Path(__file__).resolve().parent.parent


def test_version_and_help_everywhere() -> None:
    runner = CliRunner()
    result = runner.invoke(main, ["--version"])
    assert result.exit_code == 0 and __version__ in result.output
    for name in main.list_commands(None):  # type: ignore[arg-type]
        result = runner.invoke(main, [name, "--help"])
        assert result.exit_code == 0, name
        assert "Usage:" in result.output
    assert len(main.list_commands(None)) >= len(COMMAND_MODULES)  # type: ignore[arg-type]


def test_unknown_command_is_a_usage_error() -> None:
    result = subprocess.run([sys.executable, "-m", "termesc", "frobnicate"],
                            capture_output=True, text=True, cwd=ROOT, check=False)
    assert result.returncode == EXIT_USAGE
    assert "Traceback" not in result.stderr


def test_time_limit_must_be_a_finite_positive_number() -> None:
    for value in ("nan", "inf", "0", "-1"):
        result = subprocess.run(
            [sys.executable, "-m", "termesc", "compile", "samples/fig1c.hmap",
             "--time-limit", value], capture_output=True, text=True, cwd=ROOT, check=False)
        assert result.returncode == EXIT_USAGE, value
        assert "error[E503]" in result.stderr


def test_a_closed_output_pipe_ends_quietly(tmp_path: Path) -> None:
    # `termesc check DIR | head -1`: the reader goes away after one line, while hundreds of
    # designs are still to be reported (far more output than is written by then)
    for i in range(400):
        (tmp_path / f"line{i:03d}.hmap").write_text("1 1 1\n", encoding="utf-8")
    proc = subprocess.Popen([sys.executable, "-m", "termesc", "check", str(tmp_path)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=ROOT)
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.readline()
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == EXIT_BROKEN_PIPE
    assert "Traceback" not in err and "internal error" not in err
