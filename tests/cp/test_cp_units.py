"""CP planner parts that need no motion oracle: time scaling, the lower bound, the row sweep, the pairs of
items that meet in space."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import shapely
from hypothesis import given, settings, strategies as st

from dp3_cp.cp import scaling
from dp3_cp.cp.bounds import lower_bound
from dp3_cp.cp.conflicts import meeting_spans
from dp3_cp.cp.model import Item
from dp3_cp.cp.construct import assign_blocks, sweep_order
from dp3_cp.instance import Instance, Pose, Rig, Rules, Target, load_rig_model

MODELS = Path(__file__).resolve().parent.parent.parent / "models"


def _bench(targets, rigs, rules=Rules()) -> Instance:
    model = load_rig_model(MODELS / "pitviper-311.json")
    fence = ((-200.0, -200.0), (200.0, -200.0), (200.0, 200.0), (-200.0, 200.0))
    return Instance("unit", fence, tuple(targets), tuple(rigs), {model.name: model}, rules=rules)


@settings(max_examples=200, deadline=None)
@given(st.floats(min_value=0.0, max_value=1e6, allow_nan=False))
def test_scaling_rounds_durations_up_and_bounds_down(s):
    assert scaling.seconds(scaling.up(s)) >= s - 1e-9
    assert scaling.seconds(scaling.down(s)) <= s + 1e-9
    assert scaling.up(s) - scaling.down(s) in (0, 1)


def test_bound_of_one_hole_is_the_straight_legs_plus_nominal_dwell():
    t = Target("T1", 0.0, 0.0, 15.0)
    rig = Rig("R1", "pitviper-311", Pose.from_deg(-40.0, 0.0, 0.0), Pose.from_deg(30.0, 0.0, 0.0))
    inst = _bench([t], [rig])
    m = inst.models["pitviper-311"]
    expected = (40.0 + 30.0) / max(m.max_speed, m.reverse_speed) + m.level_s + m.drill_time(15.0) + m.delevel_s
    b = lower_bound(inst)
    assert not b.infeasible
    assert expected - 0.2 <= b.ttc_s <= expected + 1e-9


def test_bound_balances_the_work_over_the_rigs():
    targets = [Target(f"T{k}", 16.0 * k, 0.0, 15.0) for k in range(5)]
    rigs = [Rig(f"R{k}", "pitviper-311", Pose.from_deg(-30.0, 10.0 * k, 0.0), Pose.from_deg(-30.0, 10.0 * k + 5, 0.0))
            for k in range(2)]
    inst = _bench(targets, rigs)
    m = inst.models["pitviper-311"]
    dwell = m.level_s + m.drill_time(15.0) + m.delevel_s
    b = lower_bound(inst)
    assert b.ttc_s >= 3 * dwell  # five equal holes on two rigs: one rig drills three
    assert b.ttc_s < 5 * dwell


def test_bound_reports_a_hole_no_rig_may_drill():
    t = Target("T1", 0.0, 0.0, 15.0)
    rig = Rig("R1", "pitviper-311", Pose.from_deg(-40.0, 0.0, 0.0), Pose.from_deg(30.0, 0.0, 0.0))
    inst = _bench([t], [rig], Rules(forbid={"R1": frozenset({"T1"})}))
    assert lower_bound(inst).infeasible


def test_row_sweep_is_a_serpentine_split_into_contiguous_blocks():
    targets = [Target(f"T{r}{c}", 16.0 * c, 14.0 * r, 15.0) for r in range(3) for c in range(4)]
    rigs = [Rig("R1", "pitviper-311", Pose.from_deg(-30.0, 0.0, 0.0), Pose.from_deg(-30.0, 5.0, 0.0)),
            Rig("R2", "pitviper-311", Pose.from_deg(-30.0, 28.0, 0.0), Pose.from_deg(-30.0, 33.0, 0.0))]
    inst = _bench(targets, rigs)
    order = sweep_order(inst)
    assert sorted(order) == sorted(t.id for t in targets)
    rows = [o[1] for o in order]  # row digit of the id
    assert rows == sorted(rows) or rows == sorted(rows, reverse=True)
    pos = {t.id: (t.x, t.y) for t in targets}
    steps = [math.dist(pos[a], pos[b]) for a, b in zip(order[:-1], order[1:])]
    assert max(steps) <= 16.0 + 1e-9  # serpentine: row ends join their neighbours
    blocks = assign_blocks(inst, order)
    assert sorted(len(b) for b in blocks.values()) == [6, 6]
    assert sorted(h for b in blocks.values() for h in b) == sorted(order)
    assert blocks["R1"][0][1] == "0" or blocks["R1"][-1][1] == "0"  # R1 (bottom) sweeps the bottom half


def test_meeting_spans_are_every_pair_of_other_owners_whose_polygons_meet(monkeypatch):
    """Crowded polygons of three rigs (long overlapping pieces of one rig's motion, stands, rotated boxes
    whose bounding boxes meet where they do not): the spans equal those of testing every pair of
    polygons of different owners, widened the same way, with and without stand pairs, and the same in
    the same order when the query goes in small blocks."""
    import dp3_cp.cp.conflicts as conflicts
    rng = np.random.default_rng(7)
    geoms, owner, item_of, win = [], [], [], []
    for r in range(3):
        for m in range(6):  # a motion: pieces along a line, each overlapping the next
            x, y, h = rng.uniform(0, 40, 2).tolist() + [rng.uniform(0, math.pi)]
            for k in range(5):
                c = shapely.Point(x + 3 * k * math.cos(h), y + 3 * k * math.sin(h))
                box = shapely.affinity.rotate(shapely.box(-2.5, -1, 2.5, 1), h, origin=(0, 0), use_radians=True)
                geoms.append(shapely.affinity.translate(box, c.x, c.y))
                owner.append(r), item_of.append(Item("move", f"R{r}", f"m{m}")), win.append((10 * k, 10 * k + 15))
        for j in range(8):  # stands
            x, y = rng.uniform(0, 40, 2)
            geoms.append(shapely.box(x - 1.5, y - 1.5, x + 1.5, y + 1.5))
            owner.append(r), item_of.append(Item("dwell", f"T{r}{j}", 0)), win.append(None)
    boxes = [shapely.box(*g.bounds) for g in geoms]
    assert any(owner[i] != owner[j] and boxes[i].intersects(boxes[j]) and not geoms[i].intersects(geoms[j])
               for i in range(len(geoms)) for j in range(i))  # the polygons decide, not their boxes
    for stands in (False, True):
        want: dict = {}
        for i in range(len(geoms)):
            for j in range(i + 1, len(geoms)):
                (p, a), (q, b) = sorted(((i, item_of[i]), (j, item_of[j])),
                                        key=lambda pi: (pi[1].kind, pi[1].a, str(pi[1].b)))
                if owner[p] == owner[q] or not geoms[p].intersects(geoms[q]):
                    continue
                if not stands and a.kind == b.kind == "dwell":
                    continue
                if win[p] is not None and win[q] is not None:
                    want[(a, b, win[p], win[q])] = [win[p], win[q]]
                    continue
                sp = want.setdefault((a, b), [None, None])
                for k, w in ((0, win[p]), (1, win[q])):
                    sp[k] = None if w is None else w if sp[k] is None else (min(sp[k][0], w[0]), max(sp[k][1], w[1]))
        got = meeting_spans(geoms, owner, item_of, win, stands=stands)
        assert got == want
        with monkeypatch.context() as m:
            m.setattr(conflicts, "QUERY_BLOCK", 7)
            assert list(meeting_spans(geoms, owner, item_of, win, stands=stands).items()) == list(got.items())
        assert any(k[0].kind == k[1].kind == "move" for k in got) and any(len(k) == 2 for k in got)
        assert any(k[0].kind == k[1].kind == "dwell" for k in got) == stands
