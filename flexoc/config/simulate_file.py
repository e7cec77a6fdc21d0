"""Simulation problem files (``kind: simulate``): cases, inputs, integrator; validated into
:class:`Problem` with one resolved :class:`Case` per case (see :mod:`flexoc.config.problem`)."""

from __future__ import annotations

import dataclasses
import math
import typing
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import casadi as ca
import numpy as np
from pydantic import Field, create_model, field_validator, model_validator

from flexoc.config._input import InputModel, attribute_docs
from flexoc.config._messages import issue, raise_issues, show
from flexoc.config.problem_base import (
    FileSpec,
    InitialIn,
    OutputsIn,
    PlotIn,
    ProblemFileBase,
    merged,
    robot_loader,
    validated,
)
from flexoc.config.robot import RobotSpec
from flexoc.config.sweep import SweepIn
from flexoc.errors import ConfigError, ModelError
from flexoc.solvers.integrators import AUTO, INTEGRATORS
from flexoc.solvers.simulator_options import SimulatorOptions, check_option, expected_option


def _solver_model():
    """The ``solver:`` section: one key per field of
    :class:`~flexoc.solvers.simulate.SimulatorOptions`, with its type and default, each
    value checked by the options' own check (so the names of the integrators come from
    their registry). The problem's ``solver`` is the options object built from it."""
    hints = typing.get_type_hints(SimulatorOptions)
    docs = attribute_docs(SimulatorOptions)
    fields = {}
    for f in dataclasses.fields(SimulatorOptions):
        kind = str if f.name == "integrator" else hints[f.name]      # classes come from Python only
        extra = {"enum": [AUTO, *INTEGRATORS]} if f.name == "integrator" else None   # the registry as it is now
        fields[f.name] = (kind, Field(f.default, description=docs.get(f.name), json_schema_extra=extra))

    def check(cls, value, info):
        try:
            return check_option(info.field_name, value)
        except ModelError:
            raise issue(f"found {show(value)}; expected {expected_option(info.field_name)}") from None

    return create_model("SolverIn", __base__=InputModel, __doc__="Integrator, tolerances, compiled code.",
                        __validators__={"_check": field_validator("*")(check)}, **fields)


SolverIn = _solver_model()


class CaseIn(InputModel):
    """One case: a name, a label for legends, and what differs from the problem."""

    name: str
    """Case name, used for its output files."""
    label: str | None = None
    """Legend label of the case in figures (default its name)."""
    set: dict[str, Any] = Field(default_factory=dict)
    """Robot values of this case, by dotted 1-based key path, over the problem's set."""
    torque: Any = None
    """Joint torques of this case (N·m), replacing the problem's (see torque)."""
    prescribed: dict[int, Any] | None = None
    """Prescribed joint motions of this case (rad), added to the problem's (see prescribed)."""
    initial: InitialIn | None = None
    """Initial state of this case, replacing the problem's."""

    @field_validator("name")
    @classmethod
    def _file_safe(cls, name: str) -> str:
        if not name or len(name) > 120 or any(ch in name for ch in '/\\:*?"<>|\0') or name.startswith("."):
            raise issue(f"found {show(name)}; expected a name usable as a file name (at most 120 characters, "
                        "no / \\ : * ? \" < > |, not starting with a dot)")
        return name


