"""The bundled JSON Schema files accept what the loaders accept, so other tools can validate too."""
from __future__ import annotations

import jsonschema
import pytest
from referencing import Registry, Resource

from dp3_cp.validate import read_json, schema

NAMES = ("dp3-rig-1", "dp3-instance-1", "dp3-plan-1")


def validator(name: str) -> jsonschema.Draft202012Validator:
    registry = Registry().with_resources(
        (f"{n}.json", Resource.from_contents(schema(n))) for n in NAMES)
    registry = registry.with_resources(
        (schema(n)["$id"], Resource.from_contents(schema(n))) for n in NAMES)
    return jsonschema.Draft202012Validator(schema(name), registry=registry)


@pytest.mark.parametrize("name", NAMES)
def test_schemas_are_valid_draft_2020_12(name):
    jsonschema.Draft202012Validator.check_schema(schema(name))


def test_models_match_the_rig_schema(models_dir):
    v = validator("dp3-rig-1")
    files = sorted(models_dir.glob("*.json"))
    assert files
    for f in files:
        v.validate(read_json(f))


def test_bundled_instances_match_the_instance_schema(instances_dir):
    v = validator("dp3-instance-1")
    files = sorted(instances_dir.rglob("*.json"))
    assert files, "no bundled instances"
    for f in files:
        doc = read_json(f)
        if doc.get("format") == "dp3-instance/1":
            v.validate(doc)


def test_schema_rejects_what_the_loader_rejects(models_dir):
    v = validator("dp3-rig-1")
    doc = read_json(models_dir / "pitviper-311.json")
    doc["length"] = "14.2"
    with pytest.raises(jsonschema.ValidationError):
        v.validate(doc)


def test_plan_schema_accepts_a_saved_plan():
    from dp3_cp.plan import Activity, Move, Plan, RigPlan
    import numpy as np

    legs = (Move("start", "T1", np.array([[0, 0, 0, 0, 1], [1, 0.5, 0, 0, 1]], float)),
            Activity("level", "T1", 1, 61))
    doc = Plan("b", 61.0, (RigPlan("R1", legs),), {"name": "x"}).to_json()
    validator("dp3-plan-1").validate(doc)
    doc["rigs"][0]["legs"][0]["path"][0][4] = 0
    with pytest.raises(jsonschema.ValidationError):
        validator("dp3-plan-1").validate(doc)
