"""IREDES DrillPlan XML: reading (namespaces, axis orders, depth), malformed files, the writer's round trip."""
from __future__ import annotations

import math
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dp3_cp.errors import InputError, OutputExistsError
from dp3_cp.io import Hole, parse_iredes, read_iredes, write_iredes
from dp3_cp.io.iredes import iredes_document

DATA = Path(__file__).resolve().parent / "data" / "io"


def messages(exc: pytest.ExceptionInfo) -> list[str]:
    return [str(p) for p in exc.value.problems]


def test_namespaced_plan_reads_with_default_axis_order_ne():
    holes = read_iredes(DATA / "plan_ns.xml")
    assert [h.id for h in holes] == ["H1", "H2", "H3", "H4"]
    # PointX is the northing in this Epiroc-style file: H2 has PointX 40, PointY 46
    assert (holes[1].x, holes[1].y, holes[1].z) == (46.0, 40.0, 250.5)
    assert holes[0].depth == pytest.approx(15.0)
    assert holes[1].depth == pytest.approx(16.0)
    # H3 is inclined: end point 3 m north and 4 m down -> length 5 m
    assert holes[2].depth == pytest.approx(5.0)
    assert holes[2].where == "DrillPlan/Hole[3]"


def test_axis_order_en_swaps_x_and_y():
    ne = read_iredes(DATA / "plan_ns.xml", axis_order="ne")
    en = read_iredes(DATA / "plan_ns.xml", axis_order="en")
    assert [(h.x, h.y) for h in en] == [(h.y, h.x) for h in ne]
    assert [h.depth for h in en] == pytest.approx([h.depth for h in ne])


def test_plan_without_namespace_reads_the_same_way():
    holes = read_iredes(DATA / "plan_nons.xml", axis_order="en")
    assert [(h.id, h.x, h.y) for h in holes] == [("A1", 30.0, 40.0), ("A2", 46.0, 40.0), ("A3", 62.0, 40.0)]
    assert [h.depth for h in holes] == pytest.approx([12.0, 13.5, 15.0])


def test_hole_name_can_give_the_id():
    holes = read_iredes(DATA / "plan_ns.xml", id_field="HoleName")
    assert [h.id for h in holes] == ["1", "2", "3", "4"]


def test_not_xml_is_an_input_error_naming_the_file():
    with pytest.raises(InputError) as exc:
        read_iredes(DATA / "bad_not_xml.xml")
    (msg,) = messages(exc)
    assert msg.startswith("bad_not_xml.xml: not well-formed XML (line 1")


def test_wrong_root_is_named():
    with pytest.raises(InputError) as exc:
        read_iredes(DATA / "bad_root.xml")
    (msg,) = messages(exc)
    assert "bad_root.xml: (root element): expected <DRPPlan>" in msg
    assert "got <DrillPlan>" in msg


def test_root_in_another_namespace_is_rejected():
    xml = '<DRPPlan xmlns="urn:other"><DrillPlan/></DRPPlan>'
    with pytest.raises(InputError) as exc:
        parse_iredes(xml, "p.xml")
    assert "in namespace urn:other" in messages(exc)[0]


def test_missing_point_x_names_the_element_path():
    with pytest.raises(InputError) as exc:
        read_iredes(DATA / "bad_missing_pointx.xml")
    assert messages(exc) == ["bad_missing_pointx.xml: DrillPlan/Hole[2]/StartPoint/PointX: missing required element"]


def test_non_numeric_value_names_the_element_and_the_value():
    with pytest.raises(InputError) as exc:
        read_iredes(DATA / "bad_number.xml")
    assert messages(exc) == ['bad_number.xml: DrillPlan/Hole[3]/StartPoint/PointX: expected a number, got "abc"']


