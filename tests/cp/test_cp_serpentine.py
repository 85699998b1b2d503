"""The serpentine constructive solution of the CP planner: row blocks, directions, and a verified
plan on a generated two-rig bench (every plan through the verifier)."""
from __future__ import annotations

import math
import time

import pytest

from dp3_cp.cp.arcs import build_arcs
from dp3_cp.cp.serpentine import _block_sequence, _oriented_rows, _split_rows, serpentines
from dp3_cp.cp.solve import solve_cp
from dp3_cp.generate import GeneratorParams, generate
from dp3_cp.realise import realise
from dp3_cp.verify import verify


@pytest.fixture(scope="module")
def two_rows():
    """2 rows x 6 holes, 2 rigs starting and parking beyond the row ends."""
    return generate(GeneratorParams(name="cp-serpentine-2x6", holes_per_row=(6, 6), rigs=2))


def test_block_sequence_ends_every_block_back_at_the_open_end():
    rows = [["a0", "a1", "a2"], ["b0", "b1", "b2"], ["c0", "c1", "c2"]]  # each from open to tight end
    seq, sense = _block_sequence(rows[:2])
    assert seq == ["a0", "a1", "a2", "b2", "b1", "b0"]
    assert sense == [1, 1, 1, -1, -1, -1]
    seq, sense = _block_sequence(rows)  # odd: drive out along the first row, drill it coming back
    assert seq == ["a2", "a1", "a0", "b0", "b1", "b2", "c2", "c1", "c0"]
    assert seq[-1] == "c0" and sense[-1] == -1


def test_rows_split_into_balanced_even_blocks(bench):
    inst = bench("bench76")  # rows of 14, 13, 13, 13, 12, 11 holes, 3 rigs
    rows, _ = _oriented_rows(inst)
    blocks = _split_rows(inst, rows, 3)
    assert [len(b) for b in blocks] == [2, 2, 2]
    assert [h for b in blocks for r in b for h in r] == [h for r in rows for h in r]
    park_x = sum(r.park.x for r in inst.rigs) / len(inst.rigs)
    xs = {t.id: t.x for t in inst.targets}
    assert all(abs(xs[r[0]] - park_x) < abs(xs[r[-1]] - park_x) for r in rows)  # open end first


def test_serpentine_on_two_rigs_gives_a_verified_plan(two_rows, oracle):
    inst = two_rows
    orc = oracle(inst)
    arcs = build_arcs(inst, orc)
    snake = next(serpentines(inst, orc, arcs))
    assert sorted(h for seq in snake.sequences.values() for h in seq) == sorted(t.id for t in inst.targets)
    pos = {t.id: (t.x, t.y) for t in inst.targets}
    for rig in inst.rigs:
        seq = snake.sequences[rig.id]
        assert seq, "both rigs drill"
        assert len(snake.options[rig.id]) == len(seq) and snake.park[rig.id] is not None
        d = [math.hypot(pos[h][0] - rig.park.x, pos[h][1] - rig.park.y) for h in (seq[0], seq[-1])]
        assert d[1] < d[0], "the rig ends its block at the open end, next to its park pose"
    rz = realise(inst, orc, snake.schedules(inst))
    assert rz.ok
    assert all(v.rule == "rig-overlap" for v in verify(inst, rz.plan))  # only coordination is left
    res = solve_cp(inst, time_limit=10.0, workers=2, seed=0, oracle=orc, target_ttc_s=math.inf)
    assert res.plan is not None and res.time_to_first_s is not None
    assert verify(inst, res.plan) == []
    assert res.lower_bound_s <= res.ttc_s


def test_timed_construction_repairs_pile_cycles_and_verifies_without_cp_sat(bench, oracle):
    """bench76's first row-block candidate routed around own piles only (headings by depth-first
    search) has routes whose motions touch each other's holes both ways round (a cycle of pile
    precedences); the timed construction re-routes around them, times the routes by precedences
    alone and the plan verifies. With the headings by dynamic programming it verifies too."""
    import itertools

    from dp3_cp.cp.serpentine import candidates, timed_construction
    from dp3_cp.cp.space import build_space
    from dp3_cp.cp.timing import time_routes

    inst = bench("bench76")
    orc = oracle(inst)
    arcs = build_arcs(inst, orc)
    space = build_space(inst, orc, arcs)
    cand = next(itertools.islice(candidates(inst), 0, None))
    notes: list[str] = []
    got = timed_construction(inst, orc, arcs, space, cand, log=notes.append, dp=False)
    assert got is not None, notes
    snake, tm = got
    assert any("piles broken" in n for n in notes)  # the first routes could not be timed
    by_dp = timed_construction(inst, orc, arcs, space, cand, dp=True)
    assert by_dp is not None and verify(inst, realise(inst, orc, by_dp[1].schedules).plan) == []
    assert snake.sequences == {r: list(v) for r, v in cand.items()}
    rz = realise(inst, orc, tm.schedules)
    assert rz.ok and not rz.replanned and verify(inst, rz.plan) == []
    assert sorted(h for seq in snake.sequences.values() for h in seq) == sorted(t.id for t in inst.targets)
    assert rz.plan.ttc_s >= tm.nowait_ttc_s - 1e-6
    again = time_routes(inst, orc, arcs, space, {r: (snake.sequences[r], snake.options[r], snake.park[r])
                                                 for r in snake.sequences})
    assert again.ttc_s == tm.ttc_s  # the same routes give the same times


