"""Drill holes as read from a mine's files, before they become instance targets.

A :class:`Hole` keeps the collar position (m, in the file's grid), its elevation
(m, when the file gives one), its depth (m) and ``where``: the place in the
source file it came from (an element path of an IREDES file, a line of a CSV),
so that problems found later (a duplicate id, a hole outside the geofence) can
name it. Also the small file helper every writer of :mod:`dp3_cp.io` shares:
write through a temporary file, never replace a file unless asked to.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from ..errors import OutputExistsError


DRILLED_STATUSES = frozenset({"drilled", "complete", "completed", "done", "finished"})  #: normalised


@dataclass(frozen=True)
class Hole:
    """One hole: id, collar easting ``x`` and northing ``y`` (m), elevation ``z`` (m or None), depth (m or
    None when the file gives no length), and what else the file says: bit ``diameter_mm``, ``type``,
    ``status``, ``dip_deg`` (below horizontal) and ``bearing_deg`` (clockwise from grid north)."""

    id: str
    x: float
    y: float
    z: float | None
    depth: float | None
    where: str = ""  #: location in the source file, e.g. ``DrillPlan/Hole[3]`` or ``line 4``
    diameter_mm: float | None = None
    type: str | None = None
    status: str | None = None
    dip_deg: float | None = None
    bearing_deg: float | None = None

    @property
    def drilled(self) -> bool:
        """Whether the file marks the hole as drilled already (status Drilled, Complete, ...)."""
        return self.status is not None and self.status.strip().lower() in DRILLED_STATUSES

    def toe(self, default_depth: float = 0.0) -> tuple[float, float, float]:
        """Toe (x, y, z) from the collar, length, dip and bearing (z from 0 when the collar has none)."""
        length = self.depth if self.depth is not None else default_depth
        dip = math.radians(self.dip_deg if self.dip_deg is not None else 90.0)
        brg = math.radians(self.bearing_deg or 0.0)
        horiz = length * math.cos(dip)
        z0 = self.z if self.z is not None else 0.0
        return (self.x + horiz * math.sin(brg), self.y + horiz * math.cos(brg), z0 - length * math.sin(dip))


def dip_bearing(collar: tuple[float, float, float], toe: tuple[float, float, float]) -> tuple[float | None,
                                                                                               float | None]:
    """(dip below horizontal, compass bearing) in degrees of the line collar -> toe; bearing None when vertical."""
    dx, dy, dz = (t - c for t, c in zip(toe, collar))
    horiz = math.hypot(dx, dy)
    if horiz < 1e-6 and abs(dz) < 1e-6:
        return None, None
    dip = math.degrees(math.atan2(-dz, horiz))
    if horiz < 1e-6:
        return round(dip, 6), None
    return round(dip, 6), round(math.degrees(math.atan2(dx, dy)) % 360.0, 6)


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
