"""Optimal-control problem files (``kind: ocp``): horizon, grid, boundary conditions, bounds,
costs, paths, guesses and comparisons; validated into :class:`OCPProblemSpec`."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from pydantic import Field, model_validator

from flexoc.config._input import InputModel
from flexoc.config.problem_base import RobotFileSpec, SolutionOutputsIn, UrdfRobotIn, robot_loader, robot_of, validated
from flexoc.config.robot import NonNegative, Positive
from flexoc.errors import ConfigError


def _unit(unit: str) -> dict:
    return {"json_schema_extra": {"x-unit": unit}}


class OCPCostIn(InputModel):
    """Cost weights: effort ∫|τ|² dt, time T, residual vibration energy at T, and tracking
    terms weight ∫|y − ρ|² dt of tasks."""

    effort: NonNegative = 0.0
    """Weight of the effort ∫|τ|² dt (N²·m²·s)."""
    time: NonNegative = 0.0
    """Weight of the final time T (s), with free_time."""
    vibration: NonNegative = 0.0
    """Weight of the vibration energy at T: kinetic + elastic (J)."""
    tracking: list[dict[str, Any]] = Field(default_factory=list)
    """Tracking terms: {task: <task>, weight: w} add w ∫|y(q) − ρ(t)|² dt."""


class OCPCompareInverseIn(InputModel):
    """The DAE inverse-dynamics answer to compare an OCP with a path against: the OCP's
    ``path`` (all of it) plus ``extra`` constraints that resolve the redundancy (e.g. a
    fixed orientation), solved with the robot's joints as they are; the OCP starts from its
    initial state, so that the DAE answer is one of the OCP's feasible motions."""

    extra: list[dict[str, Any]] = Field(default_factory=list)
    """Further task constraints of the DAE inverse (e.g. {orientation: {axis: z, value: 0}})."""
    q_guess: dict[str, float] = Field(default_factory=dict)
    """Link angles (rad) near the inverse kinematics' branch at t = 0."""
    stabilization: Positive = Field(5.0, **_unit("1/s"))
    """Rate λ of the index-reduced constraints of the DAE inverse."""


class OCPRobustIn(InputModel):
    """Robust optimal control: the same torque drives the nominal robot and each plant (the
    robot file with the plant's ``set`` on top of the problem's, e.g. the spring stiffness
    ±20 %). ``mode: constraints`` — every plant meets the end conditions, limits and path;
    ``mode: penalty`` — only the nominal robot does, and ``weight`` × each plant's vibration
    energy at T (J) is added to the cost."""

    plants: list[dict[str, Any]] = Field(min_length=1)
    """The plants, each {set: {robot key: value}} (e.g. {set: {joints.1.stiffness: 40.0}})."""
    mode: Literal["constraints", "penalty"] = "constraints"
    """constraints: every plant meets the end conditions, limits and path; penalty: their vibration energy at T is
    penalised."""
    weight: Positive = 1.0
    """Weight of each plant's vibration energy at T (J) in mode penalty."""


_PerJoint = NonNegative | list[NonNegative]


