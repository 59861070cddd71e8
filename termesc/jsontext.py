"""JSON text read safely, for design files and structpath files alike: numbers too long to
convert and nesting too deep to parse become located input errors, and places in the text are
found from a JSON path.

>>> loads('{"a": [1, 2]}', path="a.json", syntax_code="E301")
{'a': [1, 2]}
>>> try:
...     loads('{"a": [1, ' + "7" * 5000 + ']}', path="a.json", syntax_code="E301")
... except InputError as err:
...     print(err.render()[:50])
a.json:1:11: error[E109]: a number of 5,000 digits
"""

from __future__ import annotations

import json
import re
import sys
from collections.abc import Callable, Sequence
from typing import Any

from termesc.errors import MAX_NUMBER_DIGITS, InputError, number_too_long

#: No design or structpath nests deeper than this; deeper text is refused where it gets deeper.
MAX_DEPTH = 64


def line_col(text: str, pos: int) -> tuple[int, int]:
    """1-based line and column of character ``pos`` of ``text``.

    >>> line_col("ab\\ncd", 4)
    (2, 2)
    """
    return text.count("\n", 0, pos) + 1, pos - (text.rfind("\n", 0, pos) + 1) + 1


def long_number(text: str, min_digits: int = MAX_NUMBER_DIGITS + 1
                ) -> tuple[str, int] | None:
    """The first integer of at least ``min_digits`` digits in JSON ``text`` (outside strings),
    and where it starts.

    >>> long_number('{"a1111": 22222}', 4)
    ('22222', 10)
    """
    # a string is skipped whole, so that digits inside one are not taken for a number; an
    # integer is a run of digits not followed by a fraction or an exponent
    pattern = r'"(?:[^"\\]|\\.)*"|-?\d{' + str(min_digits) + r',}(?![.eE\d])'
    for match in re.finditer(pattern, text):
        if not match.group().startswith('"'):
            return match.group(), match.start()
    return None


def deep_nesting_place(text: str, limit: int = MAX_DEPTH) -> tuple[int | None, int | None]:
    """Where the brackets of ``text`` (outside strings) first nest deeper than ``limit``.

    >>> deep_nesting_place("[[[[1]]]]", 3)
    (1, 4)
    """
    depth = 0
    for match in re.finditer(r'"(?:[^"\\]|\\.)*"|[\[{]|[\]}]', text):
        token = match.group()
        if token in "[{":
            depth += 1
            if depth > limit:
                return line_col(text, match.start())
        elif token in "]}":
            depth -= 1
    return None, None


def loads(text: str, *, path: str | None, syntax_code: str,
          object_pairs_hook: Callable[[list[tuple[str, Any]]], Any] | None = None) -> Any:
    """``json.loads`` of ``text``, with a located E109 for an integer too long for Python to
    convert (4,300 digits) and a located ``syntax_code`` error for nesting too deep to parse.

    Other errors (``json.JSONDecodeError``, and what ``object_pairs_hook`` raises) are the
    caller's to word.
    """
    try:
        return json.loads(text, object_pairs_hook=object_pairs_hook)
    except json.JSONDecodeError:
        raise
    except ValueError:
        # Python's own limit on converting digits to an integer (not a syntax error: the C
        # parser has no place to give), checked after parsing so that no hook slows it down
        limit = sys.get_int_max_str_digits()
        found = long_number(text, limit + 1) if limit else None
        if found is None:
            raise
        at_line, at_col = line_col(text, found[1])
        raise InputError("E109", number_too_long(found[0]), path=path, line=at_line,
                         col=at_col) from None
    except RecursionError:
        deep_line, deep_col = deep_nesting_place(text)
        raise InputError(syntax_code, f"not valid JSON: nested more than {MAX_DEPTH} deep; "
                         "no design or structpath nests that deep", path=path, line=deep_line,
                         col=deep_col) from None


def locate(text: str, pointer_parts: Sequence[str | int],
           at_key: bool = False) -> tuple[int, int] | None:
    """Line and column (1-based) of the JSON value that ``pointer_parts`` names in ``text``
    (with ``at_key``, of the key naming it in its object).

    >>> locate('{"a": [1,\\n 2]}', ["a", 1]), locate('{"a": 1, "b": 2}', ["b"], at_key=True)
    ((2, 2), (1, 10))
    """
    decoder = json.JSONDecoder()
    ws = " \t\n\r"
    pos = 0
    try:
        for depth, part in enumerate(pointer_parts):
            while text[pos] in ws:
                pos += 1
            opener = text[pos]
            pos += 1
            index = 0
            while True:
                while text[pos] in ws:
                    pos += 1
                if text[pos] in "]}":
                    return None
                key: Any = index
                key_at = pos
                if opener == "{":
                    key, pos = decoder.raw_decode(text, pos)
                    while text[pos] in ws:
                        pos += 1
                    pos += 1  # the colon
                    while text[pos] in ws:
                        pos += 1
                if key == part:
                    if at_key and opener == "{" and depth == len(pointer_parts) - 1:
                        return line_col(text, key_at)
                    break
                _, pos = decoder.raw_decode(text, pos)
                while text[pos] in ws:
                    pos += 1
                pos += 1  # the comma
                index += 1
        while text[pos] in ws:
            pos += 1
    except (IndexError, ValueError, RecursionError):
        return None
    return line_col(text, pos)
