"""The library's functions stay functions: ``termesc.verify``, ``termesc.simulate`` and
``termesc.render`` can be called however often, before and after their packages are imported."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

from termesc.simulate.examples import line_document

FRESH = textwrap.dedent("""
    import sys, tempfile, os
    import termesc
    from termesc.simulate.examples import line_document
    doc = line_document(3)
    first = termesc.verify(None, doc).verdict
    second = termesc.verify(None, doc).verdict  # the package termesc.verify is imported now
    import termesc.simulate.world
    built = termesc.simulate(doc).is_finished and termesc.simulate(doc).is_finished
    import termesc.render.svg
    out = os.path.join(tempfile.mkdtemp(), "a.svg")
    termesc.render(doc, out)
    termesc.render(doc, out)
    print(first, second, built, os.path.getsize(out) > 0)
""")


def test_each_stage_can_be_called_twice_in_a_fresh_interpreter() -> None:
    done = subprocess.run([sys.executable, "-c", FRESH], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["safe", "safe", "True", "True"]


def test_the_stage_packages_are_callable_once_imported(tmp_path: Path) -> None:
    import termesc.render.svg
    import termesc.simulate.world
    import termesc.verify.document

    doc = line_document(3)
    assert termesc.verify(None, doc).verdict == "safe"
    assert termesc.simulate(doc, robots=2).is_finished
    termesc.render(doc, str(tmp_path / "line.svg"))
    assert (tmp_path / "line.svg").read_text().count('class="site"') == 3