class ProblemFileIn(ProblemFileBase):
    """A simulation problem file (see the module docstring)."""

    kind: Literal["simulate"]
    """simulate: forward simulation of one or more cases (or a parameter sweep)."""
    solver: SolverIn = SolverIn()
    """Integrator, tolerances, compiled code."""
    torque: Any = None
    """Joint torques (N·m) per joint, {1: input, 2: input}: a number, a formula of t ("sin(pi*t)"), a window
    {expression, from, to}, {piecewise: [{until, value}, ...]} or a table {table: file.csv, column: name}."""
    prescribed: dict[int, Any] | None = None
    """Joints whose actuated coordinate follows θ(t) (rad), {joint: input}; their torque is then computed."""
    initial: InitialIn = InitialIn()
    """Initial state: coordinates q and velocities v by name, or a start in static equilibrium (`equilibrium`)."""
    cases: list[CaseIn] = Field(default_factory=lambda: [CaseIn(name="default")])
    """The cases; each changes robot values or inputs (default one case named default)."""
    plots: list[PlotIn] = Field(default_factory=list)
    """Figures drawn after the run, one line per case."""
    outputs: OutputsIn = OutputsIn()
    """Which files each case writes."""
    sweep: SweepIn | None = None
    """A parameter sweep instead of cases (run with flexoc sweep; see the sweep reference)."""

    @model_validator(mode="after")
    def _unique_cases(self) -> ProblemFileIn:
        if self.sweep is not None and "cases" in self.model_fields_set:
            raise ValueError("a problem with a `sweep` takes its cases from the sweep; remove `cases` (values "
                             "shared by every case go in `set`)")
        if not self.cases:
            raise_issues("ProblemFileIn", [(("cases",), "found []; expected at least one case (leave `cases` out "
                                             "for a single case named default)", [])])
        names = [c.name for c in self.cases]
        first: dict[str, int] = {}
        repeated = []
        for k, name in enumerate(names):
            if name in first:
                repeated.append((("cases", k, "name"), f"case names must be unique; repeated: {show(name)[1:-1]} "
                                 f"(also cases.{first[name] + 1}.name; case names name the output files)", name))
            first.setdefault(name, k)
        raise_issues("ProblemFileIn", repeated)
        n = round(self.t_final / self.dt_out)
        if abs(n * self.dt_out - self.t_final) > 1e-9 * self.t_final:
            raise ValueError(f"t_final = {self.t_final:g} s is not a multiple of dt_out = {self.dt_out:g} s")
        for plot in self.plots:
            unknown = [c for c in (plot.cases or []) if c not in names]
            if unknown:
                raise ValueError(f"plot {show(plot.file)} names unknown case(s) {show(unknown)[1:-1]}; "
                                 f"cases are {', '.join(names)}")
        return self


@dataclass(frozen=True)
class Case:
    """A resolved case: its robot and everything needed to simulate it."""

    name: str
    label: str
    robot_spec: RobotSpec
    torque: Any
    """Joint torques (N·m) per joint, {1: input, 2: input}: a number, a formula of t ("sin(pi*t)"), a window
    {expression, from, to}, {piecewise: [{until, value}, ...]} or a table {table: file.csv, column: name}."""
    prescribed: dict
    """Joints whose actuated coordinate follows θ(t) (rad), {joint: input}; their torque is then computed."""
    q_init: dict
    v_init: dict
    equilibrium: str | None = None
    """None, or how the case starts at rest in static equilibrium (see InitialIn)."""


@dataclass(frozen=True)
class Problem(FileSpec):
    """A validated problem file: its cases, grid, solver options, plots and outputs."""

    t_final: float
    dt_out: float
    solver: SimulatorOptions
    cases: tuple
    plots: tuple = field(default_factory=tuple)
    outputs: dict = field(default_factory=dict)
    sweep: SweepIn | None = None


def check_times(t_final: float, dt_out: float, most: int = 50_001) -> np.ndarray:
    """Times (s) at which inputs are checked: the output grid and its midpoints, or, for a
    grid of more than ``most`` samples, ``2 * most - 1`` evenly spaced times."""
    n = math.floor(t_final / dt_out + 1e-9)
    if n + 1 > most:
        return np.linspace(0.0, t_final, 2 * most - 1)
    return np.linspace(0.0, n * dt_out, 2 * n + 1)


