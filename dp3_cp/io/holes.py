"""Drill holes as read from a mine's files, before they become instance targets.

A :class:`Hole` keeps the collar position (m, in the file's grid), its elevation
(m, when the file gives one), its depth (m) and ``where``: the place in the
source file it came from (an element path of an IREDES file, a line of a CSV),
so that problems found later (a duplicate id, a hole outside the geofence) can
name it. Also the small file helper every writer of :mod:`dp3_cp.io` shares:
write through a temporary file, never replace a file unless asked to.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..errors import OutputExistsError


@dataclass(frozen=True)
class Hole:
    """One hole: id, collar easting ``x`` and northing ``y`` (m), elevation ``z`` (m or None), depth (m)."""

    id: str
    x: float
    y: float
    z: float | None
    depth: float
    where: str = ""  #: location in the source file, e.g. ``DrillPlan/Hole[3]`` or ``line 4``


def write_text(text: str, path: str | Path, *, overwrite: bool = False) -> Path:
    """Write ``text`` (UTF-8) to ``path`` via a temporary file; refuse to replace a file unless ``overwrite``."""
    p = Path(path)
    if p.exists() and not overwrite:
        raise OutputExistsError(str(p))
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = p.with_name(p.name + ".tmp")
    tmp.write_text(text, encoding="utf-8", newline="")
    tmp.replace(p)
    return p


def read_text(path: str | Path) -> str:
    """The text of a UTF-8 file (a BOM is dropped), or an InputError naming the file."""
    from ..errors import InputError, Problem

    p = Path(path)
    try:
        return p.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise InputError(Problem(str(path), "", "file not found")) from None
    except IsADirectoryError:
        raise InputError(Problem(str(path), "", "expected a file, got a directory")) from None
    except UnicodeDecodeError as exc:
        raise InputError(Problem(str(path), "", f"expected UTF-8 text, got undecodable bytes ({exc.reason} "
                                                f"at byte {exc.start})")) from None
    except OSError as exc:
        raise InputError(Problem(str(path), "", f"cannot read: {exc}")) from None
