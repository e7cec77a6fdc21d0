"""The JSON Schemas and the Markdown reference of the file formats: generated from the
validation models, they accept every shipped file, refuse what the models refuse, carry a
description and a unit for the keys, and the committed reference is the one the models give
today (regenerate with ``flexoc schema --markdown docs/reference``)."""

import json
from pathlib import Path

import jsonschema
import pytest

from flexoc.cli import main
from flexoc.config import load_robot_spec
from flexoc.config._yaml import read_yaml
from flexoc.config.schema import FORMATS, PROBLEM_FORMATS, json_schema
from flexoc.docs import reference_files
from flexoc.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "docs" / "reference"
SHIPPED = sorted((ROOT / "configs").glob("*.yaml")) + sorted((ROOT / "problems").glob("*.yaml"))


def as_json(data):
    """YAML data as an editor's schema validator sees it (keys as text: `1:` is "1")."""
    return json.loads(json.dumps(data))


def format_of(path: Path, data: dict) -> str:
    if path.name.endswith(".flex.yaml"):
        return "flex"
    if "kind" not in data:
        return "robot"
    return "sweep" if data["kind"] == "simulate" and "sweep" in data else data["kind"]


def validator(kind):
    schema = json_schema(kind)
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


def test_committed_reference_is_what_the_models_give():
    expected = reference_files()
    committed = {p.name for p in REFERENCE.iterdir()}
    assert committed == set(expected), "docs/reference holds other files than the generator writes"
    stale = [name for name, text in expected.items() if (REFERENCE / name).read_text() != text]
    assert not stale, (f"docs/reference is stale ({', '.join(stale)}): a model in flexoc/config changed; run "
                       "`flexoc schema --markdown docs/reference` and commit the result")


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_every_shipped_file_passes_its_schema(path):
    data = as_json(read_yaml(path, kind="test"))
    kind = format_of(path, data)
    for schema in (kind, "problem") if kind in (*PROBLEM_FORMATS, "sweep") else (kind,):
        errors = [f"{'.'.join(map(str, e.path))}: {e.message}" for e in validator(schema).iter_errors(data)]
        assert not errors, f"{path.name} against the {schema} schema: {errors}"


ROBOT = {"name": "arm", "joints": [{"type": "flexible", "stiffness": 50.0, "rotor_inertia": 1e-3}],
         "links": [{"rigid": True, "length": 1.0, "mass": 1.0, "inertia": [0.1, 0.1, 0.1, 0, 0, 0]}]}


@pytest.mark.parametrize("change, key", [
    ({"joints": [{"type": "flexible", "stiffness": -5.0, "rotor_inertia": 1e-3}]}, "stiffness"),
    ({"joints": [{"type": "springy"}]}, "type"),
    ({"gravity": [0, 0]}, "gravity"),
    ({"lenght": 1.0}, "lenght"),
    ({"links": [{"rigid": True, "length": 1.0, "mass": 1.0, "inertia": [0.1, 0.1]}]}, "inertia"),
    ({"links": [{"length": 1.0, "mass_per_length": 1.0, "modes": {"bending_y": 21}}]}, "bending_y"),
])
def test_the_schema_refuses_what_the_robot_file_model_refuses(change, key):
    data = {**ROBOT, **change}
    with pytest.raises(ConfigError, match=key):
        load_robot_spec(data)
    errors = list(validator("robot").iter_errors(as_json(data)))
    assert errors, f"the schema accepts {change}"
    assert any(key in json.dumps(list(e.path)) + e.message + json.dumps(e.instance, default=str)
               for err in errors for e in [err, *err.context]), [e.message for e in errors]


def test_six_entry_and_3x3_inertias_are_both_schema_valid():
    six = {**ROBOT}
    nested = {**ROBOT, "links": [{"rigid": True, "length": 1.0, "mass": 1.0,
                                  "inertia": [[0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.1]]}]}
    for data in (six, nested):
        load_robot_spec(data)
        assert not list(validator("robot").iter_errors(as_json(data)))


def test_the_problem_schema_picks_the_kind():
    problem = validator("problem")
    simulate = {"kind": "simulate", "name": "x", "robot": "arm.yaml", "t_final": 1.0}
    assert not list(problem.iter_errors(simulate))
    assert list(problem.iter_errors({**simulate, "task": {"circle": {}}}))       # an inverse key in a simulation
    assert list(problem.iter_errors({**simulate, "kind": "simulation"}))
    assert not list(problem.iter_errors({**simulate, "limits": {"max_wall_time": 60}}))
    assert list(problem.iter_errors({**simulate, "limits": {"max_wall_time": -1}}))


def described(schema):
    """Keys of every object of a schema without a description (of their own or their object's)."""
    defs = schema.get("$defs", {})
    missing = []
    for name, node in [("top level", schema), *defs.items()]:
        for obj in [node, *(o for o in node.get("anyOf", []) if "properties" in o)]:
            for key, prop in obj.get("properties", {}).items():
                text = prop.get("description", "")
                refs = [o["$ref"] for o in [prop, *prop.get("anyOf", [])] if "$ref" in o]
                if (not text or text.startswith("Unit:")) and not (refs and defs[refs[0][8:]].get("description")):
                    missing.append(f"{name}: {key}")
    return missing


@pytest.mark.parametrize("kind", FORMATS)
def test_every_key_is_described(kind):
    assert not described(json_schema(kind)), "keys without a docstring in their model"


def test_units_come_from_the_unit_tables_and_fields_may_state_their_own():
    robot = json_schema("robot")["$defs"]
    assert robot["JointIn"]["properties"]["stiffness"]["x-unit"] == "N·m/rad"
    assert robot["FlexibleLinkIn"]["properties"]["EIz"]["x-unit"] == "N·m^2"
    assert robot["JointIn"]["properties"]["stiffness"]["description"].endswith("Unit: N·m/rad.")
    simulate = json_schema("simulate")
    assert simulate["properties"]["t_final"]["x-unit"] == "s"
    rates = json_schema("campbell")["$defs"]["RateRangeIn"]["properties"]
    assert rates["from"]["x-unit"] == rates["to"]["x-unit"] == "rad/s"        # not the "s" of torque windows


def test_cli_prints_a_schema_and_writes_the_reference(tmp_path, capsys):
    assert main(["schema", "robot"]) == 0
    assert json.loads(capsys.readouterr().out)["required"] == ["name", "joints", "links"]
    assert main(["schema", "--markdown", str(tmp_path / "ref")]) == 0
    assert (tmp_path / "ref" / "robot.md").read_text() == (REFERENCE / "robot.md").read_text()
    with pytest.raises(SystemExit) as exit_:
        main(["schema", "robots"])
    assert exit_.value.code == 2
