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
got "abc"`` (element indices are 1-based, as in XPath). Besides the points the
reader keeps ``TypeOfHole``, ``DrillBitDia`` (mm, 0 = unknown), the hole status
(``ExtendedHoleStatus``; ``Drilled`` holes are left out by the importers) and
the dip and bearing of the collar -> toe line. The writer follows Surface
Manager's / Kirra's layout and checksum (:func:`iredes_document`,
:func:`iredes_checksum`); :func:`checksum_ok` checks a file's.
"""
from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
import zlib
from dataclasses import replace
from datetime import datetime, timezone
from pathlib import Path
from xml.sax.saxutils import escape
from typing import Iterable, Literal, Sequence

from ..errors import InputError, Problem
from ..validate import describe
from .holes import Hole, dip_bearing, write_text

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
        dip, bearing = dip_bearing(start, end)
        holes.append(Hole(hid, start[0], start[1], start[2], depth, path, diameter_mm=_diameter(h),
                          type=_text(h, "TypeOfHole"), status=_text(h, "ExtendedHoleStatus", "HoleStatus"),
                          dip_deg=dip, bearing_deg=bearing))
    if w.problems:
        raise InputError(w.problems)
    return holes


def _text(hole: ET.Element, *names: str) -> str | None:
    """The text of the first element below ``hole`` with one of these local names (None when absent or empty)."""
    for e in hole.iter():
        if _local(e.tag) in names and (e.text or "").strip():
            return (e.text or "").strip()
    return None


def _diameter(hole: ET.Element) -> float | None:
    """``DrillBitDia`` (mm) when it is a positive number (files write 0 for unknown)."""
    raw = _text(hole, "DrillBitDia")
    try:
        v = float(raw) if raw is not None else 0.0
    except ValueError:
        return None
    return v if math.isfinite(v) and v > 0 else None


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


def iredes_checksum(text: str) -> int:
    """The IREDES ``ChkSum`` of a document whose ``<IR:ChkSum>`` holds ``0``, as Kirra and Surface
    Manager compute it: CRC-32 (polynomial 0xEDB88320, start 0xFFFFFFFF) over the low byte of each
    UTF-16 code unit of the text, *without* the final inversion of the usual CRC-32 (so it is
    ``zlib.crc32(...) ^ 0xFFFFFFFF``); written in decimal."""
    return zlib.crc32(text.encode("utf-16-le")[::2]) ^ 0xFFFFFFFF


_CHKSUM = re.compile(r"<IR:ChkSum>([^<]*)</IR:ChkSum>")


def checksum_ok(text: str) -> bool | None:
    """Whether a document's ``IR:ChkSum`` matches its text (decimal or hex); None when it carries none."""
    m = _CHKSUM.search(text)
    if m is None or m.group(1).strip() in ("", "NONE"):
        return None
    want = iredes_checksum(_CHKSUM.sub("<IR:ChkSum>0</IR:ChkSum>", text, count=1))
    got = m.group(1).strip()
    return got == str(want) or got.upper() == f"{want:X}"


