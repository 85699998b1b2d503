"""Collar CSV: header matching, column maps, delimiters, errors naming line and column, round trips."""
from __future__ import annotations

import math
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dp3_cp.errors import InputError, OutputExistsError
from dp3_cp.io import Hole, parse_collars, parse_column_map, read_collars, write_collars
from dp3_cp.io.collars import collars_document

DATA = Path(__file__).resolve().parent / "data" / "io"


def messages(exc: pytest.ExceptionInfo) -> list[str]:
    return [str(p) for p in exc.value.problems]


def test_reads_the_standard_columns():
    holes = read_collars(DATA / "collars.csv")
    assert [(h.id, h.x, h.y, h.z, h.depth) for h in holes][:2] == [("C1", 30.0, 40.0, 250.0, 15.0),
                                                                   ("C2", 46.0, 40.0, 250.5, 16.0)]
    assert len(holes) == 4 and holes[3].where == "line 5"


def test_header_names_match_case_insensitively_and_elevation_is_optional():
    text = " holeid ;EASTING;northing; DePtH \nX1;1.5;2.5;10\n\nX2;3;4;11\n"
    holes = parse_collars(text, "c.csv")
    assert [(h.id, h.x, h.y, h.z, h.depth) for h in holes] == [("X1", 1.5, 2.5, None, 10.0),
                                                               ("X2", 3.0, 4.0, None, 11.0)]


def test_column_map_reads_other_names_and_ignores_extra_columns():
    cols = parse_column_map("HoleID=Name, easting=X,Northing=Y,Elevation=Z,Depth=Length")
    assert cols == {"HoleID": "Name", "Easting": "X", "Northing": "Y", "Elevation": "Z", "Depth": "Length"}
    holes = read_collars(DATA / "collars_named.csv", columns=cols)
    assert [(h.id, h.x, h.y, h.z, h.depth) for h in holes] == [("D1", 30.0, 40.0, 250.0, 15.0),
                                                               ("D2", 46.0, 40.0, 250.0, 15.0)]


def test_bad_column_map_is_an_input_error():
    with pytest.raises(InputError, match="NAME=HEADER"):
        parse_column_map("HoleID")
    with pytest.raises(InputError, match="did you mean HoleID"):
        parse_column_map("Hole=Name")


def test_missing_column_names_the_file_the_column_and_the_columns_found():
    with pytest.raises(InputError) as exc:
        read_collars(DATA / "collars_missing_column.csv")
    assert messages(exc) == ["collars_missing_column.csv: line 1: missing column Northing (a header such as "
                             "'northing', 'collarnorthing', 'collarnorth'); columns found: 'HoleID', 'Easting', "
                             "'Elevation', 'Depth'; map it with --columns Northing=NAME"]


def test_missing_mapped_column_names_the_header_looked_for():
    with pytest.raises(InputError) as exc:
        read_collars(DATA / "collars_named.csv", columns={"HoleID": "Name", "Easting": "X", "Northing": "Y",
                                                          "Depth": "Len"})
    assert messages(exc) == ["collars_named.csv: line 1: missing column Depth (as 'Len'); columns found: "
                             "'Name', 'X', 'Y', 'Z', 'Length', 'Comment'"]


def test_bad_cells_name_line_and_column_all_at_once():
    text = "HoleID,Easting,Northing,Depth\nA,1,abc,10\n,2,3,4\nB,1,2,-1\nA,5,6,7\nC,1,2\n"
    with pytest.raises(InputError) as exc:
        parse_collars(text, "c.csv")
    assert messages(exc) == [
        'c.csv: line 2, column "Northing": expected a number, got "abc"',
        'c.csv: line 3, column "HoleID": expected a hole id, got an empty cell',
        'c.csv: line 4, column "Depth": expected a depth >= 0, got -1',
        'c.csv: line 5: duplicate hole id "A" (also line 2)',
        "c.csv: line 6: expected 4 fields (as in the header), got 3",
    ]


def test_empty_file_and_header_only():
    with pytest.raises(InputError, match="empty file"):
        parse_collars("\n\n", "c.csv")
    with pytest.raises(InputError, match="at least one hole row"):
        parse_collars("HoleID,Easting,Northing,Depth\n", "c.csv")


def test_writer_refuses_to_overwrite(tmp_path):
    out = tmp_path / "c.csv"
    write_collars([Hole("A", 1.0, 2.0, None, 3.0)], out)
    with pytest.raises(OutputExistsError):
        write_collars([Hole("A", 1.0, 2.0, None, 3.0)], out)
    write_collars([Hole("B", 1.0, 2.0, 7.0, 3.0)], out, overwrite=True)
    assert read_collars(out)[0].id == "B"


ids = st.text(alphabet=st.characters(whitelist_categories=("L", "N"), whitelist_characters="-_.,;\" '"),
              min_size=1, max_size=12).map(str.strip).filter(bool)
coord = st.floats(min_value=-1e7, max_value=1e7, allow_nan=False, allow_infinity=False)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(ids, coord, coord, st.floats(0.0, 80.0)), min_size=1, max_size=8,
                unique_by=lambda t: t[0]))
def test_write_then_read_gives_the_same_holes(rows):
    holes = [Hole(i, x, y, None, d) for i, x, y, d in rows]
    back = parse_collars(collars_document(holes, elevation=12.5), "rt.csv")
    assert [h.id for h in back] == [h.id for h in holes]
    for a, b in zip(holes, back):
        assert math.isclose(a.x, b.x, abs_tol=1e-6) and math.isclose(a.y, b.y, abs_tol=1e-6)
        assert math.isclose(a.depth, b.depth, abs_tol=1e-6) and b.z == 12.5
