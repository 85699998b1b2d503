"""Allocation value ordering: contiguous runs per rig, balanced, starting and ending in open areas."""
from __future__ import annotations

from hypothesis import given, settings, strategies as st

from dp3_cp.search.allocation import MAX_IMBALANCE, allocations, contiguous_splits, open_cuts


def is_contiguous_partition(order, runs):
    flat = [h for r in runs for h in r]
    return flat == list(order)


@settings(max_examples=25, deadline=None)
@given(n=st.integers(1, 40), k=st.integers(1, 4))
def test_splits_are_contiguous_and_balanced_first(n, k):
    order = [f"H{i}" for i in range(n)]
    splits = contiguous_splits(order, k)
    assert splits
    for runs, imbalance, _ in splits:
        assert is_contiguous_partition(order, runs) and len(runs) == min(k, n)
    best_runs, best_imb, _ = splits[0]
    sizes = [len(r) for r in best_runs]
    assert max(sizes) - min(sizes) <= 1  # evenly shared
    assert best_imb == min(s[1] for s in splits)


def test_open_ends_preferred_among_equally_balanced_splits():
    order = [f"H{i}" for i in range(12)]
    # cuts at 6 are balanced; the holes around a cut at 5 or 7 are open, not those at 6
    open_set = {"H0", "H11", "H5", "H4"}
    runs, imb, closed = contiguous_splits(order, 2, open_set=open_set)[0]
    assert runs[0][-1] in open_set or runs[1][0] in open_set
    # open ends come before balance: the best split has the fewest closed ends
    splits = contiguous_splits(order, 2, open_set={"H0", "H11", "H4", "H3"})
    assert splits[0][2] == min(s[2] for s in splits) == 0


def test_weights_balance_the_work_not_the_count():
    order = [f"H{i}" for i in range(10)]
    weights = {h: (4.0 if i < 2 else 1.0) for i, h in enumerate(order)}  # two long holes first
    runs, _, _ = contiguous_splits(order, 2, weights=weights)[0]
    work = [sum(weights[h] for h in r) for r in runs]
    assert work == [8.0, 8.0] and len(runs[0]) == 2


def test_allocations_assign_runs_to_nearest_rigs_and_respect_forbid():
    order = [f"H{i}" for i in range(9)]
    pos = {h: (10.0 * i, 0.0) for i, h in enumerate(order)}
    starts = {"R1": (90.0, 0.0), "R2": (0.0, 0.0), "R3": (45.0, 0.0)}

    def dist(rig, first, last):
        (sx, sy), (fx, fy), (lx, ly) = starts[rig], pos[first], pos[last]
        return abs(sx - fx) + abs(sy - fy) + abs(sx - lx) + abs(sy - ly)

    allocs = list(allocations(order, ["R1", "R2", "R3"], distance=dist))
    best = allocs[0]
    assert set(best.runs) == {"R1", "R2", "R3"}
    assert best.runs["R2"] == ("H0", "H1", "H2") and best.runs["R1"] == ("H6", "H7", "H8")
    assert sorted(best.rig_of()) == sorted(order)
    # R2 may not drill H1: no allocation gives it H1
    allocs = list(allocations(order, ["R1", "R2", "R3"], distance=dist, may_drill=lambda r, h: (r, h) != ("R2", "H1")))
    assert allocs and all(a.rig_of()["H1"] != "R2" for a in allocs)
    # every rig works first, even when a single open-ended run (one rig, the others idle) has
    # better placed ends; among splits of every rig, open ends win within the imbalance limit,
    # and the single run still comes, after them
    vals = list(allocations(order, ["R1", "R2", "R3"], distance=dist, open_set={"H0", "H8"}))
    sizes = [sorted(len(r) for r in a.runs.values()) for a in vals]
    assert sizes[0] == [3, 3, 3] and vals[0].imbalance <= MAX_IMBALANCE
    first_idle = next(i for i, sz in enumerate(sizes) if 0 in sz)
    assert all(0 not in sz for sz in sizes[:first_idle]) and [0, 0, 9] in sizes[first_idle:]
    late = [a.imbalance > MAX_IMBALANCE for a in vals[:first_idle]]  # e.g. the open-ended 1 / 7 / 1
    assert late == sorted(late) and any(late)
    # fewer holes than rigs: the rig left over gets an empty run
    few = list(allocations(["H0", "H1"], ["R1", "R2", "R3"], distance=dist))[0]
    assert sorted(len(r) for r in few.runs.values()) == [0, 1, 1]


