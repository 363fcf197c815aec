"""Reading the JSON documents tilebots exchanges (plans, schedules): the parsing, the field
checks and the one-line errors that say where (``file:line:col`` or the JSON path) and what.

Each format passes its own error class, so callers catch ``PlanFormatError`` or
``ScheduleFormatError`` and never a bare ``ValueError`` from here.
"""

from __future__ import annotations

import json
import os
import re
from itertools import accumulate
from typing import Any

from tilebots.maps.limits import MAX_DOCUMENT_BYTES, MAX_NESTING, decode_utf8, read_input
from tilebots.maps.tilemap import Cell


def shown(value: Any, limit: int = 60) -> str:
    """A value as it appears in an error message, cut to ``limit`` characters."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _reject_constant(name: str) -> None:
    raise ValueError(f"{name} is not allowed")


class _DuplicateKey(ValueError):
    pass


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    # json.loads keeps the last of repeated keys; a document that says two things is refused.
    result = dict(pairs)
    if len(result) != len(pairs):
        seen: set[str] = set()
        for key, _ in pairs:
            if key in seen:
                raise _DuplicateKey(f"duplicate key {shown(key)} in an object")
            seen.add(key)
    return result


_STRING_BYTES = re.compile(rb'"[^"\\]*(?:\\.[^"\\]*)*"', re.DOTALL)
_STRING_TEXT = re.compile(r'"[^"\\]*(?:\\.[^"\\]*)*"', re.DOTALL)
_NOT_BRACKETS = bytes(b for b in range(256) if b not in b"[]{}")
_NOT_BRACKET_TEXT = re.compile(r"[^\[\]{}]+")
_DEPTH_STEP = {ord("["): 1, ord("{"): 1, ord("]"): -1, ord("}"): -1}
_DEPTH_STEP_TEXT = {chr(k): v for k, v in _DEPTH_STEP.items()}


def nesting(data: bytes | str) -> int:
    """How deep the arrays and objects of the JSON ``data`` nest, by a flat scan (no parse,
    so no recursion on untrusted input): strings dropped, brackets counted. Malformed JSON
    gets the depth its brackets reach, so a run of openers is caught before a parser
    recurses into it. The one measure for documents, journals and network payloads."""
    if isinstance(data, bytes):
        brackets = _STRING_BYTES.sub(b"", data).translate(None, _NOT_BRACKETS)
        return max(accumulate(_DEPTH_STEP[b] for b in brackets), default=0)
    brackets_text = _NOT_BRACKET_TEXT.sub("", _STRING_TEXT.sub("", data))
    return max(accumulate(_DEPTH_STEP_TEXT[c] for c in brackets_text), default=0)


def nesting_exceeds(text: str) -> bool:
    """Whether ``text`` nests arrays and objects deeper than :data:`MAX_NESTING`."""
    return nesting(text) > MAX_NESTING


def parse_document(text: str, source: str, error: type[ValueError]) -> Any:
    """The JSON value of ``text``; NaN and Infinity are refused, as JSON has neither, and so
    is an object with a repeated key, and nesting deeper than :data:`MAX_NESTING` (checked
    before parsing)."""
    if nesting_exceeds(text):
        raise error(f"{source}: not valid JSON (nested deeper than {MAX_NESTING} levels)")
    try:
        return json.loads(text, parse_constant=_reject_constant, object_pairs_hook=_unique_keys)
    except json.JSONDecodeError as failure:
        raise error(
            f"{source}:{failure.lineno}:{failure.colno}: not valid JSON ({failure.msg})"
        ) from None
    except ValueError as failure:
        raise error(f"{source}: not valid JSON ({failure})") from None
    except RecursionError:
        raise error(f"{source}:1:1: not valid JSON (nested too deeply)") from None


def read_document(path: str | os.PathLike[str], kind: str, error: type[ValueError]) -> Any:
    """Read (at most :data:`MAX_DOCUMENT_BYTES`) and parse the JSON file of a ``kind``
    ("plan", "schedule") document."""
    raw = read_input(path, kind, MAX_DOCUMENT_BYTES, error)
    return document_from_bytes(raw, str(path), error)


def document_from_bytes(raw: bytes, source: str, error: type[ValueError]) -> Any:
    """Decode (UTF-8, an optional byte-order mark) and parse a JSON document."""
    return parse_document(decode_utf8(raw, source, error), source, error)


def expect_format(data: Any, expected: str, source: str, error: type[ValueError]) -> dict:
    """``data`` as a JSON object whose ``format`` is ``expected``."""
    if not isinstance(data, dict):
        raise error(f"{source}: expected a JSON object, found {type(data).__name__}")
    found = data.get("format")
    if found != expected:
        raise error(f"{source}: format: expected {expected!r}, found {shown(found)}")
    return data


def cell_field(value: Any, where: str, error: type[ValueError]) -> Cell:
    if isinstance(value, list) and len(value) == 2 and all(is_int(v) for v in value):
        return (value[0], value[1])
    raise error(f"{where}: expected a cell [row, col] of two integers, found {shown(value)}")


RUN_ID_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")
"""A run id: it names a Rerun recording and is a Zenoh key chunk, so no ``/``, ``*``, ``$``."""
RUN_ID_RULE = "1-64 letters, digits, '_', '.' or '-', starting with a letter or digit"


def is_run_id(value: Any) -> bool:
    """The run-id rule (docs/formats.md), the one check of every run id that enters: options,
    plan and schedule files, journals."""
    return isinstance(value, str) and RUN_ID_PATTERN.fullmatch(value) is not None


def check_run_id(value: Any, where: str, error: type[ValueError]) -> str:
    """``value`` if it is a run id, else ``error`` saying ``where`` and what was found."""
    if not is_run_id(value):
        raise error(f"{where}: expected {RUN_ID_RULE}, found {shown(value)}")
    return value


def run_id_field(data: dict, source: str, error: type[ValueError]) -> str | None:
    """The optional ``run_id`` of a plan or schedule document."""
    value = data.get("run_id")
    return None if value is None else check_run_id(value, f"{source}: run_id", error)