@pytest.fixture(scope="module")
def three_rows():
    """3 rows x 6 holes, 2 rigs starting and parking beyond the row ends (open end)."""
    return generate(GeneratorParams(name="cp-reverse-out-3x6", holes_per_row=(6, 6, 6), rigs=2))


def _reverse_out_candidates(inst):
    from dp3_cp.cp.serpentine import _reverse_out

    rows, _ = _oriented_rows(inst)
    rigs = [r.id for r in inst.rigs]
    model = inst.model_of(rigs[0])
    weights = {t.id: inst.drill_time(t.id, model) + model.level_s + model.delevel_s for t in inst.targets}
    pos = {t.id: (t.x, t.y) for t in inst.targets}

    def distance(r, first, last):
        rg = inst.rig(r)
        return (math.hypot(pos[first][0] - rg.start.x, pos[first][1] - rg.start.y)
                + math.hypot(pos[last][0] - rg.park.x, pos[last][1] - rg.park.y))
    return rows, [_reverse_out(inst, across, rigs, weights, distance) for across in (rows[::-1], rows)]


def test_reverse_out_runs_drill_every_row_piece_back_to_the_open_end(three_rows):
    """Balanced runs; each row piece from its tight-end hole towards the open end; the row two runs
    share: its tight part is the first piece of one run, its open part the last piece of the other."""
    from dp3_cp.cp.serpentine import _both_ends

    rows, cands = _reverse_out_candidates(three_rows)
    assert not _both_ends(three_rows, rows)  # both rigs start beyond the same end
    where = {h: (k, i) for k, row in enumerate(rows) for i, h in enumerate(row)}  # i = 0 at the open end
    for cand in cands:
        assert sorted(h for seq in cand.values() for h in seq) == sorted(where)
        assert max(map(len, cand.values())) - min(map(len, cand.values())) <= 1
        pieces = {r: [[h for h in seq if where[h][0] == k] for k in dict.fromkeys(where[h][0] for h in seq)]
                  for r, seq in cand.items()}
        for r, ps in pieces.items():
            for p in ps:
                assert [where[h][1] for h in p] == sorted((where[h][1] for h in p), reverse=True)
                assert where[p[-1]][1] == 0 or p is ps[0]  # every piece but a tight part ends at the open end
        shared = [k for k in range(len(rows)) if sum(any(where[h][0] == k for h in s) for s in cand.values()) == 2]
        assert len(shared) == 1
        (k,) = shared
        firsts = [ps[0] for ps in pieces.values() if where[ps[0][0]][0] == k]
        lasts = [ps[-1] for ps in pieces.values() if where[ps[-1][0]][0] == k]
        assert len(firsts) == len(lasts) == 1
        assert where[firsts[0][0]][1] == len(rows[k]) - 1  # the tight part, driven through first
        assert where[lasts[0][-1]][1] == 0  # the open part, drilled last


def test_reverse_out_construction_is_timed_without_cp_sat_and_verifies(three_rows, oracle):
    from dp3_cp.cp.serpentine import timed_construction
    from dp3_cp.cp.space import build_space

    inst = three_rows
    orc = oracle(inst)
    arcs = build_arcs(inst, orc)
    space = build_space(inst, orc, arcs)
    _, cands = _reverse_out_candidates(inst)
    for cand in cands:
        got = timed_construction(inst, orc, arcs, space, cand)
        assert got is not None
        snake, tm = got
        assert snake.sequences == cand
        rz = realise(inst, orc, tm.schedules)
        assert rz.ok and verify(inst, rz.plan) == []
        assert sorted(a.target for rp in rz.plan.rigs for a in rp.activities() if a.kind == "drill") == \
            sorted(t.id for t in inst.targets)
        assert rz.plan.ttc_s >= tm.nowait_ttc_s - 1e-6


