"""Collar CSV files: one hole a row, with its id, collar easting / northing / elevation, length and more.

The standard library's ``csv`` module does the parsing (the delimiter, comma,
semicolon or tab, is detected from the first line); which column holds what
is :mod:`dp3_cp.io.columns`' business (header synonyms of Kirra, Surpac and
Deswik files, Kirra's headerless layouts, ``--columns`` maps by name or
number). Written here is the reading of the cells, reporting every bad cell as
``collars.csv: line 5, column "Easting": expected a number, got "abc"`` (lines
counted from 1), and the derived facts:

- the collar is the target (where the rig stands), coordinates kept as the
  doubles the file gives;
- the length is the length column, else the distance collar -> toe, else
  unknown (the instance's ``default_depth`` applies, and the import says so);
- dip (below horizontal) and bearing (clockwise from grid north) come from the
  collar and toe, else from dip / angle-from-vertical / bearing columns;
- diameter (mm), hole type and status are kept as given;
- a hole id twice is an error naming both lines.
"""
from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import Mapping, Sequence

from ..errors import InputError, Problem
from ..validate import describe
from .columns import COLUMNS, REQUIRED, by_header, by_position, parse_column_map
from .holes import Hole, dip_bearing, read_text, write_text

WRITE_COLUMNS: tuple[str, ...] = ("HoleID", "Easting", "Northing", "Elevation", "Depth")  #: the writer's header
_NUMERIC = ("Easting", "Northing", "Elevation", "Depth", "ToeEasting", "ToeNorthing", "ToeElevation", "Diameter",
            "Dip", "Angle", "Bearing")


def _is_number(cell: str) -> bool:
    try:
        return math.isfinite(float(cell))
    except ValueError:
        return False


