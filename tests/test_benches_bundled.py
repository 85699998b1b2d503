"""The benches shipped in instances/: they load, pass dp3 check (but the infeasible one),
are regenerated exactly from their recorded parameters, and have the promised shape."""
from __future__ import annotations

import json

import numpy as np
import pytest

from dp3_cp.check import check_instance
from dp3_cp.cli.main import main
from dp3_cp.generate import bundled_params, instance_doc, params_from_description, regenerate
from dp3_cp.instance import load_instance

NAMES = sorted(bundled_params())
EXPECTED = {  # name: (holes, rigs)
    "bench27": (27, 3), "bench53": (53, 3), "bench76": (76, 3), "bench91": (91, 2), "bench300": (300, 5),
    "tiny1": (1, 1), "tiny2_row": (2, 1), "tiny4": (4, 2), "tiny8": (8, 2), "tiny_rules": (4, 2),
    "tiny_infeasible": (2, 1),
}


def test_every_bundled_bench_is_in_instances(instances_dir):
    assert set(NAMES) == set(EXPECTED)
    on_disk = {p.stem for p in instances_dir.glob("*.json")}
    assert set(NAMES) <= on_disk


@pytest.mark.parametrize("name", NAMES)
def test_loads_with_expected_counts_and_models_by_name(instances_dir, name):
    path = instances_dir / f"{name}.json"
    inst = load_instance(path)
    assert inst.name == name
    assert (len(inst.targets), len(inst.rigs)) == EXPECTED[name]
    assert "models" not in json.loads(path.read_text())  # models are referenced by name, not embedded
    assert all(r.model == "pitviper-311" for r in inst.rigs)


@pytest.mark.parametrize("name", NAMES)
def test_regenerates_exactly(instances_dir, name):
    path = instances_dir / f"{name}.json"
    inst = load_instance(path)
    assert params_from_description(inst.description) == bundled_params()[name]
    assert instance_doc(regenerate(inst)) == json.loads(path.read_text())


@pytest.mark.parametrize("name", [n for n in NAMES if n != "tiny_infeasible"])
def test_passes_check(instances_dir, name):
    assert check_instance(load_instance(instances_dir / f"{name}.json")) == []


def test_tiny_infeasible_fails_check_naming_its_hole(instances_dir, capsys):
    path = instances_dir / "tiny_infeasible.json"
    problems = check_instance(load_instance(path))
    assert [(p.kind, p.id) for p in problems] == [("hole_no_heading", "T001")]
    assert main(["check", str(path)]) == 3
    err = capsys.readouterr().err
    assert "T001" in err and "T002" not in err


def test_paper_subsets(instances_dir):
    b76, b53, b27 = (load_instance(instances_dir / f"bench{n}.json") for n in (76, 53, 27))
    where = {t.id: (t.x, t.y) for t in b76.targets}
    for sub in (b53, b27):
        assert all(where[t.id] == (t.x, t.y) for t in sub.targets)
    assert {t.id for t in b27.targets} < {t.id for t in b53.targets} < set(where)


def test_paper_bench_shape(instances_dir):
    inst = load_instance(instances_dir / "bench76.json")
    p = np.array([[t.x, t.y] for t in inst.targets])
    rows = np.unique(p[:, 1])
    assert len(rows) == 6
    row0 = np.sort(p[p[:, 1] == rows[0], 0])
    row1 = np.sort(p[p[:, 1] == rows[1], 0])
    assert np.allclose(np.diff(row0), 16.0)  # about 16 m between holes (rig 14.2 m long)
    assert row1[0] - row0[0] == pytest.approx(8.0)  # staggered
    fence = np.array(inst.geofence)
    tight = p[:, 0].min() - fence[:, 0].min()
    open_end = fence[:, 0].max() - p[:, 0].max()
    side = p[:, 1].min() - fence[:, 1].min()
    model = inst.model_of("R1")
    assert model.bit_to_rear < tight <= 18.0  # room for the rig along the row, but tight
    assert 35.0 <= open_end <= 45.0
    assert 15.0 <= side <= 20.0


def test_bench91_rigs_start_by_their_half(instances_dir):
    inst = load_instance(instances_dir / "bench91.json")
    ys = np.unique([t.y for t in inst.targets])
    assert len(ys) == 8
    r1, r2 = inst.rigs
    assert ys[0] - 7 <= r1.start.y <= ys[3] + 7
    assert ys[4] - 7 <= r2.start.y <= ys[7] + 7


def test_tiny_rules_has_each_rule(instances_dir):
    inst = load_instance(instances_dir / "tiny_rules.json")
    assert inst.rules.drill_last and inst.rules.forbid and inst.rules.headings
