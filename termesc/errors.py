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
    "E007": "output file exists and holds something else (use --force to replace it)",
    "E008": "input larger than a reader's limit (bytes, triangles, values or nodes), refused "
            "before it is read",
    # text syntax
    "E101": "not an integer where a height is expected",
    "E102": "ragged rows: a row has a different number of cells",
    "E103": "negative height",
    "E104": "bad temporary-block or entry notation in a cell",
    "E105": "bad character in a voxel layer",
    "E106": "voxel layers of different sizes",
    "E107": "height too large",
    "E108": "more than one fixed entry",
    "E109": "a number with more digits than any value termesc reads",
    # structure content
    "E201": "empty structure: no site has a block",
    "E202": "disconnected footprint",
    "E203": "overhanging voxel: a block with an empty cell below it",
    "E204": "fixed entry is not a height-1 site on the outer perimeter beside ground with a "
            "way out through no trench",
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
    "E308": "this format needs an optional extra (mesh or minecraft) that is not installed",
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
    # plan graphs (pickled networkx.DiGraph) and robot tables
    "E420": "plan graph refused: the pickle names a class or function a plan graph never "
            "holds (loading it could run code)",
    "E421": "plan graph pickle is corrupt, truncated, older than protocol 2, or uses an "
            "opcode a plan graph does not",
    "E422": "plan graph does not make a structpath (a node key, height, start, exit or "
            "chance is missing or wrong)",
    "E423": "plan cannot be written as a plan graph (temporary blocks, removal or stages)",
    "E424": "writing plan graphs needs networkx (the plans extra of termesc)",
    "E430": "no robot table for a staged structpath (format 1.2)",
    "E431": "robot table breaks its schema or has an unknown format version",
    "E432": "the robot program does not know the table's hand-over rule or its version",
    "E433": "no robot table for a plan the verifier finds unsafe",
    "E440": "recording file is not a recording termesc reads (JSON, format, frames)",
    "E441": "the recording was made from another plan than the one it is shown with",
    # compile
    "E501": "no structpath exists",
    "E502": "search gave up (the time limit, or a heuristic that found nothing)",
    "E503": "bad option value",
    "E504": "optional extra not installed (the dask extra of termesc)",
    "E505": "cannot reach the Dask scheduler",
    "E506": "marked temporary blocks cannot be removed (no removal path keeps R0-R3)",
    "E507": "no staircase layout found that makes the structure buildable and removable "
            "(the layouts tried; no proof)",
    "E508": "a staircase cannot help this structure (a trench, or the obstacle is not reach)",
    "E530": "structure too big for the memory at hand (refused before any work)",
    "E550": "no site for the marker of a staged build (a height-1 site on the outer perimeter)",
    "E551": "no staged build found: a level (or part of one) could not be built in stages "
            "(what was tried; no proof)",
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
    "E623": "a removal path ends where a remover, holding its block, can leave only through "
            "a trench",
    "E624": "robots reach an entry, or leave a build stage's exit, carrying their blocks, "
            "only through a trench",
    # verification rules of staged structpaths
    "E640": "a staged structpath does not end at the permanent design",
    "E641": "a stage changes heights the wrong way (a build lowers, a removal raises, or the "
            "marker is covered or taken)",
    # the sensed hand-over (docs/handover.md)
    "E650": "a sweep must walk a route that is not a single path",
    "E651": "a route of an earlier stage can become unwalkable while a later stage of its "
            "block runs (C3)",
    "E652": "the routes of a block of immediate switches form a cycle robots can wait on (C4)",
    "E653": "a switch between a build and a removal stage is not a sweep",
    "E654": "a build stage of a sensed plan enters away from the marker before the plan's "
            "footprint stands",
    "E655": "a removal path of a sensed plan starts on a part of the structure cut off from "
            "the marker's",
    "E660": "robots of two stages can wait for one another for ever at a switch",
    "E661": "a block can be placed or taken by a robot of the wrong stage, or where its stage "
            "does not change the heights",
    "E662": "a pair of stages can end other than at the later stage's heights with every "
            "robot off",
    # internal
    "E700": "internal error: termesc failed on this design (a bug; please report it)",
}


