"""Outputs and signals: special files written in place, a full standard output, SIGTERM and
Ctrl-C at any moment. Each ends with the documented exit code and one line."""

from __future__ import annotations

import os
import signal
import stat
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from termesc.errors import EXIT_INPUT, EXIT_INTERRUPTED
from termesc.fileio import atomic_write_bytes

ROOT = Path(__file__).resolve().parent.parent
SAMPLE = ROOT / "samples" / "fig1c.hmap"
needs_posix = pytest.mark.skipif(os.name != "posix", reason="named pipes and signals")


def _termesc(*args: str, **kwargs: object) -> subprocess.Popen[bytes]:
    return subprocess.Popen([sys.executable, "-m", "termesc", *args], stderr=subprocess.PIPE,
                            **kwargs)  # type: ignore[call-overload]


# -- 5. a special file named as the output is written, never replaced ------------------------------
@needs_posix
def test_a_named_pipe_as_output_is_written_into_and_stays_a_pipe(tmp_path: Path) -> None:
    pipe = tmp_path / "out.pipe"
    os.mkfifo(pipe)
    received: list[bytes] = []
    reader = threading.Thread(target=lambda: received.append(pipe.read_bytes()))
    reader.start()
    atomic_write_bytes(pipe, b"structpath")
    reader.join(timeout=10)
    assert received == [b"structpath"]
    assert stat.S_ISFIFO(os.stat(pipe).st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.pipe"]


@needs_posix
def test_compile_into_a_named_pipe(tmp_path: Path) -> None:
    pipe = tmp_path / "out.pipe"
    os.mkfifo(pipe)
    proc = _termesc("compile", str(SAMPLE), "-o", str(pipe))
    with open(pipe, "rb") as handle:
        text = handle.read()
    assert proc.wait(timeout=60) == 0
    assert b'"format": "termesc.structpath"' in text
    assert stat.S_ISFIFO(os.stat(pipe).st_mode)


def test_a_folder_as_output_is_e005(tmp_path: Path) -> None:
    from termesc.errors import InputError

    with pytest.raises(InputError) as caught:
        atomic_write_bytes(tmp_path, b"x")
    assert caught.value.code == "E005" and "folder" in caught.value.message


# -- 6. standard output on a full device is E005 ------------------------------------------------
@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full")
@pytest.mark.parametrize("args", [["info", str(SAMPLE)], ["compile", str(SAMPLE)],
                                  ["info", str(SAMPLE), "--json"]])
def test_a_full_standard_output_is_e005(args: list[str]) -> None:
    with open("/dev/full", "wb") as full:
        proc = _termesc(*args, stdout=full)
        _, err = proc.communicate(timeout=60)
    assert proc.returncode == EXIT_INPUT
    assert err.decode().strip() .endswith(
        "<stdout>: error[E005]: cannot write standard output: No space left on device")
    assert b"Traceback" not in err


# -- 7. SIGTERM and Ctrl-C: exit 130 and one line ----------------------------------------------
def _slow_design(tmp_path: Path) -> Path:
    rng = np.random.default_rng(1)
    path = tmp_path / "rough.csv"
    np.savetxt(path, rng.integers(1, 3, size=(500, 500)), fmt="%d", delimiter=",")
    return path


@needs_posix
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_during_compile_gives_exit_130_and_one_line(tmp_path: Path,
                                                             signum: int) -> None:
    out = tmp_path / "rough.structpath.json"
    proc = _termesc("compile", str(_slow_design(tmp_path)), "-o", str(out), "--time-limit", "120")
    time.sleep(2.5)  # past start-up (about a second), inside the search
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == EXIT_INTERRUPTED
    lines = err.decode().splitlines()
    assert len(lines) == 1 and lines[0].startswith("termesc: ")
    assert not out.exists() and list(tmp_path.glob(".*.tmp")) == []


@needs_posix
@pytest.mark.parametrize("delay_s", [0.15, 0.3, 0.5])
def test_ctrl_c_while_starting_prints_no_traceback(delay_s: float) -> None:
    proc = _termesc("info", str(SAMPLE), stdout=subprocess.DEVNULL)
    time.sleep(delay_s)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert b"Traceback" not in err
    # the line is there unless info had already finished, or the interpreter had not yet
    # set up signal handling (the system then ends it at once, and nothing is printed)
    assert (proc.returncode == EXIT_INTERRUPTED and err == b"termesc: interrupted\n") \
        or (proc.returncode in (0, -signal.SIGINT) and err == b"")
