"""One exception root for termesc; every error carries its exit code, code and place.

The library raises these; only ``termesc.cli`` turns them into text and exit codes.

>>> err = InputError("E102", "ragged row: 3 cells, expected 4", path="a.hmap", line=2, col=1)
>>> err.render()
'a.hmap:2:1: error[E102]: ragged row: 3 cells, expected 4'
>>> err.exit_code
3
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

EXIT_OK = 0
EXIT_REJECTED = 1
EXIT_USAGE = 2
EXIT_INPUT = 3
EXIT_GAVE_UP = 4
EXIT_INTERNAL = 70
EXIT_INTERRUPTED = 130
EXIT_BROKEN_PIPE = 141

#: Every error code termesc emits, with a one-line meaning. ``docs/errors.md`` lists them all
#: (a test keeps the two in step). Codes are grouped by hundreds:
#: E0xx files and formats, E1xx text syntax, E2xx structure content, E3xx design files and
#: binary formats, E4xx structpath files, E5xx compile results, E6xx verification rules.
CODES: dict[str, str] = {
    # files and formats
    "E001": "file not found",
    "E002": "file cannot be read (permission, directory, I/O error)",
    "E003": "unknown or undetectable format",
    "E004": "file is not valid text in UTF-8",
    "E005": "output cannot be written",
    "E006": "format cannot be written (no writer for it)",
    # text syntax
    "E101": "not an integer where a height is expected",
    "E102": "ragged rows: a row has a different number of cells",
    "E103": "negative height",
    "E104": "bad temporary-block or entry notation in a cell",
    "E105": "bad character in a voxel layer",
    "E106": "voxel layers of different sizes",
    "E107": "height too large",
    "E108": "more than one fixed entry",
    # structure content
    "E201": "empty structure: no site has a block",
    "E202": "disconnected footprint",
    "E203": "overhanging voxel: a block with an empty cell below it",
    "E204": "fixed entry is not a height-1 site on the outer perimeter",
    "E205": "temporary blocks where the structure has no site, or negative",
    "E206": "permanent block above a temporary block in a voxel column",
    # design files and binary formats
    "E301": "design file is not valid YAML or JSON",
    "E302": "design file breaks its schema",
    "E303": "truncated binary file",
    "E304": "corrupt binary file",
    "E305": "unsupported array shape or data type",
    "E306": "colour image: height maps must be grayscale",
    "E307": "unsupported .vox content (version, several models)",
    "E308": "this format needs an optional extra: pip install 'termesc[mesh]' or "
            "'termesc[minecraft]'",
    "E309": "mesh file cannot be parsed (corrupt, or refers to files it may not read)",
    "E310": "mesh holds no solid: empty file, point cloud or wireframe",
    "E311": "mesh is not watertight: it has open edges (see --repair, --body)",
    "E312": "--body names no body of the mesh file",
    "E313": "voxel grid too large: more than 4096 blocks on a side or 134,217,728 voxels",
    "E314": "the model gives no blocks at this pitch, or is flat seen from above",
    "E315": "corrupt NBT or gzip data: bad tag, bad length or nesting too deep",
    "E316": "Minecraft file: a field is missing or has the wrong tag type",
    "E317": "Minecraft file: a block refers to a palette entry that does not exist",
    "E318": "Minecraft file: a size is negative, zero, too large, or not backed by block data",
    "E319": "unsupported Minecraft file: not a Sponge v1-v3, Litematica or structure file",
    "E320": "compressed data unpacks to more than the size limit",
    "E321": "malformed binvox header",
    "E322": "binvox voxel data does not match the header's dim",
    # structpath files
    "E401": "structpath file is not valid JSON",
    "E402": "structpath file breaks its schema",
    "E403": "structpath does not fit its structure",
    # compile
    "E501": "no structpath exists",
    "E502": "search gave up (time limit)",
    "E503": "bad option value",
    "E504": "optional extra not installed (pip install termesc[dask])",
    "E505": "cannot reach the Dask scheduler",
    "E506": "marked temporary blocks cannot be removed (no removal path keeps R0-R3)",
    "E507": "no staircase layout found that makes the structure buildable and removable",
    "E508": "a staircase cannot help this structure (a trench, or the obstacle is not reach)",
    # verification rules
    "E601": "edge joins sites that are not 4-adjacent, or a non-site",
    "E602": "site not covered by the structpath",
    "E603": "structpath has a cycle",
    "E604": "entry is not a single height-1 outer-perimeter site",
    "E605": "exit is not a height-1 outer-perimeter site",
    "E606": "site not reachable from the entry",
    "E607": "height step of 2 or more along an edge",
    "E608": "trench: site flanked by sites more than 2 higher",
    "E609": "no-sandwich rule broken",
    "E610": "deadlock: nothing can be attached before completion",
    "E611": "construction ends in something other than the target",
    "E612": "a path structpath is not a simple path",
    "E613": "state budget exhausted before the verdict",
    "E614": "removal path is not a simple 4-connected path holding every temporary block (R0)",
    "E615": "removal path is not walkable at full height, or does not start and end beside the "
            "ground (R1)",
    "E616": "removal path is not walkable at permanent height (R2)",
    "E617": "a temporary block on the removal path can never be taken (R3, drain)",
    "E618": "a robot can switch to removal before the build is complete",
    "E619": "a robot can be stranded behind a drop of 2 or more",
    "E620": "builders can re-attach removed blocks for ever",
    "E621": "a permanent block can be taken",
    "E622": "removal can end other than in the permanent target with every robot off",
    # internal
    "E700": "internal error: termesc failed on this design (a bug; please report it)",
}


@dataclass(frozen=True)
class Location:
    """Where an error is: a file, and a line/column (text) or a free-form place (binary)."""

    path: str | None = None
    line: int | None = None
    col: int | None = None
    where: str | None = None

    def render(self) -> str:
        parts: list[str] = []
        if self.path is not None:
            parts.append(self.path)
        if self.line is not None:
            parts.append(str(self.line))
            if self.col is not None:
                parts.append(str(self.col))
        if self.where is not None:
            parts.append(self.where)
        return ":".join(parts)


class TermescError(Exception):
    """Root of every error termesc raises on purpose."""

    exit_code: int = EXIT_INTERNAL

    def __init__(
        self,
        code: str,
        message: str,
        *,
        path: str | None = None,
        line: int | None = None,
        col: int | None = None,
        where: str | None = None,
        details: dict[str, Any] | None = None,
    ) -> None:
        super().__init__(message)
        if code not in CODES:
            raise ValueError(f"unregistered error code {code!r}")
        self.code = code
        self.message = message
        self.location = Location(path, line, col, where)
        self.details = details or {}

    def with_path(self, path: str) -> TermescError:
        """The same error, placed in ``path`` if it had no file yet."""
        if self.location.path is None:
            self.location = Location(path, self.location.line, self.location.col,
                                     self.location.where)
        return self

    def render(self) -> str:
        place = self.location.render()
        prefix = f"{place}: " if place else ""
        return f"{prefix}error[{self.code}]: {self.message}"

    def to_json(self) -> dict[str, Any]:
        loc = self.location
        return {
            "code": self.code,
            "message": self.message,
            "path": loc.path,
            "line": loc.line,
            "col": loc.col,
            "where": loc.where,
            "exit_code": self.exit_code,
            **({"details": self.details} if self.details else {}),
        }


class InputError(TermescError):
    """The input (structure file, design file, structpath file) cannot be used."""

    exit_code = EXIT_INPUT


class UsageError(TermescError):
    """The command line asks for something inconsistent."""

    exit_code = EXIT_USAGE


class DesignRejected(TermescError):
    """The design has no structpath, or the structpath is unsafe."""

    exit_code = EXIT_REJECTED


class SearchGaveUp(TermescError):
    """The search ran out of time or budget without an answer."""

    exit_code = EXIT_GAVE_UP