#: What to do about each code, one line each (docs/errors.md shows them beside the codes).
REMEDIES: dict[str, str] = {
    "E001": "check the file name (and the working folder); `-` reads standard input",
    "E002": "check permissions; give a regular file (pipe its content in with `-` instead)",
    "E003": "give the file a known extension, or name the format with --format",
    "E004": "save the file as UTF-8 text (or convert it with iconv)",
    "E005": "check that the folder exists, is writable and has room; name a file, not a folder",
    "E006": "write to one of hmap, csv, yaml, json, layers, npy, vox, schem, litematic, "
            "binvox (png, meshes and .nbt are read only)",
    "E007": "choose another output name, or add --force to replace the file",
    "E008": "split the design, simplify the mesh (fewer triangles) or save it in a compact "
            "format: the message names the limit",
    "E101": "write each cell as a whole number (. or 0 for empty); make a header row a comment",
    "E102": "give every row the same number of cells (pad with . or 0)",
    "E103": "heights are 0 or more; use 0 (or .) for an empty cell",
    "E104": "write H, H+T (T temporary blocks on H) or H* (the entry)",
    "E105": "draw layers with # (block), + (temporary block) and . (empty) only",
    "E106": "draw every layer with the same rows and columns",
    "E107": "heights and sides are at most 4096: split the design, or check for a typo",
    "E108": "mark only one cell with * (or none, to let the compiler choose the entry)",
    "E109": "write heights and coordinates as ordinary numbers; the file may be corrupt",
    "E201": "give the structure at least one block (a height of 1 or more)",
    "E202": "compile (without --strict) joins the parts with temporary bridges and takes them "
            "away at the end (docs/helped.md); or join the parts with sites",
    "E203": "fill the empty voxel below, or remove the hanging one: columns stand on the ground",
    "E204": "move the entry mark to a height-1 site on the outer perimeter",
    "E205": "put temporary blocks only on sites, as whole numbers of 0 or more",
    "E206": "stack temporary blocks on top of the permanent ones in each column",
    "E301": "fix the syntax at the place given (a YAML or JSON linter shows the same)",
    "E302": "use only the keys of a design (name, description, heights or layers, temporary, "
            "entry); write aliased rows out",
    "E303": "the file was cut short: copy or export it again",
    "E304": "the file is damaged: export it again from the program that made it",
    "E305": "save the array as integers (numpy .astype(int)), 2-D heights or 3-D occupancy",
    "E306": "save the image as 8- or 16-bit grayscale, fully opaque",
    "E307": "export a single model, with MagicaVoxel 0.98 or later (version 150 or 200)",
    "E308": "in the termesc checkout run pip install -e '.[mesh]' or "
            "pip install -e '.[minecraft]', as the message says (make setup installs both)",
    "E309": "export the mesh again; keep referenced files beside it, or embed them",
    "E310": "give a mesh with faces that enclose a volume (not points or lines only)",
    "E311": "close the mesh's holes in the modeller, or try --repair; --body picks one body",
    "E312": "list the bodies with termesc info and name one of them with --body",
    "E313": "choose a larger --pitch (fewer voxels), or scale the model down",
    "E314": "choose a smaller --pitch, or check the model's up axis (--up)",
    "E315": "the file is damaged: save the schematic again from the game or editor",
    "E316": "save the schematic again with a current version of the editor",
    "E317": "save the schematic again: its palette and its block data disagree",
    "E318": "save the schematic again: its sizes do not match its block data",
    "E319": "export as a Sponge schematic (.schem), a Litematica file or a structure file",
    "E320": "the file may be a compression bomb: do not read it, or ask its author",
    "E321": "export the .binvox again (binvox writes `#binvox 1`, dim, translate, scale, data)",
    "E322": "export the .binvox again: its data and its dim disagree",
    "E401": "fix the JSON at the place given; a structpath is the file termesc compile writes",
    "E402": "compile the structure again rather than editing the structpath by hand",
    "E403": "verify the structpath against the structure it was compiled from, read with the "
            "reader options compile was given (--pitch, --repair...)",
    "E420": "do not load the file anywhere: ask its author for the plan graph pickled alone "
            "(pickle.dump(G, f) of a networkx.DiGraph)",
    "E421": "save the plan graph again with pickle.dump(G, f), protocol 2 or newer",
    "E422": "give every node an integer 'height' of 1 or more and 'start'/'exit' flags, one "
            "start, exits where no edge leaves, and 'prob' on every edge or on none",
    "E423": "the plan graph holds one build: convert a plan without temporary blocks or stages",
    "E424": "pip install '.[plans]' in a termesc checkout (it installs networkx)",
    "E430": "export a plan of kind path or graph; tables for staged plans are not written yet",
    "E431": "export the table again: termesc export PLAN --to robot -o FILE",
    "E432": "export the table with the termesc the robot program was written for, or teach "
            "the program the rule (docs/robots.md)",
    "E433": "run termesc verify on the plan to see why, and compile the design again",
    "E440": "record the run again: termesc simulate PLAN --record run.json",
    "E441": "record a run of this plan: termesc simulate PLAN --record run.json, then "
            "termesc render PLAN -o PLAN.html --replay run.json",
    "E501": "follow the reason: a height-1 perimeter site for the entry, steps of one block, "
            "temporary blocks (--staircase auto) for parts out of reach, or --mode graph",
    "E502": "where the reason is the time limit, raise --time-limit or choose --mode path or "
            "--mode graph to settle it; where it names a level, a part or a staircase, more "
            "time rarely helps: the limits of the planner are in docs/helped.md",
    "E503": "see the command's --help for the values the option takes",
    "E504": "pip install '.[dask]' in a termesc checkout (or use --executor local)",
    "E505": "check the scheduler address and that it runs; raise --connect-timeout on a slow "
            "network",
    "E506": "let --staircase auto place the staircase, or mark one removable along one path "
            "(rules R0-R3 in the staircases documentation)",
    "E507": "lower the parts out of reach, or give them a height-1 site of their own",
    "E508": "a staircase does not help a trench or a bad entry: change the heights there",
    "E530": "split the design, or compile it on a machine with more free memory",
    "E550": "give the structure a height-1 site on its outer perimeter (or a staircase for "
            "reach: --staircase auto)",
    "E551": "raise --time-limit, or change the heights at the level and part named",
    "E601": "join only 4-adjacent sites: compile the structure again",
    "E602": "give every site an edge: compile the structure again",
    "E603": "remove the cycle: edges must lead away from the entry",
    "E604": "start at a single height-1 site on the outer perimeter",
    "E605": "end every branch at a height-1 site on the outer perimeter",
    "E606": "make every site reachable from the entry along edges",
    "E607": "keep steps along edges to one block, or add temporary blocks between",
    "E608": "raise the site in the trench, or lower one of its high neighbours",
    "E609": "reorder the sites so that no block is pushed between two at its level",
    "E610": "the structpath can deadlock: compile the structure again",
    "E611": "compile the structure again: this structpath builds something else",
    "E612": "for kind path, list the sites in the order of the edges, each once",
    "E613": "run the command the hint names: --method confluence for the attachment orders "
            "(--method auto, the default, falls back to it by itself), fewer explicit robots "
            "(-k), or a larger --max-states",
    "E614": "lay the removal path through every temporary block once, between neighbours",
    "E615": "start and end the removal path at height 1 beside the ground, in steps of one",
    "E616": "keep the removal path's permanent heights within one step of each other",
    "E617": "order the removal path so that each temporary block is left on the way down",
    "E618": "make the build path end where removal cannot start early (or use "
            "--staircase auto)",
    "E619": "lower the drop on the removal path to one block",
    "E640": "compile the structure again: the stages must end at the permanent heights",
    "E641": "compile the structure again: a build stage only raises, a removal stage only "
            "lowers, and the marker stays at height 1 until the last stage",
    "E650": "compile again: a stage before a sweep must be a single path or a removal",
    "E651": "compile again, or make that switch a sweep: the route crosses a step that a later "
            "stage opens",
    "E652": "compile again, or make a switch inside the cycle a sweep",
    "E653": "make every switch between building and removal a sweep",
    "E654": ("start that stage at the marker, or only once every site of the plan stands at "
             "least 1 high (robots find other entries by walking round the whole footprint)"),
    "E655": ("compile the structure again; in a plan made by hand, take that path's blocks "
             "while its start is still joined to the marker's part (robots find a start by "
             "walking round that part), and clear the ground between them later"),
    "E660": "compile again, or make that switch a sweep: the two stages' routes meet head-on",
    "E661": "compile again, or make that switch a sweep: a robot of the other stage meets "
            "sites it would change",
    "E662": "compile again, or make that switch a sweep; the witness shows where it sticks",
    "E620": "choose a hand-over that stops builders at a half-removed staircase",
    "E621": "take only temporary blocks: check the staircase's marks against the target",
    "E622": "compile the staircase again: this removal does not end in the target",
    "E624": ("put the entry (the marker), or the exit, beside open ground: no two cells 3 or "
             "more high on opposite sides of it, and such ground on to the grid's edge "
             "(compile chooses such sites)"),
    "E623": ("compile the structure again; in a plan made by hand, end that removal path "
             "beside open ground (no two cells 3 or more high on opposite sides of it, and "
             "such ground on to the grid's edge), or take the blocks walling it in first"),
    "E700": "a bug in termesc: report it with the input file (TERMESC_DEBUG=1 shows a trace)",
}