class OCPProblemFileIn(InputModel):
    """An optimal-control problem file (see flexoc.solvers.ocp.OCP for the meaning of each key)."""

    kind: Literal["ocp"]
    """ocp: an optimal-control problem, solved by collocation and IPOPT and verified by re-simulation."""
    name: str
    """Problem name: the default output folder out/<name>."""
    description: str = ""
    """A sentence on what the problem shows."""
    robot: str | UrdfRobotIn
    """The robot file (relative to the problem file), or {urdf, flex, tip}."""
    set: dict[str, Any] = Field(default_factory=dict)
    """Robot values, by dotted 1-based key path (joints.1.stiffness: 50)."""
    horizon: Positive = Field(**_unit("s"))
    """Final time T; with free_time or minimum_time the start of the search."""
    free_time: bool = False
    """T is a variable of the NLP, within time_bounds (give cost.time)."""
    minimum_time: bool | Literal["nlp", "bisection"] = False
    """The shortest T in time_bounds: true or nlp — one free-time NLP from a fixed-horizon solution, the bisection if
    it fails; bisection — the bisection only (see flexoc.solvers.ocp.minimum_time)."""
    time_bounds: tuple[Positive, Positive] = Field((1e-3, 1e3), **_unit("s"))
    """[lower, upper] of T, for free_time and minimum_time."""
    intervals: int = Field(100, ge=1, le=5000)
    """Number N of grid intervals."""
    degree: int = Field(3, ge=1, le=9)
    """Collocation degree d (points per interval)."""
    refine_start: tuple[int, Positive] | None = None
    """[m, τ]: the first τ seconds in m equal intervals, the rest of the horizon in intervals − m (for a fast
    transient at the start)."""
    scheme: Literal["radau", "legendre"] = "radau"
    """Collocation points."""
    method: Literal["collocation"] = "collocation"
    """Transcription: collocation (multiple shooting was removed; docs/ocp.md says why)."""
    initial: dict[str, float] | Literal["equilibrium"] = Field(default_factory=dict)
    """Initial state {coordinate or v_coordinate: value}, others at the robot's q0 and at rest; or equilibrium — at
    rest, statically deflected, at the link angles of q0."""
    final: dict[str, float] = Field(default_factory=dict)
    """States fixed at T: {coordinate or v_coordinate: value}."""
    rest_to_rest: bool = False
    """At T all velocities, modal coordinates and joint deflections vanish."""
    torque_bounds: tuple[float | list[float], float | list[float]] | None = Field(None, **_unit("N·m"))
    """[lower, upper] of the joint torques, scalars or one per joint."""
    torque_rate_bounds: tuple[float | list[float], float | list[float]] | None = Field(None, **_unit("N·m/s"))
    """[lower, upper] of the torques' rate between the grid nodes."""
    state_bounds: dict[str, tuple[float, float]] = Field(default_factory=dict)
    """{coordinate or v_coordinate: [lower, upper]} (rad, m, rad/s, m/s): link angle ranges."""
    motor_speed_limit: _PerJoint | None = Field(None, **_unit("rad/s"))
    """|dq_motor/dt| at most this (link side of the gearbox), scalar or one per joint."""
    deflection_limit: _PerJoint | None = Field(None, **_unit("rad"))
    """|q_motor − q_link| of each flexible joint at most this (the transmission's rated wind-up)."""
    tip_deflection_limit: _PerJoint | None = Field(None, **_unit("m"))
    """Transverse tip deflection √(y² + z²) of each flexible link, in its own frame, at most this."""
    limit_margin: float = Field(0.0, ge=0.0, lt=0.5)
    """Impose the state limits this fraction inside their values at the grid points, so that the motion between
    them (checked against the values) keeps within them."""
    robot_limits: bool = True
    """Take the URDF's <limit> (effort, velocity, lower/upper) where the problem sets none."""
    robust: OCPRobustIn | None = None
    """Robust optimal control over several plants driven by the same torque."""
    cost: OCPCostIn = OCPCostIn()
    """The cost's weights."""
    path: list[dict[str, Any]] = Field(default_factory=list)
    """Task equalities y(q) = ρ(t) (e.g. a circle of the end effector)."""
    path_stabilization: Positive | None = Field(None, **_unit("1/s"))
    """Impose the path in its index-reduced form at rate λ at every collocation point (needs torque_form:
    collocation)."""
    torque_form: Literal["linear", "collocation"] = "linear"
    """linear: torques linear between the nodes; collocation: a polynomial per interval."""
    torque_scale: Positive | None = Field(None, **_unit("N·m"))
    """Order of magnitude of the torques (IPOPT works with τ / scale); default: the largest torque bound, else 1."""
    guess: Literal["none", "rigid", "inverse"] = "none"
    """Initial guess: none (straight lines), rigid (the rigid model's solution), inverse (a DAE inverse: guess_task,
    or compare_inverse's answer)."""
    guess_task: dict[str, Any] | None = None
    """The task whose DAE inverse is the guess (guess: inverse)."""
    guess_extra: list[dict[str, Any]] = Field(default_factory=list)
    """Further constraints of that DAE inverse."""
    compare_rigid: bool = False
    """Also solve the rigid model and replay its torques on the flexible robot."""
    compare_inverse: OCPCompareInverseIn | None = None
    """Compare with the DAE inverse's answer of the path (the OCP then starts where it starts)."""
    settle: NonNegative = Field(0.0, **_unit("s"))
    """How long the replays run on after T (residual vibration)."""
    solver_options: dict[str, Any] = Field(default_factory=dict)
    """IPOPT options (max_iter, tol, ...) and CasADi's (jit, expand)."""
    outputs: SolutionOutputsIn = SolutionOutputsIn()
    """Further outputs (controller trajectories)."""

    @model_validator(mode="before")
    @classmethod
    def _removed(cls, data):
        if isinstance(data, dict) and data.get("method") == "shooting":
            raise ValueError("method: shooting was removed (on the flexible slew 50 intervals had not converged after "
                             "10 minutes, against seconds for collocation, and IDAS cannot integrate the intervals: "
                             "docs/ocp.md); remove the key")
        return data

    @model_validator(mode="after")
    def _consistent(self) -> OCPProblemFileIn:
        lo, hi = self.time_bounds
        if lo > hi:
            raise ValueError(f"time_bounds: lower {lo} above upper {hi}")
        if self.free_time and not lo <= self.horizon <= hi:
            raise ValueError(f"horizon {self.horizon} s is outside time_bounds {list(self.time_bounds)}")
        for name, (a, b) in self.state_bounds.items():
            if a > b:
                raise ValueError(f"state_bounds.{name}: lower {a} above upper {b}")
        if self.torque_bounds is not None and np.any(np.asarray(self.torque_bounds[0], float)
                                                     > np.asarray(self.torque_bounds[1], float)):
            raise ValueError(f"torque_bounds: lower {self.torque_bounds[0]} above upper {self.torque_bounds[1]}")
        if self.minimum_time and self.free_time:
            raise ValueError("minimum_time and free_time exclude each other: choose bisection or one free-time NLP")
        c = self.cost
        if not (c.effort or c.time or c.vibration or c.tracking):
            raise ValueError("cost: the problem has no cost; set effort, time, vibration or tracking")
        if self.torque_rate_bounds is not None and self.torque_form == "collocation":
            raise ValueError("torque_rate_bounds need torque_form: linear (the collocation polynomials may jump at the "
                             "grid nodes, so their rate is not bounded)")
        if self.path_stabilization is not None and self.torque_form != "collocation":
            raise ValueError("path_stabilization imposes the path at every collocation point and needs "
                             "torque_form: collocation")
        if self.compare_inverse is not None:
            if not self.path:
                raise ValueError("compare_inverse needs a path (the task the DAE inverse and the OCP share)")
            if self.initial:
                raise ValueError("compare_inverse: the OCP starts from the DAE answer's initial state; remove "
                                 f"initial ({self.initial if isinstance(self.initial, str) else sorted(self.initial)})")
        if self.guess == "inverse" and self.guess_task is None and self.compare_inverse is None:
            raise ValueError("guess: inverse needs guess_task (and guess_extra) describing the path to invert, or "
                             "compare_inverse (whose DAE answer is then the guess)")
        return self


