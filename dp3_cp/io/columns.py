"""Which column of a collar CSV holds what: header synonyms, Kirra's headerless layouts, ``--columns`` maps.

Mine software names the same column many ways (``Hole Name``, ``HoleID``,
``BHID``; ``Collar X``, ``Start X``, ``Easting``, ``startXLocation``; ``Drill
Length``, ``Depth``, ...). A header cell is matched after *normalising* it:
lower case, only letters and digits kept (``"Collar X (m)"`` -> ``collarxm``),
against the synonyms of each canonical column below, in priority order (so a
file with both ``Hole ID`` and ``Name`` takes ``Hole ID``). The synonym lists
come from the headers Kirra, Surpac and Deswik write (Kirra2D's
BlastHoleCSVParser / Writer were read for its names and layouts; nothing is
copied). Written by hand because it is a table look-up, not an algorithm.

Headerless files are read by their number of columns, as Kirra writes them
(column numbers 1-based):

====== ============================================================================
cols   layout
====== ============================================================================
4      id, collar x, y, z (no length: the instance's default depth)
7      id, collar x, y, z, toe x, y, z
9      the 7, diameter (mm), type
12     the 9, from-hole, delay, colour
14     blast name, entity type, id, collar x, y, z, toe x, y, z, diameter, type, ...
29-35  Kirra's long layouts: as 14 for the first 9 columns, diameter 16, type 17
====== ============================================================================

Any other file is mapped with ``--columns HoleID=2,Easting=4,...`` (numbers)
or ``--columns HoleID=Name,...`` (header names).
"""
from __future__ import annotations

import re
from typing import Mapping

from ..errors import InputError, Problem
from ..validate import describe, nearest

#: canonical columns, in the order the writer uses for the first five
COLUMNS: tuple[str, ...] = ("HoleID", "Easting", "Northing", "Elevation", "Depth", "ToeEasting", "ToeNorthing",
                            "ToeElevation", "Diameter", "Type", "Status", "Dip", "Angle", "Bearing")
REQUIRED: tuple[str, ...] = ("HoleID", "Easting", "Northing")

#: normalised header names of each column, best first
SYNONYMS: dict[str, tuple[str, ...]] = {
    "HoleID": ("holeid", "holename", "hole", "holeno", "holenumber", "bhid", "name", "id", "pointname", "point"),
    "Easting": ("easting", "collareasting", "collareast", "collarx", "startx", "startxlocation", "xcollar",
                "collarxm", "eastingm", "east", "x", "xm"),
    "Northing": ("northing", "collarnorthing", "collarnorth", "collary", "starty", "startylocation", "ycollar",
                 "collarym", "northingm", "north", "y", "ym"),
    "Elevation": ("elevation", "collarelevation", "collarelev", "collarrl", "collarz", "startz", "startzlocation",
                  "zcollar", "collarzm", "elevationm", "elev", "rl", "z", "zm"),
    "Depth": ("depth", "length", "drilllength", "holelength", "holedepth", "drilldepth", "designlength",
              "plannedlength", "planlength", "totaldepth", "totallength", "holelengthcalculated", "depthm",
              "lengthm", "drilllengthm", "len"),
    "ToeEasting": ("toeeasting", "toeeast", "toex", "endx", "endxlocation", "xtoe", "toexm"),
    "ToeNorthing": ("toenorthing", "toenorth", "toey", "endy", "endylocation", "ytoe", "toeym"),
    "ToeElevation": ("toeelevation", "toeelev", "toerl", "toez", "endz", "endzlocation", "ztoe", "toezm"),
    "Diameter": ("diameter", "diametermm", "holediameter", "holediametermm", "bitdiameter", "drillbitdia",
                 "bitdia", "holedia", "dia", "diam"),
    "Type": ("holetype", "typeofhole", "type"),
    "Status": ("holestatus", "extendedholestatus", "drillstatus", "status"),
    "Dip": ("dip", "holedip", "dipdeg", "inclination"),
    "Angle": ("holeangle", "angle", "anglefromvertical"),
    "Bearing": ("bearing", "holebearing", "azimuth", "azi", "az", "bearingdeg", "azimuthdeg"),
}

#: Kirra's headerless layouts: number of columns -> canonical column -> 0-based index
_LONG = {"HoleID": 2, "Easting": 3, "Northing": 4, "Elevation": 5, "ToeEasting": 6, "ToeNorthing": 7,
         "ToeElevation": 8, "Diameter": 15, "Type": 16}
_SEVEN = {"HoleID": 0, "Easting": 1, "Northing": 2, "Elevation": 3, "ToeEasting": 4, "ToeNorthing": 5,
          "ToeElevation": 6}
LAYOUTS: dict[int, dict[str, int]] = {
    4: {"HoleID": 0, "Easting": 1, "Northing": 2, "Elevation": 3},
    7: _SEVEN,
    9: {**_SEVEN, "Diameter": 7, "Type": 8},
    12: {**_SEVEN, "Diameter": 7, "Type": 8},
    14: {**{k: v for k, v in _LONG.items() if k not in ("Diameter", "Type")}, "Diameter": 9, "Type": 10},
    **{n: _LONG for n in range(29, 36)},
}