def test_own_side_blocks_drill_whole_rows_back_towards_each_rigs_own_end(oracle):
    """Two rigs starting and parking at opposite ends of the rows: each takes whole rows, drives in
    from its own end and drills back towards it; the construction is timed and verified."""
    from dp3_cp.cp.serpentine import _both_ends, _own_side_blocks, _preferred, _sense_of, timed_construction
    from dp3_cp.cp.space import build_space
    from dp3_cp.generate import Margins

    inst = generate(GeneratorParams(name="cp-own-side-4x6", holes_per_row=(6, 6, 6, 6), rigs=2,
                                    margins=Margins(x_min=40.0, x_max=40.0), start_sides=("ends", "starts")))
    rows, direction = _oriented_rows(inst)
    assert _both_ends(inst, rows)
    cand = _own_side_blocks(inst, _split_rows(inst, rows, 2))
    assert sorted(h for seq in cand.values() for h in seq) == sorted(t.id for t in inst.targets)
    pos = {t.id: (t.x, t.y) for t in inst.targets}
    row_of = {h: k for k, row in enumerate(rows) for h in row}
    for rig in inst.rigs:
        seq = cand[rig.id]
        mine = list(dict.fromkeys(row_of[h] for h in seq))
        assert len(mine) == 2 and all(sum(row_of[h] == k for h in seq) == len(rows[k]) for k in mine)
        home = (rig.park.x, rig.park.y)
        for k in mine:
            piece = [h for h in seq if row_of[h] == k]
            d = [math.dist(pos[h], home) for h in piece]
            assert d == sorted(d, reverse=True), "from the far end back towards the rig's own end"
    ends = {r.id: r.park.x for r in inst.rigs}
    assert len({round(x) for x in ends.values()}) == 2, "the rigs park at opposite ends"
    # the preferred heading points back along the row at the holes drilled before, whichever way it is listed
    grid = inst.settings.heading_grid_deg()
    for rig in inst.rigs:
        seq = cand[rig.id]
        sense = _sense_of(inst, rows, seq, direction)
        for i in range(1, len(seq)):
            if row_of[seq[i]] != row_of[seq[i - 1]]:
                continue
            first = grid[_preferred(inst, tuple(range(len(grid))), direction, sense[i])[0]]
            back = math.degrees(math.atan2(pos[seq[i - 1]][1] - pos[seq[i]][1], pos[seq[i - 1]][0] - pos[seq[i]][0]))
            assert abs((first - back + 180.0) % 360.0 - 180.0) < 23.0
    orc = oracle(inst)
    arcs = build_arcs(inst, orc)
    got = timed_construction(inst, orc, arcs, build_space(inst, orc, arcs), cand, dp=False)  # depth-first headings
    assert got is not None
    rz = realise(inst, orc, got[1].schedules)
    assert rz.ok and verify(inst, rz.plan) == []


def test_smaller_benches_time_the_row_runs_when_the_serpentines_fail_and_hold_their_plan(three_rows, oracle,
                                                                                           monkeypatch):
    """On a bench of at most ``SERPENTINE_HOLES`` holes whose quick serpentines give no plan, the first
    plan times the large benches' row runs and blocks. Their plan is held aside while the routing has
    its turn (a row run is a poor plan on benches of other shapes); with every serpentine, route built
    backwards and routing round failing here (long rows of small rigs, where the turns at the tight end
    sweep over the neighbours' rows), the plan comes from a row run, verified."""
    from dp3_cp.cp import firstplan
    from dp3_cp.cp.route import Router
    from dp3_cp.cp.serpentine import candidates

    inst = three_rows
    assert len(inst.targets) <= firstplan.SERPENTINE_HOLES
    runs = list(candidates(inst, large=True))
    assert runs[:2] == _reverse_out_candidates(inst)[1]  # the large benches' constructions, in their order
    assert runs[0] not in list(candidates(inst))  # which the smaller benches' own list lacks
    monkeypatch.setattr(firstplan, "serpentines", lambda *a, **k: iter(()))
    monkeypatch.setattr(firstplan, "_backward", lambda *a, **k: None)
    routed = []
    monkeypatch.setattr(Router, "solve", lambda self, *a, **k: routed.append(a) or time.sleep(0.1))  # (no routes)
    notes: list[str] = []
    res = solve_cp(inst, time_limit=10.0, workers=2, seed=0, oracle=oracle(inst), log=notes.append)
    assert res.plan is not None and verify(inst, res.plan) == []
    assert res.stats["stages"].get("row runs") == 1
    held = next(k for k, n in enumerate(notes) if "row runs" in n and "held aside" in n)
    taken = next(k for k, n in enumerate(notes) if "[row runs]" in n)
    assert held < taken and routed  # the routing had its turn in between
    start = float(notes[taken].split("TTC ")[1].split(" s")[0])
    assert res.ttc_s <= start + 0.1  # the improvement starts from it
    # the user had it from the moment it was verified, before the routing's turn: the progress line, the
    # history and the time to the first plan count it from then
    shown = next(k for k, n in enumerate(notes) if "[row runs, held aside]" in n)
    assert shown < taken
    shown_s, taken_s = (float(notes[k].split(" s ")[0]) for k in (shown, taken))
    assert shown_s < taken_s
    assert res.time_to_first_s == pytest.approx(shown_s, abs=0.05)
    assert res.history[0][1] == pytest.approx(start, abs=0.1) and res.history[0][0] == pytest.approx(shown_s, abs=0.05)


