"""JSON Schema of every file format, generated from the validation models themselves.

``flexoc schema KIND`` prints one (``robot``, ``flex``, ``simulate``, ``sweep``, ``inverse``,
``ocp``, ``campbell``, ``robustness``, or ``problem`` for any problem file): editors validate and complete
YAML with it (VS Code's YAML extension: ``"yaml.schemas": {"docs/reference/robot.schema.json":
"configs/*.yaml"}``). The models of :mod:`flexoc.config` are the one source: their types,
bounds and defaults, their attribute docstrings as descriptions, and the SI unit of each
key (a field's own ``x-unit``, else :func:`flexoc.config.problem_base.key_unit`) as
``x-unit`` and at the end of its description. :mod:`flexoc.docs` writes the Markdown
reference from the same schemas.

The schema checks what a file says key by key; rules between keys (a flexible joint needs a
stiffness, one link per joint, a time grid that divides t_final) and the values of free-form
keys (inputs, tasks, metrics) are checked by ``flexoc check``, which a file must pass too.

>>> sorted(json_schema("robot")["required"])
['joints', 'links', 'name']
"""

from __future__ import annotations

import re

from pydantic.json_schema import GenerateJsonSchema

from flexoc.config.campbell_file import CampbellProblemFileIn
from flexoc.config.flex_file import FlexFileIn
from flexoc.config.inverse_file import InverseProblemFileIn
from flexoc.config.limits import Limits
from flexoc.config.ocp_file import OCPProblemFileIn
from flexoc.config.problem_base import key_unit
from flexoc.config.robot import RobotFileIn
from flexoc.config.robustness_file import RobustnessProblemFileIn
from flexoc.config.simulate_file import ProblemFileIn

__all__ = ["FORMATS", "PROBLEM_FORMATS", "clean_text", "json_schema"]

#: format name -> (input model, what the file is, where such files live)
FORMATS = {
    "robot": (RobotFileIn, "Robot file: a serial chain of rigid or flexible joints and links", "configs/*.yaml"),
    "flex": (FlexFileIn, "Flexibility side-car of a URDF robot", "configs/*.flex.yaml"),
    "simulate": (ProblemFileIn, "Simulation problem file (kind: simulate)", "problems/*.yaml"),
    "sweep": (ProblemFileIn, "Parameter-sweep problem file (kind: simulate with a sweep section; flexoc sweep)",
              "problems/*.yaml"),
    "inverse": (InverseProblemFileIn, "Inverse-dynamics problem file (kind: inverse)", "problems/*.yaml"),
    "ocp": (OCPProblemFileIn, "Optimal-control problem file (kind: ocp)", "problems/*.yaml"),
    "campbell": (CampbellProblemFileIn, "Campbell-diagram problem file (kind: campbell)", "problems/*.yaml"),
    "robustness": (RobustnessProblemFileIn, "Robustness-study problem file (kind: robustness)", "problems/*.yaml"),
}

#: the formats that are problem files (they take a ``limits`` section; ``problem`` is any of them)
PROBLEM_FORMATS = ("simulate", "inverse", "ocp", "campbell", "robustness")

DIALECT = "https://json-schema.org/draft/2020-12/schema"


class _WithFactoryDefaults(GenerateJsonSchema):
    """Pydantic's generator, also writing the defaults that come from a factory ([] and {})."""

    def default_schema(self, schema):
        if "default_factory" in schema and not schema.get("default_factory_takes_data"):
            schema = {**schema, "default": schema["default_factory"]()}
            schema.pop("default_factory")
        return super().default_schema(schema)


def json_schema(kind: str) -> dict:
    """The JSON Schema (draft 2020-12) of a file format of :data:`FORMATS`, or ``problem``
    (any problem file, chosen by its ``kind``)."""
    if kind == "problem":
        return _any_problem()
    if kind not in FORMATS:
        raise KeyError(f"unknown file format {kind!r}; formats are {', '.join([*FORMATS, 'problem'])}")
    model, title, _ = FORMATS[kind]
    schema = model.model_json_schema(schema_generator=_WithFactoryDefaults)
    defs = schema.setdefault("$defs", {})
    if kind in PROBLEM_FORMATS or kind == "sweep":
        limits = Limits.model_json_schema(schema_generator=_WithFactoryDefaults)
        defs["Limits"] = limits
        schema["properties"]["limits"] = {"$ref": "#/$defs/Limits", "description": limits["description"]}
    if kind == "sweep":
        schema["properties"].pop("cases")
        schema["required"] = [*schema["required"], "sweep"]
        schema["properties"]["sweep"] = {"$ref": "#/$defs/SweepIn",
                                         "description": schema["properties"]["sweep"]["description"]}
    for sub in [schema, *defs.values()]:
        _annotate(sub)
    return {"$schema": DIALECT, "title": f"flexoc: {title}", **{k: v for k, v in schema.items()
                                                                         if k != "title"}}


def _any_problem() -> dict:
    """One schema for every problem file: the kinds' schemas side by side, chosen by ``kind``
    (a definition that two kinds name alike but write differently is renamed in the second)."""
    defs, choices = {}, []
    for kind in PROBLEM_FORMATS:
        schema = json_schema(kind)
        own = schema.pop("$defs", {})
        renames = {name: f"{kind}_{name}" for name, sub in own.items() if name in defs and defs[name] != sub}
        _rename_refs([schema, own], renames)
        defs.update({renames.get(name, name): sub for name, sub in own.items()})
        defs[kind] = {k: v for k, v in schema.items() if k != "$schema"}
        choices.append({"if": {"properties": {"kind": {"const": kind}}, "required": ["kind"]},
                        "then": {"$ref": f"#/$defs/{kind}"}})
    return {"$schema": DIALECT, "title": "flexoc problem file (any kind)", "type": "object", "required": ["kind"],
            "properties": {"kind": {"enum": list(PROBLEM_FORMATS), "description": "The kind of problem."}},
            "allOf": choices, "$defs": defs}


def _rename_refs(node, renames: dict) -> None:
    """Point the ``$ref`` of renamed definitions at their new names, in place."""
    if isinstance(node, dict):
        ref = node.get("$ref", "")
        if ref.startswith("#/$defs/") and ref[8:] in renames:
            node["$ref"] = "#/$defs/" + renames[ref[8:]]
        for value in node.values():
            _rename_refs(value, renames)
    elif isinstance(node, list):
        for value in node:
            _rename_refs(value, renames)


_ROLE = re.compile(r":[a-z]+:`~?([^`]+)`")
_SEE_MODULE = re.compile(r"\s*(\(see the module docstring\)|;? ?see the module docstring for the keys)")


def clean_text(text: str) -> str:
    """A docstring as one line of plain text with Markdown code spans (no reST roles)."""
    text = _ROLE.sub(lambda m: f"`{m.group(1).split('.')[-1] if m.group(0).count('~') else m.group(1)}`", text)
    return " ".join(_SEE_MODULE.sub("", text).replace("``", "`").split())


def _annotate(schema: dict) -> None:
    """Descriptions as plain text with the unit at the end, the unit as ``x-unit``, and no
    generated titles on the keys (they repeat the key)."""
    if "description" in schema:
        schema["description"] = clean_text(schema["description"])
    for name, prop in schema.get("properties", {}).items():
        prop.pop("title", None)
        unit = prop.get("x-unit") or key_unit(name)
        text = clean_text(prop.get("description", ""))
        if unit:
            prop["x-unit"] = unit
            text = f"{text} Unit: {unit}." if text else f"Unit: {unit}."
        if text:
            prop["description"] = text
