"""Collar CSV files: one hole a row, with its id, collar easting / northing / elevation and depth.

The standard library's ``csv`` module does the parsing (the delimiter, comma,
semicolon or tab, is detected from the header line); written here is only the
matching of header names and the reporting of every bad cell as
``collars.csv: line 5, column "Easting": expected a number, got "abc"`` (lines
counted from 1, the header being line 1).

Columns (header names matched case-insensitively, surrounding spaces ignored):
``HoleID``, ``Easting``, ``Northing``, ``Depth`` are required; ``Elevation`` is
read when present (the planner does not need it; writers pass it on). Other
names can be mapped, ``columns={"HoleID": "Name", "Easting": "X"}``
(``--columns HoleID=Name,Easting=X``). Other columns are ignored.
"""
from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import Mapping, Sequence

from ..errors import InputError, Problem
from ..validate import describe
from .holes import Hole, read_text, write_text

COLUMNS: tuple[str, ...] = ("HoleID", "Easting", "Northing", "Elevation", "Depth")  #: canonical names
REQUIRED: tuple[str, ...] = ("HoleID", "Easting", "Northing", "Depth")


def parse_column_map(text: str) -> dict[str, str]:
    """``"HoleID=Name,Easting=X"`` -> ``{"HoleID": "Name", "Easting": "X"}`` (canonical -> file header)."""
    out: dict[str, str] = {}
    canon = {c.lower(): c for c in COLUMNS}
    for item in (s.strip() for s in text.split(",")):
        if not item:
            continue
        key, sep, value = item.partition("=")
        key, value = key.strip(), value.strip()
        if not sep or not value:
            raise InputError(Problem("", "--columns", f"expected NAME=HEADER pairs separated by commas "
                                                      f"(e.g. HoleID=Name,Easting=X), got {describe(item)}"))
        if key.lower() not in canon:
            raise InputError(Problem("", "--columns", f"expected one of {', '.join(COLUMNS)} before '=', "
                                                      f"got {describe(key)}"))
        out[canon[key.lower()]] = value
    return out


def _header_index(header: list[str], columns: Mapping[str, str] | None, file: str) -> dict[str, int]:
    """Canonical column -> index in the header; InputError naming missing columns and the ones found."""
    mapping = {c: c for c in COLUMNS}
    canon = {c.lower(): c for c in COLUMNS}
    for key, value in (columns or {}).items():
        if key.lower() not in canon:
            raise InputError(Problem(file, "columns", f"expected one of {', '.join(COLUMNS)}, got {describe(key)}"))
        mapping[canon[key.lower()]] = value
    found = [h.strip() for h in header]
    lowered = [h.lower() for h in found]
    index: dict[str, int] = {}
    problems: list[Problem] = []
    for col in COLUMNS:
        name = mapping[col].strip().lower()
        hits = [k for k, h in enumerate(lowered) if h == name]
        label = col if mapping[col] == col else f"{col} (as {mapping[col]!r})"
        if len(hits) > 1:
            problems.append(Problem(file, "line 1", f"column {label} appears {len(hits)} times"))
        elif hits:
            index[col] = hits[0]
        elif col in REQUIRED:
            problems.append(Problem(file, "line 1", f"missing column {label}; columns found: "
                                                     f"{', '.join(repr(h) for h in found) or 'none'}"))
    if problems:
        raise InputError(problems)
    return index


def parse_collars(text: str, file: str, *, columns: Mapping[str, str] | None = None) -> list[Hole]:
    """The holes of a collar CSV given as text; ``file`` names it in errors."""
    lines = text.splitlines(keepends=True)
    first = next((ln for ln in lines if ln.strip()), "")
    if not first:
        raise InputError(Problem(file, "", "expected a CSV header line (HoleID, Easting, Northing, Depth, "
                                           "Elevation), got an empty file"))
    try:  # only the delimiter is taken from the header line; quoting is the usual (Excel) one
        delimiter = csv.Sniffer().sniff(first, delimiters=",;\t").delimiter
    except csv.Error:
        delimiter = ","  # one column only, or no delimiter found
    reader = csv.reader(io.StringIO(text), delimiter=delimiter)
    header: list[str] | None = None
    holes: list[Hole] = []
    problems: list[Problem] = []
    seen: dict[str, int] = {}
    index: dict[str, int] = {}
    try:
        for row in reader:
            line = reader.line_num
            if not any(c.strip() for c in row):
                continue
            if header is None:
                header = row
                index = _header_index(header, columns, file)
                continue
            where = f"line {line}"
            if len(row) != len(header):
                problems.append(Problem(file, where, f"expected {len(header)} fields (as in the header), "
                                                     f"got {len(row)}"))
                continue
            hid = row[index["HoleID"]].strip()
            bad = False
            if not hid:
                problems.append(Problem(file, f'{where}, column "{header[index["HoleID"]].strip()}"',
                                        "expected a hole id, got an empty cell"))
                bad = True
            values: dict[str, float | None] = {}
            for col in ("Easting", "Northing", "Elevation", "Depth"):
                if col not in index:
                    values[col] = None
                    continue
                raw = row[index[col]].strip()
                label = f'{where}, column "{header[index[col]].strip()}"'
                try:
                    v = float(raw)
                    if not math.isfinite(v):
                        raise ValueError
                except ValueError:
                    problems.append(Problem(file, label, f"expected a number, got {describe(raw)}"))
                    bad = True
                    continue
                if col == "Depth" and v < 0:
                    problems.append(Problem(file, label, f"expected a depth >= 0, got {raw}"))
                    bad = True
                    continue
                values[col] = v
            if hid and hid in seen:
                problems.append(Problem(file, where, f"duplicate hole id {describe(hid)} (also line {seen[hid]})"))
                continue
            if hid:
                seen[hid] = line
            east, north, depth = values.get("Easting"), values.get("Northing"), values.get("Depth")
            if not bad and east is not None and north is not None and depth is not None:
                holes.append(Hole(hid, east, north, values.get("Elevation"), depth, where))
    except csv.Error as exc:
        problems.append(Problem(file, f"line {reader.line_num}", f"not valid CSV: {exc}"))
    if not problems and not holes:
        problems.append(Problem(file, "", "expected at least one hole row after the header, got none"))
    if problems:
        raise InputError(problems)
    return holes


def read_collars(path: str | Path, *, columns: Mapping[str, str] | None = None) -> list[Hole]:
    """The holes of a collar CSV file (see :func:`parse_collars`)."""
    return parse_collars(read_text(path), Path(path).name, columns=columns)


def collars_document(holes: Sequence[Hole], *, elevation: float = 0.0) -> str:
    """CSV text with the columns HoleID, Easting, Northing, Elevation, Depth (m)."""
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(COLUMNS)
    for h in holes:
        z = elevation if h.z is None else h.z
        w.writerow([h.id, repr(float(h.x)), repr(float(h.y)), repr(float(z)), repr(float(h.depth))])
    return out.getvalue()


def write_collars(holes: Sequence[Hole], path: str | Path, *, overwrite: bool = False,
                  elevation: float = 0.0) -> Path:
    """Write a collar CSV; refuses to replace a file unless ``overwrite``."""
    return write_text(collars_document(holes, elevation=elevation), path, overwrite=overwrite)
