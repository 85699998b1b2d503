"""IREDES DrillPlan XML (``DRPPlan``): read a mine's drill plan, write one.

An IREDES drill plan is an XML document with root ``DRPPlan`` in the namespace
``http://www.iredes.org/xml/DrillRig``; the holes are ``DrillPlan/Hole``
elements with ``HoleId``, ``HoleName`` and ``StartPoint`` / ``EndPoint``, each a
``PointX`` / ``PointY`` / ``PointZ`` triple (those three are usually in the
general IREDES namespace ``http://www.iredes.org/xml``, prefix ``IR``). The
reader matches elements by local name, so files with the namespaces, without
them, or with other prefixes all read the same. The collar is the start point;
the depth (m) is the length of the hole, the distance from start to end point
(for an inclined hole that is the length drilled, which sets drilling time).

**Axis order.** Writers disagree on what PointX is. ``"ne"`` means PointX is
the northing and PointY the easting; ``"en"`` means PointX is the easting.
The default is ``"ne"`` because the drill plans this project meets come from
the office software of Epiroc rigs (the Pit Viper class modelled here), whose
IREDES files carry the northing in PointX and the easting in PointY, the
surveying convention in which X points north; tools that write PointX as the
easting need ``axis_order="en"`` (``--axis-order en``). Inside dp3_cp,
``x`` is always the easting and ``y`` the northing. A wrong choice mirrors
the pattern across the diagonal; :func:`dp3_cp.io.build.build_instance` notices
when that puts holes outside the geofence and says which order fits.

Parsing uses the standard library's ``xml.etree`` (no dependency): what is
written by hand here is only the walk over the elements that reports every
problem as ``file: DrillPlan/Hole[3]/StartPoint/PointX: expected a number,
got "abc"`` (element indices are 1-based, as in XPath).
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Iterable, Literal, Sequence

from ..errors import InputError, Problem
from ..validate import describe
from .holes import Hole, write_text

DRILLRIG_NS = "http://www.iredes.org/xml/DrillRig"  #: namespace of DRPPlan and its own elements
IR_NS = "http://www.iredes.org/xml"  #: general IREDES namespace (PointX, PlanId, GenHead, ...)
AxisOrder = Literal["ne", "en"]
AXIS_ORDERS: tuple[str, ...] = ("ne", "en")
DEFAULT_AXIS_ORDER: AxisOrder = "ne"
HOLE_ID_FIELDS: tuple[str, ...] = ("HoleId", "HoleName")


def _split(tag: str) -> tuple[str, str]:
    """``{ns}local`` -> (ns, local); a tag without namespace -> ("", tag)."""
    if tag.startswith("{"):
        ns, _, local = tag[1:].partition("}")
        return ns, local
    return "", tag


def _local(tag: object) -> str:
    return _split(tag)[1] if isinstance(tag, str) else ""


def _children(elem: ET.Element, name: str) -> list[ET.Element]:
    return [c for c in elem if _local(c.tag) == name]


class _Walker:
    """Reads values from the element tree, recording a Problem per bad element."""

    def __init__(self, file: str):
        self.file = file
        self.problems: list[Problem] = []

    def problem(self, path: str, message: str) -> None:
        self.problems.append(Problem(self.file, path, message))

    def child(self, elem: ET.Element, name: str, path: str) -> ET.Element | None:
        found = _children(elem, name)
        if not found:
            self.problem(f"{path}/{name}", "missing required element")
            return None
        if len(found) > 1:
            self.problem(f"{path}/{name}", f"expected one {name} element, got {len(found)}")
            return None
        return found[0]

    def text(self, elem: ET.Element, name: str, path: str) -> str | None:
        c = self.child(elem, name, path)
        if c is None:
            return None
        value = (c.text or "").strip()
        if not value:
            self.problem(f"{path}/{name}", "expected a value, got an empty element")
            return None
        return value

    def number(self, elem: ET.Element, name: str, path: str) -> float | None:
        raw = self.text(elem, name, path)
        if raw is None:
            return None
        try:
            value = float(raw)
        except ValueError:
            self.problem(f"{path}/{name}", f"expected a number, got {describe(raw)}")
            return None
        if not math.isfinite(value):
            self.problem(f"{path}/{name}", f"expected a finite number, got {describe(raw)}")
            return None
        return value

    def point(self, elem: ET.Element, name: str, path: str, axis_order: str) -> tuple[float, float, float] | None:
        """(easting, northing, elevation) of a StartPoint / EndPoint element."""
        p = self.child(elem, name, path)
        if p is None:
            return None
        here = f"{path}/{name}"
        px, py, pz = (self.number(p, k, here) for k in ("PointX", "PointY", "PointZ"))
        if px is None or py is None or pz is None:
            return None
        return (px, py, pz) if axis_order == "en" else (py, px, pz)


def parse_iredes(data: bytes | str, file: str, *, axis_order: str = DEFAULT_AXIS_ORDER,
                 id_field: str = "HoleId") -> list[Hole]:
    """The holes of an IREDES drill plan given as bytes or text; ``file`` names it in errors.

    ``axis_order``: ``"ne"`` (PointX = northing, the default) or ``"en"``
    (PointX = easting). ``id_field``: ``"HoleId"`` (default) or ``"HoleName"``
    gives the target id. Every problem found is reported in one InputError.
    """
    if axis_order not in AXIS_ORDERS:
        raise InputError(Problem(file, "", f"axis order: expected one of {', '.join(AXIS_ORDERS)}, "
                                           f"got {describe(axis_order)}"))
    if id_field not in HOLE_ID_FIELDS:
        raise InputError(Problem(file, "", f"hole id field: expected one of {', '.join(HOLE_ID_FIELDS)}, "
                                           f"got {describe(id_field)}"))
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        line, col = exc.position
        reason = str(exc).split(":")[0]
        raise InputError(Problem(file, "", f"not well-formed XML (line {line}, column {col + 1}: {reason}); "
                                           f"expected an IREDES DRPPlan document")) from None
    ns, local = _split(root.tag)
    if local != "DRPPlan" or ns not in ("", DRILLRIG_NS):
        got = f"<{local}>" + (f" in namespace {ns}" if ns else " without namespace")
        raise InputError(Problem(file, "(root element)", f"expected <DRPPlan> (namespace {DRILLRIG_NS} or none), "
                                                         f"the root of an IREDES drill plan, got {got}"))
    w = _Walker(file)
    plans = _children(root, "DrillPlan")
    if len(plans) != 1:
        w.problem("DrillPlan", "missing required element" if not plans
                  else f"expected one DrillPlan element, got {len(plans)}")
        raise InputError(w.problems)
    holes_el = _children(plans[0], "Hole")
    if not holes_el:
        w.problem("DrillPlan/Hole", "expected at least one Hole element, got none")
    holes: list[Hole] = []
    seen: dict[str, str] = {}
    for k, h in enumerate(holes_el, start=1):
        path = f"DrillPlan/Hole[{k}]"
        hid = w.text(h, id_field, path)
        start = w.point(h, "StartPoint", path, axis_order)
        end = w.point(h, "EndPoint", path, axis_order)
        if hid is not None and hid in seen:
            w.problem(f"{path}/{id_field}", f"duplicate hole id {describe(hid)} (also {seen[hid]})")
            continue
        if hid is not None:
            seen[hid] = path
        if hid is None or start is None or end is None:
            continue
        depth = math.dist(start, end)
        holes.append(Hole(hid, start[0], start[1], start[2], depth, path))
    if w.problems:
        raise InputError(w.problems)
    return holes


def read_iredes(path: str | Path, *, axis_order: str = DEFAULT_AXIS_ORDER, id_field: str = "HoleId") -> list[Hole]:
    """The holes of an IREDES drill plan file (see :func:`parse_iredes`)."""
    p = Path(path)
    try:
        data = p.read_bytes()
    except FileNotFoundError:
        raise InputError(Problem(str(path), "", "file not found")) from None
    except IsADirectoryError:
        raise InputError(Problem(str(path), "", "expected a file, got a directory")) from None
    except OSError as exc:
        raise InputError(Problem(str(path), "", f"cannot read: {exc}")) from None
    return parse_iredes(data, p.name, axis_order=axis_order, id_field=id_field)


def _num(v: float) -> str:
    """Shortest text that reads back as the same float."""
    return repr(float(v))


def iredes_document(holes: Iterable[Hole], *, plan_id: str = "dp3", axis_order: str = DEFAULT_AXIS_ORDER,
                    elevation: float = 0.0, comment: str = "") -> str:
    """An IREDES DRPPlan document (text) for ``holes``: vertical holes from the collar down by ``depth``.

    A hole without elevation (``z`` None) gets ``elevation`` (m). Coordinates are written
    as given, PointX/PointY in ``axis_order``.
    """
    if axis_order not in AXIS_ORDERS:
        raise ValueError(f"axis_order: expected one of {AXIS_ORDERS}, got {axis_order!r}")

    # tags are written with their prefixes and the namespaces declared on the root, as IREDES
    # files do (DrillRig as the default namespace, IR for the general one); this leaves
    # ElementTree's process-wide prefix registry alone
    def dr(tag: str) -> str:
        return tag

    def ir(tag: str) -> str:
        return f"IR:{tag}"

    holes = list(holes)
    root = ET.Element(dr("DRPPlan"), {"xmlns": DRILLRIG_NS, "xmlns:IR": IR_NS,
                                      "IRVersion": "V 1.0", "IRDownwCompat": "V 1.0",
                                      "DRPPlanVersion": "V 1.0", "DRPPlanDownwCompat": "V 1.0"})
    ET.SubElement(root, ir("PlanId")).text = plan_id
    ET.SubElement(root, ir("PlanName")).text = plan_id
    if comment:
        ET.SubElement(root, ir("Comment")).text = comment
    plan = ET.SubElement(root, dr("DrillPlan"))
    ET.SubElement(plan, dr("NumberOfHoles")).text = str(len(holes))
    for h in holes:
        z0 = elevation if h.z is None else h.z
        e = ET.SubElement(plan, dr("Hole"))
        ET.SubElement(e, dr("HoleId")).text = h.id
        ET.SubElement(e, dr("HoleName")).text = h.id
        for name, z in (("StartPoint", z0), ("EndPoint", z0 - h.depth)):
            pt = ET.SubElement(e, dr(name))
            first, second = (h.x, h.y) if axis_order == "en" else (h.y, h.x)
            ET.SubElement(pt, ir("PointX")).text = _num(first)
            ET.SubElement(pt, ir("PointY")).text = _num(second)
            ET.SubElement(pt, ir("PointZ")).text = _num(z)
    ET.indent(root, space=" ")
    body = ET.tostring(root, encoding="unicode")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + body + "\n"


def write_iredes(holes: Sequence[Hole], path: str | Path, *, overwrite: bool = False, plan_id: str | None = None,
                 axis_order: str = DEFAULT_AXIS_ORDER, elevation: float = 0.0, comment: str = "") -> Path:
    """Write ``holes`` as an IREDES drill plan; refuses to replace a file unless ``overwrite``."""
    p = Path(path)
    text = iredes_document(holes, plan_id=plan_id or p.stem, axis_order=axis_order, elevation=elevation,
                           comment=comment)
    return write_text(text, p, overwrite=overwrite)
