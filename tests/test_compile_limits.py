"""Compile within its limits: the time limit whatever an engine does, memory checked before work,
and auto mode's path-or-graph choice made by work done, never by the clock."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from termesc import search
from termesc.cli import main
from termesc.errors import EXIT_GAVE_UP, SearchGaveUp
from termesc.plans.structpath import dumps
from termesc.search import CompileOptions, compile_structure
from termesc.search import limits as limits_module
from termesc.search.limits import check_memory, hard_time_limit, needed_bytes
from termesc.structure import Structure

SAMPLE = Path(__file__).resolve().parent.parent / "samples" / "fig1c.hmap"


def _needs_dfs() -> Structure:
    """A 14 x 14 plateau with four bumps: no serpentine fits, the DFS finds a path after about
    59,000 nodes (most of a second), well inside auto mode's work budget."""
    rng = np.random.default_rng(36)
    heights = np.ones((14, 14), dtype=np.int64)
    for _ in range(4):
        x, y = rng.integers(1, 11, size=2)
        heights[y:y + 2, x:x + 3] = 2
    return Structure(heights, name="bumps")


# -- 4. the time limit holds even where an engine never looks at the clock -----------------------
@pytest.mark.timeout(60, method="thread")  # the signal method would hold SIGALRM itself
def test_an_engine_that_ignores_the_clock_is_stopped_at_the_time_limit(
        monkeypatch: pytest.MonkeyPatch) -> None:
    def stubborn(structure: Structure, options: CompileOptions) -> object:
        while True:  # pure Python that never checks a deadline
            sum(range(1000))

    monkeypatch.setattr("termesc.search.path.compile_path", stubborn)
    result = compile_structure(Structure.from_rows([[1, 2, 1]]), mode="path", time_limit_s=0.5)
    assert result.status == "gave_up"
    assert result.reason == "time limit of 0.5 s reached while searching for a single path"


@pytest.mark.timeout(60, method="thread")
def test_the_hard_limit_leaves_the_signal_as_it_found_it() -> None:
    import signal

    before = signal.getsignal(signal.SIGALRM)
    with hard_time_limit(10) as armed:
        assert armed
    assert signal.getsignal(signal.SIGALRM) == before
    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)


@pytest.mark.timeout(60, method="thread")
def test_a_time_cut_stops_its_block_and_gives_the_whole_limit_its_time_back() -> None:
    """The planners before fill and carve run under such a cut (termesc/search/__init__.py):
    the cut stops them, the whole limit's timer runs on for what it has left, and a cut
    longer than the whole limit does nothing."""
    import signal
    import time

    from termesc.search.limits import TimeLimitReached, time_cut

    with hard_time_limit(10) as armed:
        assert armed
        begun = time.monotonic()
        with time_cut(0.05) as cut:
            time.sleep(2)
        assert cut == [True]
        assert time.monotonic() - begun < 1.5
        left = signal.getitimer(signal.ITIMER_REAL)[0]
        assert 8.0 < left <= 10.0
        with time_cut(30) as long_cut:
            pass
        assert long_cut == [False]
        assert 8.0 < signal.getitimer(signal.ITIMER_REAL)[0] <= left
    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)
    with pytest.raises(TimeLimitReached), hard_time_limit(0.2), time_cut(5.0):
        time.sleep(2)


def test_the_hard_limit_is_not_armed_outside_the_main_thread() -> None:
    import threading

    seen: list[bool] = []

    def run() -> None:
        with hard_time_limit(10) as armed:
            seen.append(armed)

    thread = threading.Thread(target=run)
    thread.start()
    thread.join()
    assert seen == [False]


