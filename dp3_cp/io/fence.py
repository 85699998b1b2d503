"""Where the rigs may go: a boundary read from the files mines keep it in, or made from the collars.

- :func:`read_boundary` dispatches on the file's extension: GeoJSON
  (``.geojson`` / ``.json``, :mod:`dp3_cp.io.geojson`), DXF (``.dxf``, read with
  ezdxf: closed LWPOLYLINE / POLYLINE entities), Surpac string files (``.str``,
  text: ``string, Y, X, Z, descriptions`` records, a segment ended by a record of
  string number 0; a closed segment repeats its first point). Of the closed
  outlines, the one of largest area is the geofence and every other one inside
  it is an obstacle (a crest line and a cable box, say); open polylines and
  outlines outside the fence are skipped, and the import log says so.
- :func:`auto_geofence`: the working area from the collars themselves (and the
  rigs' start and park points): their concave hull (``shapely.concave_hull``,
  or the convex hull) buffered by a margin. :func:`fence_margin` derives the
  margin from the fleet's rig models (see there); ``--fence-margin M`` overrides.

Units: metres, in the grid of the files (x = easting, y = northing).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Iterable, Sequence

import shapely
from shapely.geometry import MultiPoint, Polygon
from shapely.geometry.polygon import orient

from ..errors import InputError, Problem
from ..instance import RigModel
from .geojson import Ring, Site, read_site
from .holes import read_text

HULLS = ("concave", "convex")
CONCAVE_RATIO = 0.3  #: shapely.concave_hull ratio (0 most concave, 1 convex)
QUAD_SEGS = 4  #: segments per quarter circle on the buffered corners (keeps the fence to tens of vertices)


def fence_margin(models: Iterable[RigModel]) -> float:
    """Margin (m) around the edge holes for the largest rig of ``models``.

    A rig standing on an edge hole, with any heading, reaches ``hypot(max(bit_to_front,
    bit_to_rear), width / 2)`` beyond the hole (its farthest footprint corner); to turn round
    there it drives an arc of at least ``min_turn_radius``, which takes that corner up to one
    turning radius further out. The margin is the sum, rounded up to a whole metre.
    """
    need = 0.0
    for m in models:
        reach = math.hypot(max(m.bit_to_front, m.bit_to_rear), m.width / 2.0)
        need = max(need, reach + m.min_turn_radius)
    return float(math.ceil(need))


def auto_geofence(points: Sequence[tuple[float, float]], margin: float, *, hull: str = "concave") -> Ring:
    """A simple polygon (counter-clockwise ring) around ``points`` (m): their hull buffered by ``margin`` m."""
    if hull not in HULLS:
        raise InputError(Problem("", "--fence-hull", f"expected one of {', '.join(HULLS)}, got {hull!r}"))
    if margin <= 0:
        raise InputError(Problem("", "--fence-margin", f"expected a positive margin in metres, got {margin:g}"))
    pts = MultiPoint(list(points))
    core = shapely.concave_hull(pts, ratio=CONCAVE_RATIO) if hull == "concave" else pts.convex_hull
    area = core.buffer(margin, quad_segs=QUAD_SEGS)
    if area.geom_type != "Polygon":  # cannot happen for a buffer of one hull; be explicit
        area = area.convex_hull
    ring = orient(Polygon(area.exterior), 1.0).exterior.coords[:-1]
    return tuple((round(x, 6), round(y, 6)) for x, y in ring)


# ---------------------------------------------------------------------------------------
# Boundary files
# ---------------------------------------------------------------------------------------

def read_boundary(path: str | Path, notes: list[str] | None = None) -> Site:
    """The geofence and obstacles of a GeoJSON, DXF or Surpac string file (by extension)."""
    p = Path(path)
    ext = p.suffix.lower()
    if ext == ".dxf":
        outlines, skipped = _dxf_outlines(p)
    elif ext == ".str":
        outlines, skipped = _str_outlines(p)
    else:
        return read_site(p)
    return _site_from_outlines(outlines, skipped, p.name, notes)


def _site_from_outlines(outlines: list[tuple[Ring, str]], skipped: list[str], file: str,
                        notes: list[str] | None) -> Site:
    """The largest closed outline as the geofence, the others inside it as obstacles."""
    valid: list[tuple[Polygon, Ring, str]] = []
    for ring, where in outlines:
        poly = Polygon(ring)
        if len(ring) < 3 or not poly.is_valid or poly.area <= 0:
            skipped.append(f"{where} (not a simple polygon)")
            continue
        valid.append((poly, ring, where))
    if not valid:
        raise InputError(Problem(file, "", "expected at least one closed polyline (the geofence), got none"
                                           + (f"; skipped: {', '.join(skipped[:5])}" if skipped else "")))
    valid.sort(key=lambda v: -v[0].area)
    fence_poly, fence_ring, fence_where = valid[0]
    obstacles, obs_where = [], []
    for poly, ring, where in valid[1:]:
        if fence_poly.contains(poly):
            obstacles.append(ring)
            obs_where.append(where)
        else:
            skipped.append(f"{where} (not inside the geofence {fence_where})")
    if notes is not None:
        notes.append(f"{file}: geofence {fence_where} ({fence_poly.area:.0f} m2), {len(obstacles)} obstacles"
                     + (f"; skipped {', '.join(skipped)}" if skipped else ""))
    return Site(fence_ring, tuple(obstacles), fence_where, tuple(obs_where), file)


def _dxf_outlines(p: Path) -> tuple[list[tuple[Ring, str]], list[str]]:
    import ezdxf  # only needed for DXF boundaries

    try:
        doc = ezdxf.readfile(p)
    except FileNotFoundError:
        raise InputError(Problem(str(p), "", "file not found")) from None
    except (OSError, ezdxf.DXFStructureError) as exc:
        raise InputError(Problem(p.name, "", f"not a readable DXF file: {exc}")) from None
    outlines: list[tuple[Ring, str]] = []
    skipped: list[str] = []
    for e in doc.modelspace().query("LWPOLYLINE POLYLINE"):
        where = f"{e.dxftype()} #{e.dxf.handle} (layer {e.dxf.layer})"
        if e.dxftype() == "LWPOLYLINE":
            pts = [(float(x), float(y)) for x, y in e.get_points("xy")]
            closed = bool(e.closed)
        else:
            pts = [(float(v.dxf.location.x), float(v.dxf.location.y)) for v in e.vertices]
            closed = bool(e.is_closed)
        if len(pts) > 1 and pts[0] == pts[-1]:
            pts, closed = pts[:-1], True
        if closed:
            outlines.append((tuple(pts), where))
        else:
            skipped.append(f"{where} (open)")
    return outlines, skipped


def _str_outlines(p: Path) -> tuple[list[tuple[Ring, str]], list[str]]:
    """Segments of a Surpac string file: header line, axis line, then ``string, Y, X, Z, ...`` records."""
    lines = read_text(p).splitlines()
    outlines: list[tuple[Ring, str]] = []
    skipped: list[str] = []
    current: list[tuple[float, float]] = []
    start_line, string_no = 0, 0

    def close() -> None:
        if not current:
            return
        where = f"string {string_no} (lines {start_line}-{start_line + len(current) - 1})"
        if len(current) > 3 and current[0] == current[-1]:
            outlines.append((tuple(current[:-1]), where))
        else:
            skipped.append(f"{where} (open)")
        current.clear()

    problems: list[Problem] = []
    for k, line in enumerate(lines[2:], start=3):
        parts = [c.strip() for c in line.split(",")]
        if not line.strip() or len(parts) < 3:
            continue
        try:
            number, y, x = int(float(parts[0])), float(parts[1]), float(parts[2])
        except ValueError:
            problems.append(Problem(p.name, f"line {k}", f"expected 'string, Y, X, Z', got {line.strip()[:40]!r}"))
            continue
        if number == 0:
            close()
            if len(parts) > 4 and parts[4].upper() == "END":
                break
            continue
        if not current:
            start_line, string_no = k, number
        current.append((x, y))
    close()
    if problems:
        raise InputError(problems)
    return outlines, skipped


def boundary_str(rings: Sequence[Ring], *, name: str = "boundary", z: float = 0.0) -> str:
    """A Surpac string file (text) with each ring as a closed segment of string 1 (Y, X, Z order)."""
    out = [f"{name},01-Jan-2026,,dp3", "0, 0.000, 0.000, 0.000, 0.000, 0.000, 0.000"]
    for ring in rings:
        for x, y in list(ring) + [ring[0]]:
            out.append(f"1, {y!r}, {x!r}, {z!r},")
        out.append("0, 0.000, 0.000, 0.000,")
    out.append("0, 0.000, 0.000, 0.000, END")
    return "\n".join(out) + "\n"