def looks_like_header(row: list[str]) -> bool:
    """A first row is a header unless most of its cells are numbers (a data row of Kirra's layouts is)."""
    cells = [c.strip() for c in row if c.strip()]
    numbers = sum(_is_number(c) for c in cells)
    return numbers < max(2, len(cells) // 2)


def parse_collars(text: str, file: str, *, columns: Mapping[str, str] | None = None,
                  notes: list[str] | None = None) -> list[Hole]:
    """The holes of a collar CSV given as text; ``file`` names it in errors; what was recognised (the
    columns, the layout) is appended to ``notes``."""
    lines = text.splitlines(keepends=True)
    first = next((ln for ln in lines if ln.strip()), "")
    if not first:
        raise InputError(Problem(file, "", "expected a CSV file with a hole a row (and a header line such as "
                                           "HoleID, Easting, Northing, Elevation, Depth), got an empty file"))
    try:  # only the delimiter is taken from the first line; quoting is the usual (Excel) one
        delimiter = csv.Sniffer().sniff(first, delimiters=",;\t").delimiter
    except csv.Error:
        delimiter = ","  # one column only, or no delimiter found
    reader = csv.reader(io.StringIO(text), delimiter=delimiter)
    header: list[str] | None = None
    width = 0
    holes: list[Hole] = []
    problems: list[Problem] = []
    seen: dict[str, int] = {}
    index: dict[str, int] = {}
    try:
        for row in reader:
            line = reader.line_num
            if not any(c.strip() for c in row):
                continue
            if not index:
                width, first_line = len(row), f"line {line}"
                if looks_like_header(row):
                    first_line = "the header"
                    header = [c.strip() for c in row]
                    index, found = by_header(header, columns, file)
                    if notes is not None:
                        notes.append(f"{file}: columns " + ", ".join(found))
                    continue
                header = [f"column {k + 1}" for k in range(width)]
                index, layout = by_position(width, columns, file)
                if notes is not None:
                    notes.append(f"{file}: {layout}")
            where = f"line {line}"
            if len(row) != width:
                problems.append(Problem(file, where, f"expected {width} fields (as in {first_line}), got {len(row)}"))
                continue
            hole = _hole(row, index, header, where, file, problems)
            hid = row[index["HoleID"]].strip()
            if hid in seen:
                problems.append(Problem(file, where, f"duplicate hole id {describe(hid)} (also line {seen[hid]})"))
                continue
            if hid:
                seen[hid] = line
            if hole is not None:
                holes.append(hole)
    except csv.Error as exc:
        problems.append(Problem(file, f"line {reader.line_num}", f"not valid CSV: {exc}"))
    if not problems and not holes:
        problems.append(Problem(file, "", "expected at least one hole row, got none"))
    if problems:
        raise InputError(problems)
    return holes


def _hole(row: list[str], index: dict[str, int], header: list[str], where: str, file: str,
          problems: list[Problem]) -> Hole | None:
    """One hole from a data row, or None with the row's problems recorded."""
    n0 = len(problems)

    def label(col: str) -> str:
        return f'{where}, column "{header[index[col]]}"'

    hid = row[index["HoleID"]].strip()
    if not hid:
        problems.append(Problem(file, label("HoleID"), "expected a hole id, got an empty cell"))
    v: dict[str, float | None] = {}
    for col in _NUMERIC:
        raw = row[index[col]].strip() if col in index else ""
        if col not in index or (not raw and col not in REQUIRED):
            v[col] = None
            continue
        if not _is_number(raw):
            got = "an empty cell" if not raw else describe(raw)
            problems.append(Problem(file, label(col), f"expected a number, got {got}"))
            continue
        v[col] = float(raw)
        if col in ("Depth", "Diameter") and v[col] < 0:  # type: ignore[operator]
            problems.append(Problem(file, label(col), f"expected a {col.lower()} >= 0, got {raw}"))
    if len(problems) > n0:
        return None
    x, y, z = v["Easting"], v["Northing"], v["Elevation"]
    assert x is not None and y is not None
    depth, dip, bearing = v["Depth"], v["Dip"], v["Bearing"]
    toe = (v["ToeEasting"], v["ToeNorthing"], v["ToeElevation"])
    if None not in toe:
        collar = (x, y, z if z is not None else toe[2])
        if depth is None:
            depth = math.dist(collar, toe)  # type: ignore[arg-type]
        dip, bearing = dip_bearing(collar, toe)  # type: ignore[arg-type]
    else:
        if dip is not None:
            dip = abs(dip)  # Surpac and Deswik give downward holes a negative dip
        elif v["Angle"] is not None:
            dip = 90.0 - abs(v["Angle"])  # type: ignore[arg-type]
        if bearing is not None:
            bearing %= 360.0
    if dip is not None and dip > 90.0:
        problems.append(Problem(file, where, f"expected a dip of at most 90 degrees, got {dip:g}"))
        return None

    def text(col: str) -> str | None:
        return (row[index[col]].strip() or None) if col in index else None

    return Hole(hid, x, y, z, depth, where, diameter_mm=v["Diameter"] or None, type=text("Type"),
                status=text("Status"), dip_deg=dip, bearing_deg=bearing)


def read_collars(path: str | Path, *, columns: Mapping[str, str] | None = None,
                 notes: list[str] | None = None) -> list[Hole]:
    """The holes of a collar CSV file (see :func:`parse_collars`)."""
    return parse_collars(read_text(path), Path(path).name, columns=columns, notes=notes)


def collars_document(holes: Sequence[Hole], *, elevation: float = 0.0) -> str:
    """CSV text with the columns HoleID, Easting, Northing, Elevation, Depth (m)."""
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(WRITE_COLUMNS)
    for h in holes:
        z = elevation if h.z is None else h.z
        w.writerow([h.id, repr(float(h.x)), repr(float(h.y)), repr(float(z)), repr(float(h.depth or 0.0))])
    return out.getvalue()


def write_collars(holes: Sequence[Hole], path: str | Path, *, overwrite: bool = False,
                  elevation: float = 0.0) -> Path:
    """Write a collar CSV; refuses to replace a file unless ``overwrite``."""
    return write_text(collars_document(holes, elevation=elevation), path, overwrite=overwrite)


__all__ = ["COLUMNS", "WRITE_COLUMNS", "collars_document", "looks_like_header", "parse_collars",
           "parse_column_map", "read_collars", "write_collars"]