def test_a_plan_held_aside_is_shown_at_once_and_taken_when_no_stage_betters_it():
    """``Incumbent.show``: a plan held aside is in the history, the first-plan time, the pool and the
    progress at once, but not the search's best (the stages go on as if it had none); ``take_shown``
    makes it the best when there is none or a worse one, never over a better one."""
    from types import SimpleNamespace

    from dp3_cp.cp.improve import Incumbent

    def plan(ttc: float, hole: str) -> SimpleNamespace:
        return SimpleNamespace(plan=SimpleNamespace(ttc_s=ttc), transitions={"R1": [
            SimpleNamespace(dest=SimpleNamespace(ref=hole, heading=0))]})

    seen: list[dict] = []
    inc = Incumbent(t0=0.0, bound_s=90.0, keep=3, progress=seen.append)
    aside, worse, better = plan(100.0, "A"), plan(120.0, "B"), plan(95.0, "C")
    inc.show(aside, "row runs", construction="its routes")
    assert inc.best is None and inc.first_s is not None and [h[1] for h in inc.history] == [100.0]
    assert seen[-1]["ttc_s"] == 100.0 and inc.pool == [aside]
    assert inc.offer(worse, "routing") and inc.best is worse  # the stages see only their own plans ...
    assert [h[1] for h in inc.history] == [100.0] and seen[-1]["ttc_s"] == 100.0  # ... the user the best
    assert inc.take_shown() and inc.best is aside and inc.construction == "its routes"
    assert inc.stages == {"routing": 1, "row runs": 1} and [h[1] for h in inc.history] == [100.0]
    assert inc.offer(better, "improvement") and [h[1] for h in inc.history] == [100.0, 95.0]
    assert inc.take_shown() and inc.best is better  # never over a better plan
    assert [p.plan.ttc_s for p in inc.pool] == [95.0, 100.0, 120.0]


def test_row_runs_are_not_timed_when_the_serpentines_plan(three_rows, oracle):
    """Where the quick serpentines give a plan, the row runs take no time (the smaller benches' first
    plans stay what they were): in a whole run, the serpentines give a plan and no row run is timed."""
    notes: list[str] = []
    res = solve_cp(three_rows, time_limit=10.0, workers=2, seed=0, oracle=oracle(three_rows), log=notes.append)
    assert res.plan is not None and verify(three_rows, res.plan) == []
    assert "serpentine" in res.stats["stages"]
    assert not any("row runs" in n for n in notes)