@dataclass(frozen=True)
class OCPProblemSpec(RobotFileSpec):
    """A validated optimal-control problem file."""

    options: dict
    tracking: tuple
    path: tuple
    guess: str
    guess_task: Any
    guess_extra: tuple
    compare_rigid: bool
    settle: float
    minimum_time: str | None = None
    """None, "nlp" or "bisection" (see flexoc.solvers.ocp.minimum_time)."""
    compare_inverse: Any = None
    """None, or {"extra": (Task, ...), "q_guess": {...}, "stabilization": λ} (see OCPCompareInverseIn)."""
    outputs: dict = field(default_factory=dict)
    plant_specs: tuple = ()
    """The robot specs of the plants of a robust problem (``robust.plants``), validated."""
    plant_sets: tuple = ()
    """Each plant's ``set`` as written."""


def ocp_problem(data, file, base, robot_over) -> OCPProblemSpec:
    from flexoc.solvers.tasks import task_from_dict

    prob = validated(OCPProblemFileIn, data, file)
    spec = robot_of(prob, base, robot_over)
    try:
        tracking = tuple((task_from_dict(t["task"], f"cost.tracking.{k}.task", base), float(t.get("weight", 1.0)))
                         for k, t in enumerate(prob.cost.tracking, start=1))
        path = tuple(task_from_dict(t, f"path.{k}", base) for k, t in enumerate(prob.path, start=1))
        gtask = task_from_dict(prob.guess_task, "guess_task", base) if prob.guess_task else None
        gextra = tuple(task_from_dict(t, f"guess_extra.{k}", base) for k, t in enumerate(prob.guess_extra, 1))
        cinv = None
        if prob.compare_inverse is not None:
            ci = prob.compare_inverse
            cinv = {"extra": tuple(task_from_dict(t, f"compare_inverse.extra.{k}", base)
                                   for k, t in enumerate(ci.extra, 1)),
                    "q_guess": dict(ci.q_guess), "stabilization": ci.stabilization}
    except (ConfigError, KeyError, TypeError, ValueError, OverflowError) as exc:
        raise ConfigError(f"invalid problem file {file}: {exc}") from None
    plants = ()
    if prob.robust is not None:
        load = robot_loader(prob.robot, base)
        plants = tuple(_plant_spec(load, {**prob.set, **robot_over}, ps, k, file)
                       for k, ps in enumerate(prob.robust.plants, start=1))
    opts = prob.model_dump(include={"horizon", "free_time", "time_bounds", "intervals", "degree", "scheme",
                                    "refine_start",
                                    "initial", "final", "rest_to_rest", "torque_bounds", "torque_rate_bounds",
                                    "state_bounds", "solver_options", "path_stabilization", "torque_form",
                                    "torque_scale", "motor_speed_limit", "deflection_limit", "tip_deflection_limit",
                                    "robot_limits", "limit_margin"})
    opts.update(effort=prob.cost.effort, time_weight=prob.cost.time, vibration=prob.cost.vibration)
    if prob.robust is not None:
        opts.update(robust=prob.robust.mode, robust_weight=prob.robust.weight)
    mt = {True: "nlp", False: None}.get(prob.minimum_time, prob.minimum_time)
    return OCPProblemSpec(prob.name, prob.kind, prob.description, file, base, spec, opts, tracking, path,
                          prob.guess, gtask, gextra, prob.compare_rigid, prob.settle, mt, cinv,
                          prob.outputs.model_dump(), plants,
                          tuple(dict(p["set"]) for p in prob.robust.plants) if prob.robust else ())


def _plant_spec(load, nominal: dict, plant: dict, k: int, file):
    """The robot of plant ``k`` of ``robust.plants`` (``{set: {key: value}}``)."""
    if set(plant) != {"set"} or not isinstance(plant["set"], dict) or not plant["set"]:
        raise ConfigError(f"{file}: robust.plants.{k}: expected {{set: {{robot key: value, ...}}}} (e.g. "
                          f"{{set: {{joints.1.stiffness: 40.0}}}}), got {plant!r}")
    try:
        return load({**nominal, **plant["set"]})
    except ConfigError as exc:
        raise ConfigError(f"{file}: robust.plants.{k}.set: {exc}") from None
