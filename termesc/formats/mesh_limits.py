"""What a mesh file may hold, checked before trimesh parses it.

trimesh takes about 550 MB to parse a million triangles and termesc as much again to voxelise
them, and it believes the sizes a file declares. So before trimesh sees a file, the triangles
it holds are counted the cheap way each format allows (a binary STL's header, the facets of an
ASCII one, the face lines of an OBJ or an ASCII PLY or OFF, a binary PLY's header and size, a
glTF's accessors times the nodes that draw them, a 3MF's ``<triangle>`` elements) and refused
above :data:`MAX_TRIANGLES` with E008. A 3MF is unzipped here, member by member, stopping at
:data:`MAX_PART_BYTES` whatever its zip headers claim, and handed to trimesh as a zip whose
sizes are true. A glTF's nodes must form trees (a node its own ancestor is E309, located).
After parsing, :func:`check_scene` counts the triangles every node draws (one geometry drawn by
many nodes counts each time) before any is copied.
"""

from __future__ import annotations

import io
import re
import struct
import zipfile
import zlib
from collections.abc import Iterator
from typing import Any

import numpy as np
import numpy.typing as npt

from termesc import jsontext
from termesc.errors import InputError, excerpt_value
from termesc.wording import is_digits

#: Triangles a mesh may have (each drawing of a geometry counted).
MAX_TRIANGLES = 2_000_000
#: Nodes a glTF may have (trimesh keeps a graph of them).
MAX_NODES = 100_000
#: The most bytes a glTF side file or all of a 3MF's members together may hold.
MAX_PART_BYTES = 256 << 20
#: Bytes handled at once when face lines are counted.
COUNT_CHUNK = 1 << 22
#: Bytes a zip member is unpacked by at a time.
UNPACK_CHUNK = 1 << 20

BLANK = np.zeros(256, dtype=bool)
BLANK[[9, 10, 11, 12, 13, 32]] = True
BLANK_BYTE = re.compile(rb"[\t\n\v\f\r ]")
MEMORY_NOTE = "about 1 GB of memory per million triangles while reading"


def too_many(what: str, count: int, path: str, limit: int = MAX_TRIANGLES,
             unit: str = "triangles") -> InputError:
    note = MEMORY_NOTE if unit == "triangles" else "trimesh keeps a graph of them"
    return InputError("E008", f"{what} {count:,} {unit}, more than the limit of {limit:,} "
                      f"({note}): simplify the mesh in the modeller (decimate it, or join "
                      "the parts)", path=path)


def check_before_parsing(data: bytes, path: str, kind: str) -> bytes:
    """The bytes trimesh may parse (a 3MF repacked with true sizes), or E008/E309/E320."""
    if kind == "3mf":
        data = repack_3mf(data, path)
        models = _3mf_models(data)
        triangles = sum(m.count(b"triangle") - m.count(b"triangles") for m in models)
        if triangles > MAX_TRIANGLES:
            raise too_many("the 3MF file has", triangles, path)
        return data
    if kind == "gltf":
        check_gltf(data, path)
        return data
    counted, how = {"stl": stl_triangles, "obj": obj_triangles, "ply": ply_triangles,
                    "off": off_triangles}[kind](data)
    if counted > MAX_TRIANGLES:
        raise too_many(f"the {kind.upper()} file {how}", counted, path)
    return data


#: How a count was found: read from a header, counted until past the limit, or bounded.
Count = tuple[int, str]
DECLARED, COUNTED, BOUNDED = "declares", "has at least", "may have up to"


