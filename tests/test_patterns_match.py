"""Sequence patterns: the dp3-pattern/1 format, the bundled patterns, matching at a fence corner."""
from __future__ import annotations

import json

import numpy as np
import pytest

from dp3_cp.errors import InputError
from dp3_cp.instance import Instance, Target
from dp3_cp.patterns import bundled_patterns, load_pattern, load_patterns, match_patterns, parse_pattern
from dp3_cp.topology import hole_points, instance_rows, row_end_distances


def corner_bench(fence_x: float = -8.0, fence_y: float = -10.0) -> Instance:
    """Two staggered rows of 6 (row 1 shifted +8 m) with a fence corner at (fence_x, fence_y)."""
    targets = []
    for k in range(2):
        for i in range(6):
            targets.append(Target(f"H{k}_{i}", i * 16.0 + 8.0 * k, 14.0 * k, 15.0))
    fence = ((fence_x, fence_y), (150.0, fence_y), (150.0, 30.0), (fence_x, 30.0))
    return Instance(name="corner", geofence=fence, targets=tuple(targets), rigs=(), models={})


def setup(inst):
    _, rows = instance_rows(inst)
    ids, pts = hole_points(inst)
    dist = row_end_distances(inst.geofence_polygon(), ids, pts, rows.direction)
    return rows, dist


def test_bundled_patterns_load_and_chain():
    pats = bundled_patterns()
    names = {p.name for p in pats}
    assert {"zigzag-near", "zigzag-far", "u-turn-near", "u-turn-far", "skip-return-near",
            "skip-return-far"} <= names
    for p in pats:
        assert len(p.sequence) == len(p.nodes) and sorted(p.rank) == sorted(n.id for n in p.nodes)
        assert p.edges[0][0] == p.sequence[0]
        assert parse_pattern(p.to_json(), "again").sequence == p.sequence


def test_pattern_matched_at_fence_corner():
    inst = corner_bench()
    rows, dist = setup(inst)
    pats = bundled_patterns()
    sequenced = {"H0_5", "H0_4", "H0_3", "H0_2"}
    matches = match_patterns(pats, rows, "H0_2", sequenced, dist)
    got = {m.pattern.name: m.successor for m in matches}
    # row 0's end is nearer the fence than row 1's: only the "far" variants hold
    assert got == {"zigzag-far": "H0_1", "skip-return-far": "H0_0", "u-turn-far": "H0_1"}
    zig = next(m for m in matches if m.pattern.name == "zigzag-far")
    assert zig.mapping["b0"] == "H1_0" and zig.mapping["a0"] == "H0_0"
    # half-way through the zigzag the pattern prescribes the next step
    mid = match_patterns(pats, rows, "H1_0", sequenced | {"H0_1", "H1_0"}, dist)
    assert {m.pattern.name: m.successor for m in mid} == {"zigzag-far": "H0_0"}


def test_pattern_not_matched_at_open_end_or_too_close_to_fence():
    inst = corner_bench()
    rows, dist = setup(inst)
    pats = bundled_patterns()
    # at the open end the ranking by fence distance is reversed: nothing holds
    assert match_patterns(pats, rows, "H0_3", {"H0_0", "H0_1", "H0_2", "H0_3"}, dist) == []
    # with the fence 4 m from the last hole the u-turn (needs 8 m) no longer holds; the zigzag (2 m) does
    rows2, dist2 = setup(corner_bench(fence_x=-4.0))
    got = {m.pattern.name for m in match_patterns(pats, rows2, "H0_2", {"H0_5", "H0_4", "H0_3", "H0_2"}, dist2)}
    assert got == {"zigzag-far", "skip-return-far"}
    # a history that disagrees with the pattern (H0_1 already drilled) matches nothing that drills it later
    got = {m.pattern.name for m in match_patterns(pats, rows, "H0_2", {"H0_1", "H0_2", "H0_3"}, dist)}
    assert got == set()


def test_pattern_file_errors_name_file_and_key(tmp_path):
    doc = {"format": "dp3-pattern/1", "name": "bad", "min_fence_distance": 1.0,
           "nodes": [{"id": "a", "row": 0, "col": 0}, {"id": "b", "row": 1, "col": "x"}],
           "edges": [["a", "c"], ["b", "a"]], "rank": ["a", "z"]}
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(doc))
    with pytest.raises(InputError) as exc:
        load_pattern(f)
    text = str(exc.value)
    assert "bad.json: nodes[1].col" in text
    assert "bad.json: edges[0][1]: unknown node \"c\"" in text
    assert "bad.json: edges[1]" in text and "bad.json: rank" in text
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(InputError, match="no \\*.json pattern files"):
        load_patterns([empty])
    with pytest.raises(InputError, match="missing.json: file not found"):
        load_patterns([tmp_path / "missing.json"])
    assert [p.name for p in load_patterns(None)] == [p.name for p in bundled_patterns()]