def test_every_problem_is_reported_at_once():
    xml = """<DRPPlan><DrillPlan>
      <Hole><HoleId>A</HoleId><StartPoint><PointX>1</PointX><PointY>x</PointY><PointZ>0</PointZ></StartPoint>
            <EndPoint><PointX>1</PointX><PointY>2</PointY><PointZ>nan</PointZ></EndPoint></Hole>
      <Hole><HoleId>A</HoleId><StartPoint><PointX>1</PointX><PointY>2</PointY><PointZ>0</PointZ></StartPoint>
            <EndPoint><PointX>1</PointX><PointY>2</PointY><PointZ>-3</PointZ></EndPoint></Hole>
      <Hole><HoleId> </HoleId></Hole>
    </DrillPlan></DRPPlan>"""
    with pytest.raises(InputError) as exc:
        parse_iredes(xml, "p.xml")
    msgs = messages(exc)
    assert 'p.xml: DrillPlan/Hole[1]/StartPoint/PointY: expected a number, got "x"' in msgs
    assert 'p.xml: DrillPlan/Hole[1]/EndPoint/PointZ: expected a finite number, got "nan"' in msgs
    assert 'p.xml: DrillPlan/Hole[2]/HoleId: duplicate hole id "A" (also DrillPlan/Hole[1])' in msgs
    assert "p.xml: DrillPlan/Hole[3]/HoleId: expected a value, got an empty element" in msgs
    assert "p.xml: DrillPlan/Hole[3]/StartPoint: missing required element" in msgs


def test_plan_without_drill_plan_or_holes():
    with pytest.raises(InputError) as exc:
        parse_iredes("<DRPPlan/>", "p.xml")
    assert messages(exc) == ["p.xml: DrillPlan: missing required element"]
    with pytest.raises(InputError) as exc:
        parse_iredes("<DRPPlan><DrillPlan/></DRPPlan>", "p.xml")
    assert messages(exc) == ["p.xml: DrillPlan/Hole: expected at least one Hole element, got none"]


def test_unknown_axis_order_is_an_input_error():
    with pytest.raises(InputError, match="axis order"):
        read_iredes(DATA / "plan_ns.xml", axis_order="xy")


def test_missing_file_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="file not found"):
        read_iredes(tmp_path / "nope.xml")


def test_writer_refuses_to_overwrite(tmp_path):
    out = tmp_path / "p.xml"
    holes = [Hole("A", 1.0, 2.0, None, 15.0)]
    write_iredes(holes, out)
    with pytest.raises(OutputExistsError):
        write_iredes(holes, out)
    write_iredes([Hole("B", 3.0, 4.0, 10.0, 12.0)], out, overwrite=True)
    assert [h.id for h in read_iredes(out)] == ["B"]


def test_writer_output_has_the_iredes_structure():
    text = iredes_document([Hole("A", 10.0, 20.0, 5.0, 15.0)], plan_id="P1", axis_order="ne")
    import xml.etree.ElementTree as ET

    root = ET.fromstring(text)
    dr, ir = "{http://www.iredes.org/xml/DrillRig}", "{http://www.iredes.org/xml}"
    assert root.tag == dr + "DRPPlan"
    assert root.find(ir + "PlanId").text == "P1"
    hole = root.find(f"{dr}DrillPlan/{dr}Hole")
    start = hole.find(dr + "StartPoint")
    assert float(start.find(ir + "PointX").text) == 20.0  # northing first (ne)
    assert float(start.find(ir + "PointY").text) == 10.0
    assert float(hole.find(f"{dr}EndPoint/{ir}PointZ").text) == -10.0


ids = st.text(alphabet=st.characters(whitelist_categories=("L", "N"), whitelist_characters="-_.&<>'\" /"),
              min_size=1, max_size=12).map(str.strip).filter(bool)
coord = st.floats(min_value=-1e7, max_value=1e7, allow_nan=False, allow_infinity=False)
hole_lists = st.lists(st.tuples(ids, coord, coord, st.floats(0.0, 80.0)), min_size=1, max_size=8,
                      unique_by=lambda t: t[0])


@settings(max_examples=40, deadline=None)
@given(hole_lists, st.sampled_from(["ne", "en"]), st.floats(-500.0, 3000.0))
def test_write_then_read_gives_the_same_holes(rows, axis_order, elevation):
    holes = [Hole(i, x, y, None, d) for i, x, y, d in rows]
    back = parse_iredes(iredes_document(holes, axis_order=axis_order, elevation=elevation).encode(), "rt.xml",
                        axis_order=axis_order)
    assert [h.id for h in back] == [h.id for h in holes]
    for a, b in zip(holes, back):
        assert math.isclose(a.x, b.x, abs_tol=1e-6) and math.isclose(a.y, b.y, abs_tol=1e-6)
        assert math.isclose(a.depth, b.depth, abs_tol=1e-6)
        assert b.z == elevation