def test_auto_mode_gives_the_graph_only_the_time_the_path_search_left(
        monkeypatch: pytest.MonkeyPatch) -> None:
    from termesc.search import CompileResult

    limits: list[float] = []

    def slow_path(structure: Structure, options: CompileOptions) -> CompileResult:
        time.sleep(0.3)
        return CompileResult("gave_up", reason="none", tried=["static"])

    def graph(structure: Structure, options: CompileOptions) -> CompileResult:
        limits.append(options.time_limit_s)
        return CompileResult("gave_up", reason="none", tried=["graph"])

    monkeypatch.setattr("termesc.search.path.compile_path", slow_path)
    monkeypatch.setattr("termesc.search.graph.compile_graph", graph)
    # the first structpath found, as auto mode wrote before it chose by build time (and still
    # does where no wavefront keeps the rules)
    compile_structure(Structure.from_rows([[1, 1, 1]]), time_limit_s=2.0, choose="first")
    assert limits and limits[0] <= 1.75


# -- 4. a structure too big for the memory at hand is refused before the work starts --------------
def test_a_structure_too_big_for_the_memory_is_refused_before_any_work(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(limits_module, "available_bytes", lambda: 50_000_000)

    def must_not_run(*args: object) -> object:
        raise AssertionError("the search started")

    monkeypatch.setattr(search, "_dispatch", must_not_run)
    with pytest.raises(SearchGaveUp) as caught:
        compile_structure(Structure.from_rows([[1, 1, 1]]))
    assert caught.value.code == "E530"
    assert "needs about 0.2 GB of memory, and 0.1 GB is free" in caught.value.message


def test_compile_says_so_with_exit_4(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(limits_module, "available_bytes", lambda: 50_000_000)
    result = CliRunner().invoke(main, ["compile", str(SAMPLE)])
    assert result.exit_code == EXIT_GAVE_UP
    assert f"{SAMPLE}: error[E530]: the structure has 16 sites" in result.stderr
    assert "Traceback" not in result.stderr


def test_the_memory_estimate_grows_with_the_sites() -> None:
    assert needed_bytes(2_000_000) - needed_bytes(1_000_000) == limits_module.BYTES_PER_SITE \
        * 1_000_000
    check_memory(16_777_216, available=40 * 10**9)
    with pytest.raises(SearchGaveUp):
        check_memory(16_777_216, available=11 * 10**9)


# -- 9. auto mode's choice depends on work done, not on the clock ----------------------------------
def test_a_busy_machine_gets_the_same_structpath(monkeypatch: pytest.MonkeyPatch) -> None:
    structure = _needs_dfs()
    quiet = compile_structure(structure, time_limit_s=600, choose="first")
    assert quiet.status == "found" and quiet.engine == "dfs"
    real = time.perf_counter
    origin = real()
    # a clock twenty times too fast: every wall-clock budget shrinks twentyfold, as if the
    # machine were that much busier
    monkeypatch.setattr(time, "perf_counter", lambda: origin + 20 * (real() - origin))
    busy = compile_structure(structure, time_limit_s=600, choose="first")
    assert busy.status == "found"
    assert dumps(busy.structpath) == dumps(quiet.structpath)


def test_a_path_search_stopped_by_the_clock_gives_up_instead_of_trying_a_graph(
        monkeypatch: pytest.MonkeyPatch) -> None:
    real = time.perf_counter
    origin = real()
    monkeypatch.setattr(time, "perf_counter", lambda: origin + 2000 * (real() - origin))
    result = compile_structure(_needs_dfs(), time_limit_s=60, choose="first")
    assert result.status == "gave_up"
    assert "graph" not in " ".join(result.tried)
    assert "time limit" in result.reason


def test_big_structures_try_only_constructive_paths_in_auto_mode() -> None:
    from termesc.search.path import AUTO_SEARCH_MAX_SITES

    side = int(AUTO_SEARCH_MAX_SITES ** 0.5) + 2
    heights = np.ones((side, side), dtype=np.int64)
    heights[side // 2, 1:-1] = 2  # a ridge no serpentine can cross both ways
    result = compile_structure(Structure(heights, name="ridge"), mode="auto",
                               options=CompileOptions(time_limit_s=120, choose="first"))
    assert result.tried[:1] == ["constructive"]
    assert "static" not in result.tried