def _check_inputs(case: Case, file: str, base: Path, k: int, own: set, times: np.ndarray) -> None:
    """Build every input once and evaluate it at ``times`` (s), so that a bad formula, table
    or a singular input (1/(t-1)**2) is reported at load time, at its key (``own``: the keys
    the case sets itself, reported under ``cases.<k>``)."""
    from flexoc.solvers.inputs import check_finite, time_function

    t = ca.SX.sym("t")
    nu = len(case.robot_spec.joints)
    where = f"invalid problem file {file}: case {show(case.name)}"

    def key(name):
        return f"cases.{k}.{name}" if name in own else name

    torque = case.torque
    items = []
    if isinstance(torque, Mapping):
        items = list(torque.items())
    elif isinstance(torque, list):
        items = list(enumerate(torque, start=1))
    elif torque is not None:
        items = [(1, torque)] if nu == 1 else None
        if items is None:
            raise ConfigError(f"{where}: {key('torque')} must be a mapping joint -> input for a robot with {nu} "
                              "joints")
    for j, spec in items:
        if not (isinstance(j, int) and not isinstance(j, bool) and 1 <= j <= nu):
            raise ConfigError(f"{where}: {key('torque')}.{show(j)}: joint {show(j)} does not exist; joints are "
                              f"1..{nu}")
        at = f"{key('torque')}.{j}"
        try:
            check_finite(time_function(spec, t, where=at, base_dir=base), t, times, at)
        except ConfigError as exc:
            raise ConfigError(f"{where}: {exc}") from None
    for j, spec in case.prescribed.items():
        if not 1 <= j <= nu:
            raise ConfigError(f"{where}: {key('prescribed')}.{j}: joint {j} does not exist; joints are 1..{nu}")
        at = f"{key('prescribed')}.{j}"
        try:
            check_finite(time_function(spec, t, where=at, base_dir=base), t, times, at, derivatives=2)
        except ConfigError as exc:
            raise ConfigError(f"{where}: {exc}") from None


def simulate_problem(data, file, base, robot_over) -> Problem:
    """A simulation problem: every case's robot validated, every input built once."""
    prob = validated(ProblemFileIn, data, file)

    load_spec = robot_loader(prob.robot, base)
    if robot_over:     # command-line (or API) overrides: reported as theirs, not a case's
        try:
            load_spec(robot_over)
        except ConfigError as exc:
            raise ConfigError(f"invalid problem file {file}: the overrides {robot_over} give an invalid "
                              f"robot:\n{exc}") from None
    cases = []
    times = check_times(prob.t_final, prob.dt_out)
    for k, c in enumerate(prob.cases, start=1):
        values = {**prob.set, **robot_over, **c.set}
        try:
            spec = load_spec(values or None)
        except ConfigError as exc:
            raise ConfigError(f"invalid problem file {file}: case {show(c.name)} (cases.{k}) gives an invalid "
                              f"robot:\n{exc}") from None
        initial = c.initial or prob.initial
        case = Case(c.name, c.label or c.name, spec, c.torque if c.torque is not None else prob.torque,
                    merged(prob.prescribed, c.prescribed), dict(initial.q), dict(initial.v), initial.equilibrium)
        if case.equilibrium and case.prescribed and len(case.prescribed) != len(spec.joints):
            raise ConfigError(f"invalid problem file {file}: case {c.name!r}: initial equilibrium with some joints "
                              f"prescribed ({sorted(case.prescribed)}) and others not: a prescribed joint's torque is "
                              "unknown before the run; prescribe every joint (their motors are then held at θ(0)) "
                              "or none")
        _check_inputs(case, file, base, k, {"torque", "prescribed"} & c.model_fields_set, times)
        cases.append(case)
    solver = SimulatorOptions(**prob.solver.model_dump())
    return Problem(prob.name, prob.kind, prob.description, file, base, prob.t_final, prob.dt_out, solver,
                   tuple(cases), tuple(p.model_dump() for p in prob.plots), prob.outputs.model_dump(), prob.sweep)