#: No number termesc reads (heights, coordinates, counts, seeds) needs more digits than this; a
#: longer one is refused before it is converted (Python refuses more than 4,300 digits anyway).
MAX_NUMBER_DIGITS = 100


def excerpt(text: str, limit: int = 40) -> str:
    """``text`` quoted, cut to its first ``limit`` characters: a message never repeats a 1 MB
    token.

    >>> excerpt("abc"), excerpt("1" * 50, 10)
    ("'abc'", "'1111111111...' (50 characters)")
    """
    if len(text) <= limit:
        return repr(text)
    quoted = repr(text[:limit])
    return f"{quoted[:-1]}...{quoted[-1]} ({len(text):,} characters)"


def excerpt_value(value: object, limit: int = 60) -> str:
    """``repr(value)`` cut to ``limit`` characters (a list of a million heights, a long key).

    >>> excerpt_value([1] * 100, 12)
    '[1, 1, 1, 1,... (300 characters)'
    """
    text = repr(value)
    return text if len(text) <= limit else f"{text[:limit]}... ({len(text):,} characters)"


def number_too_long(digits: str) -> str:
    """The message for a number with more than :data:`MAX_NUMBER_DIGITS` digits.

    >>> number_too_long("12" * 100)
    'a number of 200 digits (1212121212...): no value termesc reads has more than 100'
    """
    body = digits.lstrip("+-")
    return (f"a number of {len(body):,} digits ({body[:10]}...): no value termesc reads has "
            f"more than {MAX_NUMBER_DIGITS}")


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