def iredes_document(holes: Iterable[Hole], *, plan_id: str = "dp3", axis_order: str = DEFAULT_AXIS_ORDER,
                    elevation: float = 0.0, comment: str = "", site: str = "dp3",
                    created: datetime | None = None) -> str:
    """An IREDES DRPPlan document (text) for ``holes``, in the order given (a rig's drilling order).

    The structure is the one Epiroc Surface Manager and Kirra write: ``GenHead``, plan ids,
    a ``DrillPosPlan`` with a local coordinate system, the ``DrillPlan`` with ``NumberOfHoles``
    and per hole ``HoleId``, ``HoleName``, ``StartPoint`` (the collar), ``EndPoint`` (the toe, from
    depth, dip and bearing), ``TypeOfHole``, ``DrillBitDia`` (mm), ``MwdOn`` and the hole status,
    then ``GenTrailer`` with a valid ``ChkSum`` (:func:`iredes_checksum`); CRLF line ends.
    Coordinates are written in full double precision, PointX/PointY in ``axis_order``; a hole
    without elevation (``z`` None) gets ``elevation`` (m).
    """
    if axis_order not in AXIS_ORDERS:
        raise ValueError(f"axis_order: expected one of {AXIS_ORDERS}, got {axis_order!r}")
    holes = list(holes)
    when = (created or datetime.now(timezone.utc)).strftime("%Y-%m-%dT%H:%M:%S")
    e = escape
    ident = ["    <IR:PlanId>" + e(plan_id) + "</IR:PlanId>", "    <IR:PlanName>" + e(plan_id) + "</IR:PlanName>",
             "    <IR:Comment>" + e(comment.replace("\r", " ").replace("\n", " ")[:200]) + "</IR:Comment>",
             "    <IR:Project>" + e(site) + "</IR:Project>", "    <IR:WorkOrder>" + e(plan_id) + "</IR:WorkOrder>"]
    head = ["    <IR:GenHead>", f"      <IR:FileCreateDate>{when}</IR:FileCreateDate>",
            '      <IR:IRversion DownwCompat="V 1.0">V 1.0</IR:IRversion>', "    </IR:GenHead>"]
    out = ['<?xml version="1.0" encoding="UTF-8"?>',
           f'<DRPPlan xmlns:IR="{IR_NS}" IRVersion="V 1.0" IRDownwCompat="V 1.0" DRPPlanDownwCompat="V 1.0" '
           f'DRPPlanVersion="V 1.0" xmlns="{DRILLRIG_NS}">']
    out += [ln[2:] for ln in head] + [ln[2:] for ln in ident]
    out += ['  <DrillPosPlan IRVersion="V 1.0" IRDownwCompat="V 1.0">'] + head + ident
    out += ["    <PositionData>", "      <Coordsystem>", "        <IR:CoordSysName>local</IR:CoordSysName>",
            "        <IR:TMatrix>"]
    for col in range(4):
        out += ["          <IR:Col>"] + [f"            <IR:{a}>{1.0 if k == col else 0.0:.3f}</IR:{a}>"
                                         for k, a in enumerate("xyzw")] + ["          </IR:Col>"]
    out += ["        </IR:TMatrix>", "        <IR:CsysType>L</IR:CsysType>", "      </Coordsystem>",
            "      <PlanIdRef />", "      <Bearing>0.000</Bearing>", "    </PositionData>", "  </DrillPosPlan>",
            "  <DrillPlan>", f"    <NumberOfHoles>{len(holes)}</NumberOfHoles>"]
    for h in holes:
        z0 = elevation if h.z is None else h.z
        toe = replace(h, z=z0).toe()
        out += ["    <Hole>", f"      <HoleId>{e(h.id)}</HoleId>", f"      <HoleName>{e(h.id)}</HoleName>"]
        for name, (px, py, pz) in (("StartPoint", (h.x, h.y, z0)), ("EndPoint", toe)):
            first, second = (px, py) if axis_order == "en" else (py, px)
            out += [f"      <{name}>", f"        <IR:PointX>{_num(first)}</IR:PointX>",
                    f"        <IR:PointY>{_num(second)}</IR:PointY>", f"        <IR:PointZ>{_num(pz)}</IR:PointZ>",
                    f"      </{name}>"]
        status = "Drilled" if h.drilled else "Undrilled"
        out += [f"      <TypeOfHole>{e(h.type or 'Undefined')}</TypeOfHole>",
                f"      <DrillBitDia>{_num(h.diameter_mm) if h.diameter_mm else 0}</DrillBitDia>",
                "      <MwdOn>1</MwdOn>", '      <HoleOptions xmlns:opt="opt">', "        <opt:HoleData>",
                f"          <ExtendedHoleStatus>{status}</ExtendedHoleStatus>", "        </opt:HoleData>",
                "      </HoleOptions>", "    </Hole>"]
    out += ['    <EquipmentData xmlns="">', "      <IR:OptionData />", "    </EquipmentData>", "  </DrillPlan>",
            "  <IR:GenTrailer>", f"    <IR:FileCloseDate>{when}</IR:FileCloseDate>", "    <IR:ChkSum>0</IR:ChkSum>",
            "  </IR:GenTrailer>", "</DRPPlan>"]
    text = "\r\n".join(out)
    return text.replace("<IR:ChkSum>0</IR:ChkSum>", f"<IR:ChkSum>{iredes_checksum(text)}</IR:ChkSum>", 1)


def write_iredes(holes: Sequence[Hole], path: str | Path, *, overwrite: bool = False, plan_id: str | None = None,
                 axis_order: str = DEFAULT_AXIS_ORDER, elevation: float = 0.0, comment: str = "",
                 created: datetime | None = None) -> Path:
    """Write ``holes`` as an IREDES drill plan; refuses to replace a file unless ``overwrite``."""
    p = Path(path)
    text = iredes_document(holes, plan_id=plan_id or p.stem, axis_order=axis_order, elevation=elevation,
                           comment=comment, created=created)
    return write_text(text, p, overwrite=overwrite)
