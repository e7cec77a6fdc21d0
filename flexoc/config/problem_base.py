"""What every problem file shares: name, robot and overrides, time grid, plots, outputs;
the validated specs' common header; helpers to validate and to set dotted keys."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from pydantic import Field, ValidationError, field_validator, model_validator

from flexoc.config._input import InputModel
from flexoc.config._messages import format_validation_error, issue, show
from flexoc.config.limits import Limits, output_bytes
from flexoc.config.paths import name_problem
from flexoc.config.robot import UNITS, Positive, RobotSpec, load_robot_spec
from flexoc.errors import ConfigError

__all__ = ["PROBLEM_UNITS", "ControllerOutputIn", "FileSpec", "InitialIn", "OutputsIn", "PlotIn", "ProblemFileBase",
           "RobotFileSpec", "SolutionOutputsIn", "UrdfRobotIn", "robot_loader",
           "check_samples", "key_unit", "merged", "robot_of", "set_key", "validated"]


PROBLEM_UNITS = {"t_final": "s", "dt_out": "s", "horizon": "s", "max_step": "s", "from": "s", "to": "s",
                 "until": "s", "max_wall_time": "s", "max_energy": "J", "snapshots": "s", "settle": "s",
                 "time_bounds": "s", "rates": "rad/s", "stabilization": "1/s", "path_stabilization": "1/s",
                 "kp": "N·m/rad", "kd": "N·m·s/rad", "ki": "N·m/(rad·s)", "torque_bounds": "N·m",
                 "torque_rate_bounds": "N·m/s", "torque_scale": "N·m", "torque": "N·m", "prescribed": "rad"}
"""SI unit of each numeric problem-file key (robot keys: :data:`flexoc.config.robot.UNITS`)."""


def key_unit(path: str) -> str:
    """SI unit of the value at a dotted key path of a robot or problem file ('' if none),
    e.g. ``joints.1.stiffness`` -> ``N·m/rad``, ``torque.1.to`` -> ``s``; a field may state its
    own (``json_schema_extra={"x-unit": ...}``, as the Campbell rates do), which the schema
    (:mod:`flexoc.config.schema`) prefers."""
    key = path.split(".")[-1]
    return UNITS.get(key) or PROBLEM_UNITS.get(key, "")


class InitialIn(InputModel):
    """Initial coordinates and velocities by name (rad, m, rad/s, m/s), or a start at rest
    in static equilibrium (``equilibrium``; see :mod:`flexoc.model.statics`): ``torque`` —
    under gravity and the torques applied at t = 0 (``q`` the starting guess); ``links`` /
    ``motors`` — holding the link / motor angles of ``q`` (default the robot's q0), the
    rest deflected. The bare string ``initial: equilibrium`` means ``{equilibrium: torque}``."""

    q: dict[str, float] = Field(default_factory=dict)
    """Initial coordinates by name (q1_motor, q1_link, d1_1, ...; rad or m); the others from the robot's q0."""
    v: dict[str, float] = Field(default_factory=dict)
    """Initial velocities by coordinate name (rad/s or m/s); the others 0."""
    equilibrium: Literal["torque", "links", "motors"] | None = None
    """Start at rest in static equilibrium: torque (under gravity and the torques at t = 0), links or motors (holding
    the link or motor angles of q)."""

    @model_validator(mode="before")
    @classmethod
    def _shorthand(cls, data: Any) -> Any:
        return {"equilibrium": "torque"} if data == "equilibrium" else data

    @classmethod
    def __get_pydantic_json_schema__(cls, core_schema, handler):
        """The schema says the shorthand too."""
        return {"anyOf": [handler(core_schema), {"const": "equilibrium", "description": "{equilibrium: torque}"}]}

    @model_validator(mode="after")
    def _at_rest(self) -> InitialIn:
        if self.equilibrium is not None and self.v:
            raise ValueError(f"a start in equilibrium is at rest: remove v ({sorted(self.v)})")
        return self


class PlotIn(InputModel):
    """One figure: series ``y`` (one or more) against ``x`` for every case (or ``cases``)."""

    file: str
    """Figure file in the output folder, ending in .png, .pdf or .svg."""
    y: str | list[str]
    """Series to plot (a trajectory column: q1_link, joint1_deflection, tip1_y, ee_x, tau_1, energy_total, ...); one
    name or a list."""
    x: str = "t"
    """Series on the horizontal axis."""
    title: str = ""
    """Figure title."""
    xlabel: str | None = None
    """Horizontal-axis label (default: the series and its unit)."""
    ylabel: str | None = None
    """Vertical-axis label (default: the series and its unit)."""
    ylim: tuple[float, float] | None = None
    """Vertical-axis range [low, high], in the series' unit."""
    cases: list[str] | None = None
    """Cases to draw, by name (default every case)."""

    @field_validator("file")
    @classmethod
    def _inside_and_png(cls, f: str) -> str:
        problem = name_problem(f)
        if problem:
            raise issue(f"found {show(f)}; {problem}, ending in .png, .pdf or .svg")
        if not f.endswith((".png", ".pdf", ".svg")):
            raise issue(f"found {show(f)}; expected a file name ending in .png, .pdf or .svg")
        return f


class ControllerOutputIn(InputModel):
    """``outputs: {controller: ...}``: write each solution as a controller trajectory
    (flexoc.export.controller_trajectory): ``formats`` (csv, yaml), ``side`` (motor or
    link angles of flexible joints), ``gear_ratio_applied`` (motor-shaft units).
    ``controller: true`` takes the defaults (CSV, motor side, joint-side units)."""

    formats: list[Literal["csv", "yaml"]] = Field(default_factory=lambda: ["csv"], min_length=1)
    """File formats of the controller trajectory: csv, yaml (a trajectory_msgs/JointTrajectory)."""
    side: Literal["motor", "link"] = "motor"
    """Positions of flexible joints: motor (q_i1, what an encoder measures) or link (q_i2) angles."""
    gear_ratio_applied: bool = False
    """true: motor-shaft units (angles × n, torque / n); needs side: motor."""

    @model_validator(mode="before")
    @classmethod
    def _shorthand(cls, data: Any) -> Any:
        return {} if data is True else data

    @classmethod
    def __get_pydantic_json_schema__(cls, core_schema, handler):
        """The schema says the shorthand too."""
        return {"anyOf": [handler(core_schema), {"const": True, "description": "the defaults"}]}

    @model_validator(mode="after")
    def _motor_shaft(self) -> ControllerOutputIn:
        if self.gear_ratio_applied and self.side == "link":
            raise ValueError("gear_ratio_applied: true gives motor-shaft angles; it needs side: motor")
        return self


class SolutionOutputsIn(InputModel):
    """What a problem writes beyond its own files: a controller trajectory."""

    controller: ControllerOutputIn | None = None
    """Also write each solution as a controller trajectory (true: CSV, motor side, joint-side units)."""


class OutputsIn(SolutionOutputsIn):
    csv: bool = True
    """Write each case's trajectory as <case>.csv."""
    npz: bool = False
    """Also write each case's trajectory as <case>.npz (numpy)."""


class UrdfRobotIn(InputModel):
    """``robot: {urdf: arm.urdf, flex: arm.flex.yaml, tip: tool0}``: a URDF robot and its
    flexibility side-car (paths relative to the problem file; see flexoc.config.urdf)."""

    urdf: str
    """The URDF file, relative to the problem file."""
    flex: str | None = None
    """Its flexibility side-car (see the flex reference), relative to the problem file."""
    tip: str | None = None
    """URDF link the chain runs to (default: the side-car's tip, else the end of the chain)."""


class ProblemFileBase(InputModel):
    """Keys every problem file has: its name, its robot (path relative to the file, or a
    URDF with its side-car, with overrides), its time span and output grid (s)."""

    name: str
    """Problem name: the default output folder out/<name>."""
    description: str = ""
    """A sentence on what the problem shows."""
    robot: str | UrdfRobotIn
    """The robot: a robot file relative to the problem file, or {urdf, flex, tip}."""
    set: dict[str, Any] = Field(default_factory=dict)
    """Robot values for every case, by dotted 1-based key path (joints.1.stiffness: 50)."""
    t_final: Positive
    """End time of the run."""
    dt_out: Positive = 0.01
    """Output grid step; t_final must be a multiple of it."""


@dataclass(frozen=True)
class FileSpec:
    """What every validated problem file has: its name and kind, where it came from, and
    the limits of its runs (:class:`~flexoc.config.limits.Limits`)."""

    name: str
    """Problem name: the default output folder out/<name>."""
    kind: str
    description: str
    """A sentence on what the problem shows."""
    source: str
    base_dir: Path
    limits: Limits = field(default_factory=Limits, kw_only=True)


@dataclass(frozen=True)
class RobotFileSpec(FileSpec):
    """A problem of one robot (inverse dynamics, optimal control)."""

    robot_spec: RobotSpec


def merged(base: dict | None, extra: dict | None) -> dict:
    """``base`` updated by ``extra`` (either may be None)."""
    out = dict(base or {})
    out.update(extra or {})
    return out


def validated(model, data, file):
    """The problem file validated by ``model``; errors as one ConfigError with key paths."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, file, kind="problem")) from None


def robot_of(prob, base: Path, robot_over: Mapping) -> RobotSpec:
    """The robot a problem names (path relative to the problem file), with its overrides."""
    return robot_loader(prob.robot, base)({**prob.set, **robot_over} or None)


def robot_loader(robot: str | UrdfRobotIn, base: Path):
    """A function overrides -> RobotSpec for a problem file's ``robot`` key (a robot file,
    or ``{urdf, flex, tip}``), paths relative to ``base``."""
    def where(path):
        return Path(path) if Path(path).is_absolute() else base / path

    if isinstance(robot, UrdfRobotIn):
        from flexoc.config.urdf import load_urdf_spec

        urdf, flex = where(robot.urdf), None if robot.flex is None else where(robot.flex)
        return lambda overrides: load_urdf_spec(urdf, flex, tip=robot.tip, overrides=overrides)
    return lambda overrides: load_robot_spec(where(robot), overrides=overrides)


def set_key(data: dict, keys: list, value: Any, file: str) -> None:
    """Set a dotted key path; a numeric part matches an existing integer key (``torque.1.to``)."""
    node = data
    for n, key in enumerate(keys):
        if not isinstance(node, dict):
            raise ConfigError(f"{file}: cannot set {'.'.join(keys)}: {'.'.join(keys[:n])} is not a mapping")
        if isinstance(key, str) and key.isdigit() and int(key) in node:
            key = int(key)
        if n == len(keys) - 1:
            node[key] = value
        else:
            node = node.setdefault(key, {})


def check_samples(file: str, t_final: float, dt_out: float, robot: RobotSpec, limits: Limits) -> None:
    """Refuse an output grid of more samples than ``limits.max_samples`` before anything is
    allocated; the message gives the memory one trajectory of ``robot`` would take."""
    samples = round(t_final / dt_out) + 1         # t_final is a multiple of dt_out (checked before)
    if samples <= limits.max_samples:
        return
    nq = sum(2 if j.flexible else 1 for j in robot.joints) + sum(lk.n_modes for lk in robot.links)
    gib = output_bytes(samples, nq, len(robot.joints)) / 2**30
    raise ConfigError(
        f"invalid problem file {file}:\n  dt_out: t_final / dt_out = {t_final:g} s / {dt_out:g} s gives "
        f"{samples:,} output samples per trajectory (about {gib:,.1f} GiB for the {nq} coordinates of robot "
        f"{robot.name!r}), more than limits.max_samples = {limits.max_samples:,}; choose a larger dt_out, or raise "
        f"the limit (limits: {{max_samples: ...}} in the file, or --set limits.max_samples=...)")

