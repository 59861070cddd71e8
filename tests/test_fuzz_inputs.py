"""A seeded fuzz run: 10,000 mutants of every format's files and of structpaths.

Every reader and the structpath parser (with the verifier, the simulator's reader and the
renderer's on top) must either read a mutant or refuse it with a termesc error: any other
exception is what the command line reports as an internal error (exit 70). A sample of the
mutants also goes through the command line, which must never print a traceback.
"""

from __future__ import annotations

import io
import json
import random
import struct
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image

from termesc.cli import main
from termesc.errors import EXIT_INTERNAL, TermescError
from termesc.formats import load_bytes
from termesc.render.model import picture_input
from termesc.simulate import build_world
from termesc.verify import parse_document, read_document, verify

ROOT = Path(__file__).resolve().parent.parent
MUTANTS = 10_000
SEED = 15


def _npy(array: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, array)
    return buf.getvalue()


def _png(array: np.ndarray) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(array).save(buf, format="PNG")
    return buf.getvalue()


def _vox() -> bytes:
    def chunk(ident: bytes, content: bytes, children: bytes = b"") -> bytes:
        return ident + struct.pack("<ii", len(content), len(children)) + content + children

    voxels = [(0, 0, 0, 1), (1, 0, 0, 1), (1, 0, 1, 255)]
    body = struct.pack("<i", len(voxels)) + b"".join(struct.pack("<4B", *v) for v in voxels)
    model = chunk(b"SIZE", struct.pack("<3i", 2, 1, 2)) + chunk(b"XYZI", body)
    return b"VOX " + struct.pack("<i", 150) + chunk(b"MAIN", b"", model)


def _structpath() -> bytes:
    result = CliRunner().invoke(main, ["compile", str(ROOT / "samples" / "fig1c.hmap"), "-o",
                                       "-", "-q"])
    assert result.exit_code == 0
    return result.stdout_bytes


SEEDS: dict[str, Callable[[], bytes]] = {
    "a.hmap": lambda: b"# name: t\n1* 2 3+1\n. 2 1\n. 1 .\n",
    "a.csv": lambda: b"# name: c\n1;2;3\n1;;1\n\"1\";2;1*\n",
    "a.yaml": lambda: (b"name: y\nheights:\n  - [1, 2, 1]\n  - &r [1, 1, 1]\n  - *r\n"
                       b"entry: [0, 0]\n"),
    "a.json": lambda: (b'{"name": "j", "heights": [[1, 2], [1, 1]], '
                       b'"temporary": [[0, 1], [0, 0]]}'),
    "b.yaml": lambda: b"layers:\n  - ['##', '#.']\n  - ['#+', '..']\n",
    "a.layers": lambda: b"# name: l\n##\n#.\n\n# z=1\n#+\n..\n",
    "a.npy": lambda: _npy(np.array([[1, 2], [1, 1]], dtype=np.int64)),
    "b.npy": lambda: _npy(np.array([[[1, 1]], [[2, 0]]], dtype=np.uint8)),
    "a.png": lambda: _png(np.array([[1, 2], [1, 1]], dtype=np.uint8)),
    "a.vox": _vox,
}

TOKENS = [b"-1", b"4097", b"9" * 5000, b"1e999", b"NaN", b"true", b"null", b"[", b"]", b"{",
          b"}", b'"', b"*", b"+", b"#", b"&a", b"*a", b"<<:", b"\x00", b"\xff", b"\xef\xbb\xbf",
          b"\t", b"\r\n", b"." * 70, b"," * 9, b"0x7fffffff", b"-0", b"1" * 40]


def mutate(data: bytes, rng: random.Random) -> bytes:
    """One to three edits: flip, insert a token, delete, duplicate, truncate, or a long run."""
    out = bytearray(data)
    for _ in range(rng.randint(1, 3)):
        op = rng.randrange(7)
        at = rng.randrange(len(out) + 1)
        if op == 0 and out:
            out[min(at, len(out) - 1)] = rng.randrange(256)
        elif op == 1:
            out[at:at] = rng.choice(TOKENS)
        elif op == 2 and out:
            del out[at:at + rng.randint(1, 16)]
        elif op == 3 and out:
            piece = out[at:at + rng.randint(1, 64)]
            out[at:at] = piece * rng.randint(1, 50)
        elif op == 4:
            del out[at:]
        elif op == 5:
            out[at:at] = bytes(rng.choice(b"0123456789[]{},: \n") for _ in range(rng.randint(1,
                                                                                      300)))
        else:
            out[at:at] = rng.choice(TOKENS) * rng.randint(2, 400)
    return bytes(out)


