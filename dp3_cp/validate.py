"""Reading JSON input with every problem reported by key path; writing JSON safely.

No validation library is in the project's stack (the JSON Schema files in
``dp3_cp/schemas`` are for other tools), and the loaders must report *every*
problem at once, with the file, the key path and what was expected, in the
form ``bench76.json: targets[12].x: expected a number, got "12,5"``. This
small reader does that: each accessor records a :class:`Problem` and returns
a placeholder instead of raising, and :meth:`Reader.raise_if_problems` raises
one :class:`InputError` listing them all.
"""
from __future__ import annotations

import difflib
import json
import math
from pathlib import Path
from typing import Any, Iterable

from .errors import InputError, OutputExistsError, Problem

_MISSING = object()


def describe(value: Any) -> str:
    """A short rendering of a JSON value for error messages."""
    if isinstance(value, str):
        text = json.dumps(value)
        return text if len(text) <= 40 else text[:37] + '..."'
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, list):
        return f"a list of {len(value)}"
    if isinstance(value, dict):
        return "an object"
    return type(value).__name__


def nearest(word: str, choices: Iterable[str]) -> str | None:
    """The choice closest to ``word`` (difflib similarity, case ignored), or None when none is close."""
    options = list(choices)
    lowered = {c.lower(): c for c in options}
    if word.lower() in lowered:
        return lowered[word.lower()]
    hits = difflib.get_close_matches(word.lower(), list(lowered), n=1, cutoff=0.6)
    return lowered[hits[0]] if hits else None


def unknown_key_message(key: str, valid: Iterable[str]) -> str:
    """``unknown key; did you mean "depth"?`` or ``unknown key; expected one of a, b``."""
    options = list(valid)
    near = nearest(key, options)
    if near is not None:
        return f"unknown key; did you mean {json.dumps(near)}?"
    return f"unknown key; expected one of {', '.join(options)}"


def key_path(base: str, key: str | int) -> str:
    """Join a key path: ``targets`` + 3 -> ``targets[3]``, + ``x`` -> ``targets[3].x``."""
    if isinstance(key, int):
        return f"{base}[{key}]"
    return f"{base}.{key}" if base else key


def read_json(path: str | Path) -> Any:
    """Parse a JSON file, or raise :class:`InputError` naming the file and the line."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(Problem(str(path), "", "file not found")) from None
    except IsADirectoryError:
        raise InputError(Problem(str(path), "", "expected a file, got a directory")) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(Problem(str(path), "", f"cannot read: {exc}")) from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(
            Problem(str(path), "", f"not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})")
        ) from None


def write_json(doc: Any, path: str | Path, *, overwrite: bool = False, indent: int | None = 1) -> None:
    """Write JSON to ``path`` (via a temporary file); refuse to replace a file unless ``overwrite``."""
    p = Path(path)
    if p.exists() and not overwrite:
        raise OutputExistsError(str(p))
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = p.with_name(p.name + ".tmp")
    text = json.dumps(doc, indent=indent) if indent is not None else json.dumps(doc, separators=(",", ":"))
    tmp.write_text(text + "\n", encoding="utf-8")
    tmp.replace(p)


class Reader:
    """Collects problems while values are read from a parsed JSON document."""

    def __init__(self, file: str):
        self.file = file
        self.problems: list[Problem] = []

    def problem(self, path: str, message: str) -> None:
        """Record one problem at ``path``."""
        self.problems.append(Problem(self.file, path, message))

    def raise_if_problems(self) -> None:
        """Raise one :class:`InputError` listing every problem recorded so far."""
        if self.problems:
            raise InputError(list(self.problems))

    def known(self, obj: Any, path: str, keys: Iterable[str]) -> None:
        """Record a problem for every key of ``obj`` not in ``keys``, naming the nearest valid key."""
        if not isinstance(obj, dict):
            return
        valid = tuple(keys)
        for key in obj:
            if key not in valid:
                self.problem(key_path(path, str(key)), unknown_key_message(str(key), valid))

    # -- typed accessors -------------------------------------------------------------
    def get(self, obj: Any, key: str, path: str, *, required: bool = True) -> Any:
        """``obj[key]`` or the missing marker (with a problem when required)."""
        if not isinstance(obj, dict):
            return _MISSING
        if key not in obj:
            if required:
                self.problem(key_path(path, key), "missing required key")
            return _MISSING
        return obj[key]

    def object(self, value: Any, path: str) -> dict | None:
        if value is _MISSING:
            return None
        if not isinstance(value, dict):
            self.problem(path, f"expected an object, got {describe(value)}")
            return None
        return value

    def list(self, value: Any, path: str) -> list | None:
        if value is _MISSING:
            return None
        if not isinstance(value, list):
            self.problem(path, f"expected a list, got {describe(value)}")
            return None
        return value

    def string(self, value: Any, path: str, default: str | None = None) -> str | None:
        if value is _MISSING:
            return default
        if not isinstance(value, str):
            self.problem(path, f"expected a string, got {describe(value)}")
            return default
        return value

    def number(
        self,
        value: Any,
        path: str,
        default: float | None = None,
        *,
        minimum: float | None = None,
        positive: bool = False,
    ) -> float | None:
        """A finite JSON number (not a bool), optionally ``>= minimum`` or ``> 0``."""
        if value is _MISSING:
            return default
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            self.problem(path, f"expected a number, got {describe(value)}")
            return default
        if positive and value <= 0:
            self.problem(path, f"expected a positive number, got {describe(value)}")
            return default
        if minimum is not None and value < minimum:
            self.problem(path, f"expected a number >= {minimum:g}, got {describe(value)}")
            return default
        return float(value)

    def integer(self, value: Any, path: str, default: int | None = None, *, minimum: int | None = None) -> int | None:
        if value is _MISSING:
            return default
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                value = int(value)
            else:
                self.problem(path, f"expected a whole number, got {describe(value)}")
                return default
        if minimum is not None and value < minimum:
            self.problem(path, f"expected a whole number >= {minimum}, got {describe(value)}")
            return default
        return int(value)

    def boolean(self, value: Any, path: str, default: bool = False) -> bool:
        if value is _MISSING:
            return default
        if not isinstance(value, bool):
            self.problem(path, f"expected true or false, got {describe(value)}")
            return default
        return value

    def point(self, value: Any, path: str) -> tuple[float, float] | None:
        """An ``[x, y]`` pair of numbers."""
        if not isinstance(value, list) or len(value) != 2:
            self.problem(path, f"expected a point [x, y], got {describe(value)}")
            return None
        x = self.number(value[0], key_path(path, 0))
        y = self.number(value[1], key_path(path, 1))
        return None if x is None or y is None else (x, y)

    def format_tag(self, doc: dict, expected: str) -> None:
        """Check the ``format`` key against ``expected``."""
        tag = self.get(doc, "format", "")
        if tag is _MISSING:
            return
        if tag != expected:
            self.problem("format", f"expected {json.dumps(expected)}, got {describe(tag)}")

    @staticmethod
    def present(value: Any) -> bool:
        """Whether an accessor result is a real value (not the missing marker)."""
        return value is not _MISSING


def schema(name: str) -> dict:
    """The bundled JSON Schema of a format: ``"dp3-rig-1"``, ``"dp3-instance-1"`` or ``"dp3-plan-1"``."""
    from importlib.resources import files

    return json.loads(files("dp3_cp").joinpath("schemas", f"{name}.json").read_text(encoding="utf-8"))
