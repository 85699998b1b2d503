"""``dp3 generate``: options, --from/--params/--bundled, exit codes, --force."""
from __future__ import annotations

import json

import numpy as np

from dp3_cp.cli.main import main
from dp3_cp.instance import load_instance


def test_generate_from_options(tmp_path, capsys):
    out = tmp_path / "b.json"
    rc = main(["generate", "-o", str(out), "--rows", "3", "--holes-per-row", "4", "--pattern", "square",
               "--spacing", "10", "--burden", "8", "--rigs", "2", "--margins", "15,40,18,18",
               "--obstacle=-14,-10,-12,30", "--depth", "20", "--purpose", "cli test"])
    assert rc == 0
    assert "b.json: b: 12 holes, 2 rigs" in capsys.readouterr().out
    inst = load_instance(out)
    assert inst.name == "b" and len(inst.targets) == 12 and len(inst.rigs) == 2 and len(inst.obstacles) == 1
    p = np.array([[t.x, t.y] for t in inst.targets])
    assert np.allclose(np.unique(p[:, 0]), [0, 10, 20, 30]) and np.allclose(np.unique(p[:, 1]), [0, 8, 16])
    assert all(t.depth == 20 for t in inst.targets)
    assert inst.description.startswith("cli test.")


def test_per_row_counts_and_subset(tmp_path):
    out = tmp_path / "s.json"
    assert main(["generate", "-o", str(out), "--holes-per-row", "3,2,3", "--subset-rows", "2,3"]) == 0
    assert [t.id for t in load_instance(out).targets] == ["T004", "T005", "T006", "T007", "T008"]


def test_never_overwrites_without_force(tmp_path, capsys):
    out = tmp_path / "b.json"
    out.write_text("precious")
    assert main(["generate", "-o", str(out), "--holes-per-row", "2"]) == 5
    assert out.read_text() == "precious"
    assert "--force" in capsys.readouterr().err
    assert main(["generate", "-o", str(out), "--holes-per-row", "2", "--force"]) == 0
    assert len(load_instance(out).targets) == 2


def test_from_instance_regenerates_the_same_file(tmp_path, instances_dir):
    out = tmp_path / "again.json"
    assert main(["generate", "--from", str(instances_dir / "bench300.json"), "-o", str(out)]) == 0
    assert json.loads(out.read_text()) == json.loads((instances_dir / "bench300.json").read_text())


def test_bundled_matches_instances(tmp_path, instances_dir):
    out = tmp_path / "t.json"
    assert main(["generate", "--bundled", "tiny_rules", "-o", str(out)]) == 0
    assert out.read_text() == (instances_dir / "tiny_rules.json").read_text()


def test_params_file_and_override(tmp_path):
    params = tmp_path / "p.json"
    params.write_text(json.dumps({"name": "pp", "holes_per_row": [3, 3], "rigs": 1, "seed": 5, "jitter": 0.5}))
    out = tmp_path / "pp.json"
    assert main(["generate", "--params", str(params), "--rigs", "2", "-o", str(out)]) == 0
    inst = load_instance(out)
    assert inst.name == "pp" and len(inst.rigs) == 2 and len(inst.targets) == 6


def test_malformed_params_json_exits_2_without_traceback(tmp_path, capsys):
    params = tmp_path / "p.json"
    params.write_text('{"holes_per_row": [3, ')
    assert main(["generate", "--params", str(params), "-o", str(tmp_path / "x.json")]) == 2
    err = capsys.readouterr().err
    assert "p.json" in err and "not valid JSON" in err and "Traceback" not in err
    assert not (tmp_path / "x.json").exists()


def test_bad_parameter_names_its_key(tmp_path, capsys):
    params = tmp_path / "p.json"
    params.write_text(json.dumps({"name": "x", "holes_per_row": [3, "4"], "burden": "wide"}))
    assert main(["generate", "--params", str(params), "-o", str(tmp_path / "x.json")]) == 2
    err = capsys.readouterr().err
    assert 'holes_per_row[1]: expected a whole number, got "4"' in err
    assert 'burden: expected a number, got "wide"' in err


def test_infeasible_layout_exits_2_naming_the_parameter(tmp_path, capsys):
    rc = main(["generate", "-o", str(tmp_path / "x.json"), "--holes-per-row", "2", "--rigs", "6"])
    assert rc == 2
    assert "rigs:" in capsys.readouterr().err


def test_margins_need_four_numbers(tmp_path, capsys):
    assert main(["generate", "-o", str(tmp_path / "x.json"), "--holes-per-row", "2", "--margins", "1,2"]) == 2
    assert "--margins" in capsys.readouterr().err


def test_from_a_hand_made_bench_is_an_input_error(tmp_path, capsys):
    doc = {"format": "dp3-instance/1", "name": "h", "description": "by hand",
           "geofence": [[-20, -20], [60, -20], [60, 40], [-20, 40]], "targets": [{"id": "T1", "x": 0, "y": 0}],
           "rigs": [{"id": "R1", "model": "pitviper-311", "start": {"x": 40, "y": 0, "heading_deg": 180},
                     "park": {"x": 40, "y": 10, "heading_deg": 180}}]}
    src = tmp_path / "h.json"
    src.write_text(json.dumps(doc))
    assert main(["generate", "--from", str(src), "-o", str(tmp_path / "x.json")]) == 2
    assert "h.json: description:" in capsys.readouterr().err