def test_a_later_turn_of_the_row_runs_goes_on_after_those_timed_before(three_rows, monkeypatch):
    """The large benches' row runs are timed in turns (the quick one, then the serpentines' turn with
    CP-SAT). Within a turn a construction not timed yet may take ``RUN_S`` (+ ``RUN_PER_HOLE_S`` per
    hole) at most, and those cut short are timed again after the others with all the time left; a
    construction that ran to its end is never timed again, so that one which takes every turn it is
    given does not starve the ones after it. Each construction's outcome is logged."""
    import time as _time

    from dp3_cp.cp import firstplan
    from dp3_cp.cp.improve import Incumbent
    from dp3_cp.cp.serpentine import candidates

    n = len(list(candidates(three_rows, large=True)))
    assert n >= 3
    timed: list[dict] = []
    given: list[float] = []  # the time each timing was given (s)

    def slow_first(instance, oracle, arcs, space, cand, deadline):
        timed.append(cand)
        given.append(deadline - _time.monotonic())
        if len(timed) in (1, n + 1):  # the first construction runs to its deadline and fails, twice
            _time.sleep(max(0.0, deadline - _time.monotonic()))
        return None

    monkeypatch.setattr(firstplan, "timed_construction", slow_first)
    monkeypatch.setattr(firstplan, "RUN_S", 2.0)
    monkeypatch.setattr(firstplan, "RUN_PER_HOLE_S", 0.0)
    lines: list[str] = []
    inc = Incumbent(_time.monotonic(), 0.0, log=lines.append)
    tried: dict[int, bool] = {}
    args = (three_rows, None, None, None, inc, None)
    assert firstplan._timed_rows(*args, _time.monotonic() + 4.0, large=True, tried=tried) is None
    assert len(timed) == n + 1 and timed[-1] == timed[0] and all(c != timed[0] for c in timed[1:n])
    assert given[0] <= 2.0 - 0.5 + 1e-6  # at most RUN_S, not the whole turn
    assert given[-1] > 4.0 - 2.0 - 1.0  # cut, then timed again with all the time left
    assert tried == {0: False, **{k: True for k in range(1, n)}}
    told = [ln.split(" (")[0] for ln in lines]
    assert told == [f"row runs: construction {k + 1}" for k in (*range(n), 0)]
    assert lines[0].endswith("out of time") and lines[-1].endswith("out of time")
    assert all(ln.endswith("no timed routes") for ln in lines[1:-1])
    assert firstplan._timed_rows(*args, _time.monotonic() + 30.0, large=True, tried=tried) is False
    assert len(timed) == n + 2 and timed[-1] == timed[0]  # only the cut one, now to its end
    assert tried == {k: True for k in range(n)}
    assert firstplan._timed_rows(*args, _time.monotonic() + 30.0, large=True, tried=tried) is False
    assert len(timed) == n + 2  # nothing left to time


def test_heading_search_asks_the_oracle_nothing_past_its_deadline(two_rows, oracle):
    """The depth-first heading search of the serpentines gives up at its deadline, and asks the oracle
    no new motion after it even within the hole it is at (each failing query is a full search: one
    hole's asks overran a 19 s turn by 7 s on a 150-hole bench)."""
    import time

    from dp3_cp.cp.headings import Steps, route_headings
    from dp3_cp.motion.api import Endpoint

    inst = two_rows
    orc = oracle(inst)
    arcs = build_arcs(inst, orc)
    rig = inst.rigs[0]
    # the farthest hole first: no start leg into it in the tables, so the search must ask the oracle
    seq = sorted((t.id for t in inst.targets), key=lambda h: -math.hypot(
        inst.target(h).x - rig.start.x, inst.target(h).y - rig.start.y))
    heads = list(range(len(inst.settings.heading_grid_deg())))
    steps = Steps(arcs, orc)
    asked = []
    real = steps.ask
    steps.ask = lambda *a: asked.append(a) or real(*a)
    deadline = time.monotonic() + 0.2

    def late(i, h):  # the deadline passes while the search is at its first hole
        time.sleep(max(0.0, deadline - time.monotonic()) + 0.01)
        return heads

    assert route_headings(inst, steps, rig.id, seq, late, deadline=deadline) is None
    assert asked == []
    route_headings(inst, steps, rig.id, seq, lambda i, h: heads, deadline=time.monotonic() + 60.0)
    assert asked and asked[0][1] == Endpoint.start(rig.id)  # with time, the same search asks for the start leg


def test_tight_rows_add_the_lines_across_first_and_a_candidate_keeps_its_own_set():
    """On c54 (2.9 m wide rigs, rows 3.0 m apart: a rig on a row touches both neighbour rows' piles) the lines
    across the rows come first, then the rows; on a Pit Viper bench with room between its rows the rows
    alone. A candidate runs along the set holding most of its consecutive holes, the rows on a tie."""
    from pathlib import Path

    from dp3_cp.cp.serpentine import _row_sets, _rows_of
    from dp3_cp.instance import load_instance

    corpus = Path(__file__).resolve().parents[2] / "instances" / "corpus"
    tight = load_instance(corpus / "c54_small_rigs_43h2r.json")
    sets = _row_sets(tight)
    assert len(sets) == 2 and sets[1] == _oriented_rows(tight)
    across, rows = sets[0][0], sets[1][0]
    assert {h for line in across for h in line} == {t.id for t in tight.targets}
    assert _rows_of(sets, {"R1": list(across[0]) + list(across[1])}) == 0
    assert _rows_of(sets, {"R1": list(rows[0])}) == 1
    assert _rows_of(sets, {"R1": [rows[0][0]]}) == 1  # nothing consecutive: a tie
    roomy = load_instance(corpus / "c02_rotated_35h3r.json")
    assert _row_sets(roomy) == [_oriented_rows(roomy)]