def normalise(name: str) -> str:
    """A header cell reduced to lower-case letters and digits: ``"Collar X (m)"`` -> ``"collarxm"``."""
    return re.sub(r"[^a-z0-9]", "", name.lower())


def canonical(key: str, where: str) -> str:
    """The canonical column ``key`` names (case ignored), or InputError naming the nearest one."""
    canon = {c.lower(): c for c in COLUMNS}
    if key.lower() in canon:
        return canon[key.lower()]
    near = nearest(key, COLUMNS)
    hint = f"did you mean {near}? " if near else ""
    raise InputError(Problem("", where, f"unknown column {describe(key)}; {hint}expected one of {', '.join(COLUMNS)}"))


def parse_column_map(text: str) -> dict[str, str]:
    """``"HoleID=Name,Easting=4"`` -> ``{"HoleID": "Name", "Easting": "4"}`` (canonical -> header name or
    1-based column number)."""
    out: dict[str, str] = {}
    for item in (s.strip() for s in text.split(",")):
        if not item:
            continue
        key, sep, value = item.partition("=")
        key, value = key.strip(), value.strip()
        if not sep or not value:
            raise InputError(Problem("", "--columns", f"expected NAME=HEADER or NAME=COLUMN-NUMBER pairs separated "
                                                      f"by commas (e.g. HoleID=Name,Easting=4), got {describe(item)}"))
        out[canonical(key, "--columns")] = value
    return out


def by_header(header: list[str], columns: Mapping[str, str] | None, file: str) -> tuple[dict[str, int], list[str]]:
    """Canonical column -> 0-based index from a header row (``columns`` first, then the synonyms), and notes
    saying which header each recognised column came from. InputError naming missing or doubled columns."""
    found = [h.strip() for h in header]
    norm = [normalise(h) for h in found]
    index: dict[str, int] = {}
    problems: list[Problem] = []
    given = {canonical(k, "--columns"): v for k, v in (columns or {}).items()}
    for col, value in given.items():
        if value.isdigit():
            k = int(value) - 1
            if not 0 <= k < len(found):
                problems.append(Problem(file, "--columns", f"{col}={value}: the file has columns 1 to {len(found)}"))
            else:
                index[col] = k
            continue
        hits = [k for k, h in enumerate(norm) if h == normalise(value)]
        if len(hits) == 1:
            index[col] = hits[0]
        else:
            what = f"column {col} (as {value!r})"
            problems.append(Problem(file, "line 1", f"{what} appears {len(hits)} times" if hits else
                                    f"missing {what}; columns found: {', '.join(repr(h) for h in found) or 'none'}"))
    taken = set(index.values())
    for col in COLUMNS:
        if col in index or col in given:
            continue
        for syn in SYNONYMS[col]:
            hits = [k for k, h in enumerate(norm) if h == syn and k not in taken]
            if len(hits) > 1:
                problems.append(Problem(file, "line 1", f"column {col}: {found[hits[0]]!r} appears {len(hits)} times"))
                break
            if hits:
                index[col] = hits[0]
                taken.add(hits[0])
                break
    for col in REQUIRED:
        if col not in index and col not in given:
            problems.append(Problem(file, "line 1", (
                f"missing column {col} (a header such as {', '.join(repr(s) for s in SYNONYMS[col][:3])}); "
                f"columns found: {', '.join(repr(h) for h in found) or 'none'}; map it with --columns {col}=NAME")))
    if problems:
        raise InputError(problems)
    notes = [f"{col} <- {found[k]!r}" for col, k in sorted(index.items(), key=lambda kv: kv[1])]
    return index, notes


def by_position(n_columns: int, columns: Mapping[str, str] | None, file: str) -> tuple[dict[str, int], str]:
    """Canonical column -> 0-based index of a headerless file: ``columns`` (1-based numbers) or Kirra's
    layout for ``n_columns``; and a note naming the layout used."""
    if columns:
        index: dict[str, int] = dict(LAYOUTS.get(n_columns, {}))  # a Kirra layout, overridden column by column
        for key, value in columns.items():
            col = canonical(key, "--columns")
            if not value.isdigit() or not 1 <= int(value) <= n_columns:
                raise InputError(Problem(file, "--columns", (
                    f"{col}={value}: the file has no header, so columns are given by number, 1 to {n_columns}")))
            index[col] = int(value) - 1
        missing = [c for c in REQUIRED if c not in index]
        if missing:
            raise InputError(Problem(file, "--columns", f"expected {', '.join(missing)} too (the file has no header)"))
        return index, ("Kirra's {n}-column layout, " .format(n=n_columns) if n_columns in LAYOUTS else "") + \
            "columns by number from --columns"
    if n_columns not in LAYOUTS:
        raise InputError(Problem(file, "line 1", (
            f"no header and {n_columns} columns: expected a header row or one of Kirra's headerless layouts "
            f"(4, 7, 9, 12, 14 or 29-35 columns); map the columns by number, e.g. --columns HoleID=1,Easting=2,"
            f"Northing=3,Depth=5")))
    return dict(LAYOUTS[n_columns]), f"no header: Kirra's {n_columns}-column layout"