# -- counting faces ---------------------------------------------------------------------------
def stl_triangles(data: bytes) -> Count:
    """A binary STL's header count, or an ASCII STL's facets."""
    declared = int.from_bytes(data[80:84], "little") if len(data) >= 84 else 0
    if len(data) >= 84 and (data[:5].lower() != b"solid" or 84 + 50 * declared == len(data)):
        # binary (some write "solid" in the header); a count its bytes do not back is a
        # truncated file, which trimesh reports
        return min(declared, (len(data) - 84) // 50), DECLARED
    return data.count(b"endfacet") + data.count(b"ENDFACET") + data.count(b"Endfacet"), "has"


def _chunks_at_blanks(data: bytes, begin: int, end: int) -> Iterator[tuple[int, int]]:
    """``(start, stop)`` spans of about :data:`COUNT_CHUNK` bytes covering ``data[begin:end]``,
    each cut just before a blank, so that no word is split between two."""
    start = begin
    while start < end:
        stop = min(start + COUNT_CHUNK, end)
        if stop < end:
            found = BLANK_BYTE.search(data, stop, end)
            stop = found.start() if found is not None else end
        yield start, stop
        start = stop


def face_line_triangles(data: bytes, begin: int = 0, end: int | None = None, *,
                        marked: bytes | None = b"f") -> int:
    """The triangles the face lines of ``data[begin:end]`` make: a line of ``w`` words (a
    mark or a corner count, then the corners) makes ``w - 3`` (a face of k corners makes k - 2).

    With ``marked``, face lines are those whose first word is it (OBJ's ``f``); without, every
    line is a face line (the face section of an ASCII PLY or OFF). Counted in chunks by numpy,
    whatever the length of the lines.

    >>> face_line_triangles(b"v 0 0 0\\nf 1 2 3\\nf 1 2 3 4 5\\n# f 1 2 3\\n")
    4
    """
    end = len(data) if end is None else end
    mark = np.frombuffer(marked, dtype=np.uint8) if marked is not None else None
    total = 0
    words = 0          # words of the line the last chunk ended in
    is_face = False    # whether that line is a face line (known once it has a word)
    for start, stop in _chunks_at_blanks(data, begin, end):
        a = np.frombuffer(data, dtype=np.uint8, count=stop - start, offset=start)
        blank = BLANK[a]
        before = np.empty_like(blank)
        before[0] = True  # a chunk starts at the text's start or at a blank
        before[1:] = blank[:-1]
        firsts = np.flatnonzero(~blank & before)
        breaks = np.flatnonzero(a == 10)
        line = np.searchsorted(breaks, firsts)  # 0: the line carried over from the last chunk
        counts = np.bincount(line, minlength=len(breaks) + 1)
        faces = np.ones(len(breaks) + 1, dtype=bool) if mark is None else \
            _marked_lines(a, blank, firsts, line, len(breaks) + 1, mark)
        if words:
            faces[0] = is_face  # the carried line's first word came in an earlier chunk
        counts[0] += words
        done = counts[:-1][faces[:-1]]
        total += int(np.maximum(done - 3, 0).sum())
        words, is_face = int(counts[-1]), bool(faces[-1])
        if total > MAX_TRIANGLES:
            break
    if words and is_face:
        total += max(words - 3, 0)
    return total


def _marked_lines(a: npt.NDArray[np.uint8], blank: npt.NDArray[np.bool_],
                  firsts: npt.NDArray[np.intp], line: npt.NDArray[np.intp], lines: int,
                  mark: npt.NDArray[np.uint8]) -> npt.NDArray[np.bool_]:
    """Per line of the chunk: whether its first word is ``mark``."""
    faces = np.zeros(lines, dtype=bool)
    if not firsts.size:
        return faces
    opening = np.r_[True, line[1:] != line[:-1]]
    heads = firsts[opening]
    ok = np.ones(heads.size, dtype=bool)
    for i, byte in enumerate(mark.tolist()):
        at = heads + i
        ok &= (at < a.size) & (a[np.minimum(at, a.size - 1)] == byte)
    after = heads + mark.size
    ok &= (after >= a.size) | blank[np.minimum(after, a.size - 1)]
    faces[line[opening][ok]] = True
    return faces


def obj_triangles(data: bytes) -> Count:
    return face_line_triangles(data), COUNTED


def _after_lines(data: bytes, start: int, lines: int) -> int:
    """The offset just past ``lines`` more line breaks from ``start`` (or the end)."""
    at = start
    while lines > 0 and at < len(data):
        stop = min(at + COUNT_CHUNK, len(data))
        here = data.count(b"\n", at, stop)
        if here >= lines:
            a = np.frombuffer(data, dtype=np.uint8, count=stop - at, offset=at)
            return at + int(np.flatnonzero(a == 10)[lines - 1]) + 1
        lines -= here
        at = stop
    return len(data)


def _count(digits: str) -> int:
    """A declared count; one of more digits than any count has stands for "very many"."""
    return int(digits) if len(digits) <= 18 else 10 ** 18


PLY_SIZES = {"char": 1, "uchar": 1, "int8": 1, "uint8": 1, "short": 2, "ushort": 2,
             "int16": 2, "uint16": 2, "int": 4, "uint": 4, "int32": 4, "uint32": 4,
             "float": 4, "float32": 4, "double": 8, "float64": 8}


def ply_triangles(data: bytes) -> Count:
    """An ASCII PLY's face lines counted; a binary PLY's faces bounded by the bytes they take
    (every corner index past the third is one more triangle)."""
    end = data.find(b"end_header")
    if end < 0:
        return 0, DECLARED  # trimesh reports the broken header
    body = data.find(b"\n", end) + 1
    elements: list[tuple[str, int, list[list[str]]]] = []
    ascii_format = False
    for raw in data[:end].decode("latin-1").splitlines():
        words = raw.split()
        if words[:2] == ["format", "ascii"]:
            ascii_format = True
        elif words[:1] == ["element"] and len(words) >= 3 and is_digits(words[2]):
            elements.append((words[1], _count(words[2]), []))
        elif words[:1] == ["property"] and elements:
            elements[-1][2].append(words[1:])
    faces = next((n for name, n, _ in elements if name == "face"), 0)
    if faces > MAX_TRIANGLES:
        return faces, DECLARED
    if not elements or elements[-1][0] != "face" or len(elements) != 2:
        return faces, DECLARED  # an unusual layout: counted once trimesh has parsed it
    vertex_count, vertex_props = elements[0][1], elements[0][2]
    if ascii_format:
        start = _after_lines(data, body, vertex_count)
        return face_line_triangles(data, start, marked=None), COUNTED
    props = elements[1][2]
    if any(p[0] == "list" for p in vertex_props) or not props or props[0][0] != "list" \
            or len(props[0]) < 3:
        return faces, DECLARED
    vertex_bytes = sum(PLY_SIZES.get(p[0], 8) for p in vertex_props)
    count_size, index_size = PLY_SIZES.get(props[0][1], 1), PLY_SIZES.get(props[0][2], 4)
    face_bytes = len(data) - body - vertex_count * vertex_bytes
    return max(faces, (face_bytes - faces * count_size) // index_size - 2 * faces), BOUNDED


def off_triangles(data: bytes) -> Count:
    """An OFF's face lines counted (after the header and the vertex lines)."""
    at = 0
    numbers: list[int] = []
    while len(numbers) < 2 and at < len(data):
        stop = data.find(b"\n", at)
        stop = len(data) if stop < 0 else stop + 1
        text = data[at:stop].split(b"#", 1)[0].decode("latin-1")
        numbers += [_count(w) for w in text.split() if is_digits(w)]
        at = stop
    if len(numbers) < 2:
        return 0, DECLARED
    vertices, faces = numbers[0], numbers[1]
    if faces > MAX_TRIANGLES:
        return faces, DECLARED
    return face_line_triangles(data, _after_lines(data, at, vertices), marked=None), COUNTED


# -- 3MF --------------------------------------------------------------------------------------
def repack_3mf(data: bytes, path: str) -> bytes:
    """The 3MF's members unpacked with a bound on what they unpack to (E320 past it, whatever
    the zip headers say), zipped again without compression: sizes trimesh can trust."""
    out = io.BytesIO()
    left = MAX_PART_BYTES
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as archive, \
                zipfile.ZipFile(out, "w", zipfile.ZIP_STORED) as honest:
            for info in archive.infolist():
                if info.is_dir():
                    continue
                content = _unpack_member(data, archive, info, left, path)
                left -= len(content)
                honest.writestr(info.filename, content)
    except (zipfile.BadZipFile, zipfile.LargeZipFile, NotImplementedError, EOFError,
            ValueError, zlib.error) as exc:
        raise InputError("E309", f"cannot read the 3MF file: not a valid zip ({exc})",
                         path=path) from exc
    return out.getvalue()


def _unpack_member(data: bytes, archive: zipfile.ZipFile, info: zipfile.ZipInfo, left: int,
                   path: str) -> bytes:
    """One member's bytes, a chunk at a time, refused (E320) once more than ``left``.

    Deflated members are inflated from their raw stream here: the zip reader would stop at the
    size the header declares (and then call a larger member corrupt), but only after asking
    zlib for up to 2 GB at once."""
    def refuse() -> InputError:
        return InputError("E320", f"the 3MF's members unpack to more than the limit of "
                          f"{MAX_PART_BYTES:,} bytes (passed in {info.filename!r}, whose zip "
                          f"header says {info.file_size:,})", path=path)

    parts: list[bytes] = []
    got = 0
    if info.compress_type == zipfile.ZIP_DEFLATED and not info.flag_bits & 1:
        start = info.header_offset + 30
        if data[info.header_offset:start - 26] != b"PK\x03\x04":
            raise zipfile.BadZipFile(f"no local header for {info.filename!r}")
        name_length, extra_length = struct.unpack_from("<HH", data, info.header_offset + 26)
        start += name_length + extra_length
        stream = memoryview(data)[start:start + info.compress_size]
        inflater = zlib.decompressobj(-zlib.MAX_WBITS)
        pending = bytes(stream)
        while pending and not inflater.eof:
            piece = inflater.decompress(pending, UNPACK_CHUNK)
            pending = inflater.unconsumed_tail
            got += len(piece)
            if got > left:
                raise refuse()
            parts.append(piece)
        content = b"".join(parts)
        if len(content) != info.file_size or zlib.crc32(content) != info.CRC:
            raise zipfile.BadZipFile(f"{info.filename!r} holds {len(content):,} bytes, its "
                                     f"zip header says {info.file_size:,}, or its CRC differs")
        return content
    with archive.open(info) as member:
        while piece := member.read(UNPACK_CHUNK):
            got += len(piece)
            if got > left:
                raise refuse()
            parts.append(piece)
    return b"".join(parts)


def _3mf_models(data: bytes) -> list[bytes]:
    with zipfile.ZipFile(io.BytesIO(data)) as archive:
        return [archive.read(n) for n in archive.namelist() if n.lower().endswith(".model")]


# -- glTF -------------------------------------------------------------------------------------
def gltf_json(data: bytes) -> tuple[str, bool] | None:
    """The JSON text of a glTF (a GLB's first chunk), and whether it is a GLB."""
    if data.startswith(b"glTF"):
        if len(data) < 20:
            return None
        length, kind = struct.unpack_from("<I4s", data, 12)
        if kind != b"JSON":
            return None
        return data[20:20 + length].decode("utf-8", errors="replace"), True
    return data.decode("utf-8", errors="replace"), False


def check_gltf(data: bytes, path: str) -> None:
    """E309 for nodes that are not trees, E008 for too many nodes or triangles. A document
    that does not parse is left to trimesh, which says why."""
    found = gltf_json(data)
    if found is None:
        return
    text, is_glb = found
    try:
        document = jsontext.loads(text, path=path, syntax_code="E309")
    except (ValueError, InputError):
        return
    if not isinstance(document, dict):
        return
    nodes = document.get("nodes")
    nodes = nodes if isinstance(nodes, list) else []
    if len(nodes) > MAX_NODES:
        raise too_many("the glTF file has", len(nodes), path, MAX_NODES, "nodes")
    children: list[list[Any]] = [
        n["children"] if isinstance(n, dict) and isinstance(n.get("children"), list) else []
        for n in nodes]

    def refuse(message: str, parent: int, position: int) -> InputError:
        pointer: list[str | int] = ["nodes", parent, "children", position]
        place = None if is_glb else jsontext.locate(text, pointer)
        return InputError("E309", message, path=path, line=place[0] if place else None,
                          col=place[1] if place else None,
                          where=None if place else f"JSON chunk: nodes[{parent}].children")

    for parent, kids in enumerate(children):
        for position, child in enumerate(kids):
            if type(child) is not int or not 0 <= child < len(nodes):
                raise refuse(f"the glTF's node {parent} has a child {excerpt_value(child)} that "
                             f"is not one of its {len(nodes)} nodes", parent, position)
    cycle = _node_cycle(children)
    if cycle is not None:
        parent, child = cycle[-2], cycle[-1]
        chain = " -> ".join(str(n) for n in cycle)
        raise refuse(f"the glTF's nodes form a cycle ({chain}): a node's children must not "
                     "lead back to it (glTF nodes are trees)", parent,
                     children[parent].index(child))
    triangles = _gltf_triangles(document, nodes)
    if triangles > MAX_TRIANGLES:
        raise too_many("the glTF file draws", triangles, path)


def _node_cycle(children: list[list[int]]) -> list[int] | None:
    """A cycle of nodes (its first node repeated at the end), or None."""
    state = [0] * len(children)  # 0 unseen, 1 on the current path, 2 done
    for root in range(len(children)):
        if state[root]:
            continue
        path = [root]
        pending = [iter(children[root])]
        state[root] = 1
        while pending:
            child = next(pending[-1], None)
            if child is None:
                state[path.pop()] = 2
                pending.pop()
                continue
            if state[child] == 1:
                return [*path[path.index(child):], child]
            if state[child] == 0:
                state[child] = 1
                path.append(child)
                pending.append(iter(children[child]))
    return None


def _gltf_triangles(document: dict[str, Any], nodes: list[Any]) -> int:
    """Triangles the nodes draw, from the accessors' declared counts."""
    accessors = document.get("accessors")
    meshes = document.get("meshes")
    if not isinstance(accessors, list) or not isinstance(meshes, list):
        return 0

    def count(index: object) -> int:
        if isinstance(index, int) and 0 <= index < len(accessors) \
                and isinstance(accessors[index], dict):
            value = accessors[index].get("count", 0)
            return value if isinstance(value, int) and value > 0 else 0
        return 0

    per_mesh = []
    for mesh in meshes:
        total = 0
        primitives = mesh.get("primitives", []) if isinstance(mesh, dict) else []
        for primitive in primitives if isinstance(primitives, list) else []:
            if not isinstance(primitive, dict):
                continue
            attributes = primitive.get("attributes")
            corners = count(primitive["indices"]) if "indices" in primitive else \
                count(attributes.get("POSITION") if isinstance(attributes, dict) else None)
            mode = primitive.get("mode", 4)
            total += corners // 3 if mode == 4 else max(corners - 2, 0) if mode in (5, 6) else 0
        per_mesh.append(total)
    drawn = [n.get("mesh") for n in nodes if isinstance(n, dict)]
    return sum(per_mesh[m] for m in drawn if isinstance(m, int) and 0 <= m < len(per_mesh))


# -- after parsing ----------------------------------------------------------------------------
def check_scene(scene: Any, trimesh: Any, path: str, kind: str) -> None:
    """E008 when the nodes of a parsed scene draw more than :data:`MAX_TRIANGLES` (before
    any of them is copied into model coordinates)."""
    total = 0
    for node in scene.graph.nodes_geometry:
        mesh = scene.geometry.get(scene.graph[node][1])
        if isinstance(mesh, trimesh.Trimesh):
            total += len(mesh.faces)
            if total > MAX_TRIANGLES:
                raise too_many(f"the {kind} file draws at least", total, path)