def test_runs_a_rig_cannot_take_are_not_proposed_and_the_next_nearest_rig_is():
    order = [f"H{i}" for i in range(9)]
    pos = {h: (10.0 * i, 0.0) for i, h in enumerate(order)}
    starts = {"R1": (90.0, 0.0), "R2": (0.0, 0.0), "R3": (45.0, 0.0)}

    def dist(rig, first, last):
        return abs(starts[rig][0] - pos[first][0]) + abs(starts[rig][0] - pos[last][0])

    def may_take(rig, run):  # R2 cannot take a run that ends at H2 (say, no way out of H2 to its park)
        return not (rig == "R2" and run[-1] == "H2")

    base = list(allocations(order, ["R1", "R2", "R3"], distance=dist, per_split=1))
    got = list(allocations(order, ["R1", "R2", "R3"], distance=dist, per_split=1, may_take=may_take))
    assert base[0].runs["R2"] == ("H0", "H1", "H2")  # the nearest rig, refused below
    assert got and all(may_take(r, run) for a in got for r, run in a.runs.items() if run)
    # the same split still comes first, with the nearest rig that may take each run
    assert sorted(got[0].runs.values()) == sorted(base[0].runs.values()) and got[0].runs["R2"] != ("H0", "H1", "H2")
    # with every permutation allowed per split, refusing is filtering: same proposals, same order
    every = list(allocations(order, ["R1", "R2", "R3"], distance=dist, per_split=6))
    assert list(allocations(order, ["R1", "R2", "R3"], distance=dist, per_split=6, may_take=may_take)) == \
        [a for a in every if all(may_take(r, run) for r, run in a.runs.items() if run)]


def test_unbalanced_split_at_an_open_cut_comes_first():
    # four rows of three holes driven as a serpentine from the open east end (bench53 in small):
    # the open holes are the rows' east ends; 3 rigs
    rows = [["A2", "A1", "A0"], ["B0", "B1", "B2"], ["C2", "C1", "C0"], ["D0", "D1", "D2"]]
    order = [h for r in rows for h in r]
    open_set = {"A2", "B2", "C2", "D2"}
    assert open_cuts(order, open_set) == {6}
    # the cut at 6 is outside the window of the balanced cuts (4 and 8, +- 1), yet tried
    splits = contiguous_splits(order, 3, open_set=open_set, window=1)
    assert any(len(s[0][0]) == 3 and len(s[0][1]) == 3 for s in splits)
    first = next(allocations(order, ["R1", "R2", "R3"], open_set=open_set, window=1))
    assert sorted(len(r) for r in first.runs.values()) == [3, 3, 6]
    assert first.imbalance > MAX_IMBALANCE and first.closed_ends == 2
    runs = sorted(first.runs.values(), key=lambda r: order.index(r[0]))
    assert runs[1][-1] == "B2" and runs[2][0] == "C2"


def test_many_rigs_on_a_long_order_enumerate_a_bounded_number_of_splits():
    from dp3_cp.runs import MAX_SPLITS

    order = [f"H{i}" for i in range(240)]
    open_set = set(order[::3])  # open cuts everywhere (a pattern open on a long side)
    splits = contiguous_splits(order, 5, open_set=open_set, required={100})
    assert 0 < len(splits) <= MAX_SPLITS
    assert all(is_contiguous_partition(order, runs) and len(runs) == 5 for runs, _, _ in splits)
    assert all(100 in {sum(map(len, runs[:j])) for j in range(1, 5)} for runs, _, _ in splits)
    sizes = [len(r) for r in splits[0][0]]
    assert max(sizes) - min(sizes) <= 12  # still close to balanced first


def test_many_rigs_keep_the_open_cuts_near_the_balanced_ones():
    """With too many combinations to enumerate, each cut keeps the open cuts within its window before the
    other positions nearest its balanced one: on rows of 11 and 12 holes driven as a serpentine for 6
    rigs (c43 in the corpus), the best split cuts only where one row ends and the next begins, both open."""
    rows, k = [], 0
    for r in range(15):
        n = 12 if r % 2 == 0 else 11
        rows.append([f"H{k + i}" for i in range(n)])
        k += n
    order = [h for row in rows for h in row]
    open_set = {row[0] for row in rows} | {row[-1] for row in rows}
    splits = contiguous_splits(order, 6, open_set=open_set)
    runs, imbalance, closed = splits[0]
    assert closed == 0 and imbalance <= MAX_IMBALANCE
    assert all(run[0] in open_set and run[-1] in open_set for run in runs)
