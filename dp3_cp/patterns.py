"""Sequence patterns: operators' ways of switching rows near the geofence, as data.

A sequence pattern (Mansouri et al. 2016, section 5) is a small graph of
precedences over pattern nodes that stand for holes, with a minimum distance
to the geofence for the pattern to hold and a ranking of its nodes by distance
from the geofence. Patterns are files in the ``dp3-pattern/1`` format
(docs/PATTERNS.md); the common row-switching patterns are bundled in
``dp3_cp/patterns/``.

A pattern node is placed on the row lattice found by :mod:`dp3_cp.topology`:
``row`` 0 is the row being finished, 1 the row switched to; ``col`` counts
holes from the end of the row (0 = the last hole at that end). Matching maps
the nodes onto the holes around the current hole, for each end of the row and
each neighbouring row, and accepts a mapping when every node lands on a hole,
the holes keep the pattern's ranking by distance from the geofence (within a
tolerance), the nearest is at least ``min_fence_distance`` and at most
``max_fence_distance`` from it (distances measured along the row, towards the
end where the pattern sits), and the
holes already sequenced are exactly the nodes the pattern drills before the
current one. The matched pattern then names the successor it prescribes.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Mapping, Sequence

from .errors import InputError
from .topology import RowEndDistances, Rows
from .validate import Reader, describe, key_path, read_json

PATTERN_FORMAT = "dp3-pattern/1"
BUNDLED_DIR = Path(__file__).resolve().parent / "patterns"  #: the bundled pattern files
RANK_TOLERANCE_M = 1.0  #: slack (m) when checking the ranking of mapped holes by fence distance


@dataclass(frozen=True)
class PatternNode:
    """A node on the row lattice: ``row`` 0 (current) or more (rows switched to), ``col`` from the row end."""

    id: str
    row: int
    col: int


@dataclass(frozen=True)
class SequencePattern:
    """A ``dp3-pattern/1`` pattern: nodes, the drilling sequence over them, fence distance, ranking."""

    name: str
    nodes: tuple[PatternNode, ...]
    sequence: tuple[str, ...]  #: node ids in drilling order (the chain of precedences E)
    min_fence_distance: float  #: m; the nearest mapped hole must be at least this far from the fence
    rank: tuple[str, ...]  #: node ids from nearest to farthest from the geofence
    max_fence_distance: float = float("inf")  #: m; the nearest mapped hole must be at most this far
    priority: int = 100  #: patterns are tried by increasing priority, then name
    description: str = ""
    source: str = ""

    def node(self, node_id: str) -> PatternNode:
        return next(n for n in self.nodes if n.id == node_id)

    @property
    def edges(self) -> tuple[tuple[str, str], ...]:
        """Precedences (a, b): node a is drilled just before node b."""
        return tuple(zip(self.sequence[:-1], self.sequence[1:]))

    def to_json(self) -> dict:
        return {"format": PATTERN_FORMAT, "name": self.name, "description": self.description,
                "min_fence_distance": self.min_fence_distance,
                **({"max_fence_distance": self.max_fence_distance}
                   if self.max_fence_distance != float("inf") else {}),
                "priority": self.priority,
                "nodes": [{"id": n.id, "row": n.row, "col": n.col} for n in self.nodes],
                "edges": [list(e) for e in self.edges], "rank": list(self.rank)}


def parse_pattern(doc: object, file: str) -> SequencePattern:
    """A :class:`SequencePattern` from a parsed ``dp3-pattern/1`` document (errors name ``file`` and key)."""
    r = Reader(file)
    top = r.object(doc, "(top level)")
    r.raise_if_problems()
    assert top is not None
    r.format_tag(top, PATTERN_FORMAT)
    name = r.string(r.get(top, "name", ""), "name", "")
    description = r.string(r.get(top, "description", "", required=False), "description", "")
    dmin = r.number(r.get(top, "min_fence_distance", ""), "min_fence_distance", 0.0, minimum=0.0)
    dmax = r.number(r.get(top, "max_fence_distance", "", required=False), "max_fence_distance",
                    float("inf"), minimum=0.0)
    priority = r.integer(r.get(top, "priority", "", required=False), "priority", 100)
    if dmin is not None and dmax is not None and dmax < dmin:
        r.problem("max_fence_distance", f"expected at least min_fence_distance ({dmin:g}), got {dmax:g}")
    nodes: list[PatternNode] = []
    seen: set[str] = set()
    for k, n in enumerate(r.list(r.get(top, "nodes", ""), "nodes") or []):
        p = f"nodes[{k}]"
        o = r.object(n, p)
        if o is None:
            continue
        nid = r.string(r.get(o, "id", p), key_path(p, "id"))
        row = r.integer(r.get(o, "row", p), key_path(p, "row"), minimum=0)
        col = r.integer(r.get(o, "col", p), key_path(p, "col"), minimum=0)
        if nid is not None and nid in seen:
            r.problem(key_path(p, "id"), f"duplicate node id {json.dumps(nid)}")
            continue
        if None not in (nid, row, col):
            seen.add(nid)  # type: ignore[arg-type]
            nodes.append(PatternNode(nid, row, col))  # type: ignore[arg-type]
    places = [(n.row, n.col) for n in nodes]
    if len(set(places)) != len(places):
        r.problem("nodes", "expected every node on its own (row, col)")
    edges_raw = r.list(r.get(top, "edges", ""), "edges") or []
    sequence: list[str] = []
    for k, e in enumerate(edges_raw):
        p = f"edges[{k}]"
        if not (isinstance(e, list) and len(e) == 2 and all(isinstance(x, str) for x in e)):
            r.problem(p, f"expected [node id, node id], got {describe(e)}")
            continue
        a, b = e
        for j, x in enumerate((a, b)):
            if x not in seen:
                r.problem(f"{p}[{j}]", f"unknown node {json.dumps(x)}")
        if not sequence:
            sequence = [a, b]
        elif a != sequence[-1]:
            r.problem(p, f"expected the edges to form one chain: this edge should start at "
                         f"{json.dumps(sequence[-1])}, got {json.dumps(a)}")
        else:
            sequence.append(b)
    if sequence and len(set(sequence)) != len(sequence):
        r.problem("edges", "expected a chain that visits each node once")
    if sequence and set(sequence) != seen:
        r.problem("edges", f"expected the chain to visit every node; missing "
                           f"{', '.join(sorted(seen - set(sequence)))}")
    if not edges_raw and isinstance(r.get(top, "edges", "", required=False), list):
        r.problem("edges", "expected at least one edge")
    rank_raw = r.list(r.get(top, "rank", ""), "rank") or []
    rank = [x for x in rank_raw if isinstance(x, str)]
    if len(rank) != len(rank_raw) or sorted(rank) != sorted(seen):
        r.problem("rank", "expected every node id exactly once")
    r.raise_if_problems()
    return SequencePattern(name or "", tuple(nodes), tuple(sequence), float(dmin or 0.0), tuple(rank),
                           float(dmax if dmax is not None else float("inf")),
                           int(priority if priority is not None else 100), description or "", file)


def load_pattern(path: str | Path) -> SequencePattern:
    """Load and validate a ``dp3-pattern/1`` file."""
    return parse_pattern(read_json(path), Path(path).name)


def bundled_patterns() -> list[SequencePattern]:
    """The row-switching patterns shipped in ``dp3_cp/patterns/``, by priority then name."""
    return sorted((load_pattern(f) for f in BUNDLED_DIR.glob("*.json")), key=lambda p: (p.priority, p.name))


def load_patterns(paths: Iterable[str | Path] | None) -> list[SequencePattern]:
    """Patterns from files or folders of ``*.json``; ``None`` gives the bundled ones."""
    if paths is None:
        return bundled_patterns()
    out: list[SequencePattern] = []
    for p in paths:
        p = Path(p)
        if p.is_dir():
            files = sorted(p.glob("*.json"))
            if not files:
                raise InputError(f"{p}: no *.json pattern files in this folder")
            out += [load_pattern(f) for f in files]
        else:
            out.append(load_pattern(p))
    return out


@dataclass(frozen=True)
class PatternMatch:
    """A pattern mapped onto holes: node id -> hole id, and the successor it prescribes for the current hole."""

    pattern: SequencePattern
    mapping: Mapping[str, str]
    current: str  #: the current hole
    successor: str  #: the hole the pattern drills next


def _place(rows: Rows, row_k: int, step: int, from_end: bool, node: PatternNode) -> str | None:
    k = row_k + step * node.row
    if not 0 <= k < len(rows.rows):
        return None
    row = rows.rows[k]
    if node.col >= len(row):
        return None
    return row[len(row) - 1 - node.col] if from_end else row[node.col]


def match_patterns(patterns: Sequence[SequencePattern], rows: Rows, current: str,
                   sequenced: frozenset[str] | set[str], fence: RowEndDistances,
                   rank_tolerance: float = RANK_TOLERANCE_M) -> list[PatternMatch]:
    """Every way a pattern maps onto the holes around ``current`` (see the module docstring).

    ``sequenced``: holes already placed in the sequence (``current`` among them);
    ``fence``: distances (m) from the holes to the geofence along their rows, towards
    either end; a pattern placed at an end of the rows is ranked with the distances
    towards that end. Matches come in the order of ``patterns``.
    """
    row_of = rows.row_of()
    if current not in row_of:
        return []
    row_k = row_of[current]
    out: list[PatternMatch] = []
    for pat in patterns:
        for lattice_row in sorted({n.row for n in pat.nodes}):
            for step in (1, -1):
                base = row_k - step * lattice_row
                for from_end in (False, True):
                    mapping: dict[str, str] = {}
                    for node in pat.nodes:
                        hole = _place(rows, base, step, from_end, node)
                        if hole is None:
                            break
                        mapping[node.id] = hole
                    else:
                        dist = fence.to_end if from_end else fence.to_start
                        m = _check(pat, mapping, current, sequenced, dist, rank_tolerance)
                        if m is not None and m not in out:
                            out.append(m)
    return out


def _check(pat: SequencePattern, mapping: dict[str, str], current: str, sequenced: frozenset[str] | set[str],
           fence_distance: Mapping[str, float], tol: float) -> PatternMatch | None:
    holes = [mapping[n] for n in pat.sequence]
    if current not in holes or holes[-1] == current:
        return None
    i = holes.index(current)
    if any(h not in sequenced for h in holes[:i + 1]) or any(h in sequenced for h in holes[i + 1:]):
        return None
    dist = [fence_distance[mapping[n]] for n in pat.rank]
    if min(dist) < pat.min_fence_distance or min(dist) > pat.max_fence_distance:
        return None
    if any(dist[j + 1] < dist[j] - tol for j in range(len(dist) - 1)):
        return None
    return PatternMatch(pat, dict(mapping), current, holes[i + 1])