ODD_VALUES: list[object] = [-1, 0, 1, 2, 4097, 10**30, 1.5, True, None, "x", "", [], {}, [[]],
                            [0, 0], [[0, 0], [1, 0]], "termesc.structpath", "path", "graph"]


def mutate_document(doc: object, rng: random.Random) -> object:
    """Edits of the parsed JSON (a value replaced, a key dropped, an item repeated, moved or
    added), so that mutants get past the JSON parser into the checks behind it."""
    doc = json.loads(json.dumps(doc))
    for _ in range(rng.randint(1, 3)):
        holder: object = doc
        path: list[object] = []
        while isinstance(holder, dict | list) and holder and rng.random() < 0.7:
            key = rng.choice(list(holder)) if isinstance(holder, dict) \
                else rng.randrange(len(holder))
            path.append(holder)
            holder = holder[key]  # type: ignore[index]
            path.append(key)
        if len(path) < 2:
            continue
        parent, key = path[-2], path[-1]
        op = rng.randrange(4)
        if op == 0:
            parent[key] = rng.choice(ODD_VALUES)  # type: ignore[index]
        elif op == 1 and isinstance(parent, dict):
            del parent[key]
        elif op == 2 and isinstance(parent, list):
            parent.insert(rng.randrange(len(parent) + 1), parent[key])  # type: ignore[index]
        elif isinstance(parent, list) and len(parent) > 1:
            i, j = rng.randrange(len(parent)), rng.randrange(len(parent))
            parent[i], parent[j] = parent[j], parent[i]
    return doc


def _read_structure(name: str, data: bytes) -> None:
    try:
        structure = load_bytes(data, name)
    except TermescError:
        return
    picture_input(structure)


def _read_structpath(data: bytes) -> None:
    try:
        document = read_document(data, "a.structpath.json")
        parsed = parse_document(document)
        verify(None, document, exhaustive=parsed.structure.block_count <= 12,
               max_states=2_000)
        build_world(document)
        picture_input(document)
    except TermescError:
        return


@pytest.mark.slow
@pytest.mark.timeout(3000)
def test_ten_thousand_mutants_never_crash_a_reader() -> None:
    rng = random.Random(SEED)
    seeds = {name: make() for name, make in SEEDS.items()}
    seeds["a.structpath.json"] = _structpath()
    names = sorted(seeds)
    crashes: list[str] = []
    for k in range(MUTANTS):
        name = names[k % len(names)]
        if name.endswith(".json") and k % 2:
            data = json.dumps(mutate_document(json.loads(seeds[name]), rng)).encode()
        else:
            data = mutate(seeds[name], rng)
        try:
            if name.endswith(".structpath.json"):
                _read_structpath(data)
            else:
                _read_structure(name, data)
        except Exception as exc:  # what the command line would call an internal error
            crashes.append(f"mutant {k} of {name}: {type(exc).__name__}: {str(exc)[:200]}")
    assert crashes == [], "\n".join(crashes[:20])


@pytest.mark.slow
@pytest.mark.timeout(3000)
def test_mutants_through_the_command_line_never_give_exit_70(tmp_path: Path) -> None:
    rng = random.Random(SEED + 1)
    seeds = {name: make() for name, make in SEEDS.items()}
    structpath = _structpath()
    sample = ROOT / "samples" / "fig1c.hmap"
    bad: list[str] = []
    for k in range(300):
        name = sorted(seeds)[k % len(seeds)]
        path = tmp_path / name
        path.write_bytes(mutate(seeds[name], rng))
        sp = tmp_path / "m.structpath.json"
        sp.write_bytes(mutate(structpath, rng))
        for args in (["info", str(path)], ["render", str(path), "-o", str(tmp_path / "p.svg")],
                     ["verify", str(sample), str(sp)], ["simulate", str(sp), "--max-steps",
                                                        "200"]):
            result = CliRunner().invoke(main, args)
            if result.exit_code == EXIT_INTERNAL or "Traceback" in result.stderr:
                bad.append(f"{args[0]} on mutant {k}: {result.stderr[-300:]}")
    assert bad == [], "\n".join(bad[:10])


def test_the_mutator_is_seeded() -> None:
    data = SEEDS["a.hmap"]()
    assert mutate(data, random.Random(1)) == mutate(data, random.Random(1))
    assert json.dumps(sorted(SEEDS)) == json.dumps(sorted(SEEDS))
