"""Robustness-study problem files (``kind: robustness``): six ways of designing the torque of
one rest-to-rest move on the nominal robot, each replayed on plants whose parameter is off;
validated into :class:`RobustnessProblemSpec`.

::

    kind: robustness
    name: robustness_single_link_slew
    robot: ../configs/paper_single_link.yaml
    set: {joints.1.stiffness: 50.0}
    slew: 1.5707963267948966        # rad, the joint's rest-to-rest move
    base_move: 1.5                  # s, the rigid move that the shapers shape
    parameter: joints.1.stiffness   # the robot value that is off
    robust: {factors: [0.8, 1.2]}   # the plants of the robust OCP: nominal × factor
    replay: {errors: {from: -0.3, to: 0.3, count: 13}, settle: 3.0}

Every method ends at the same move time T = ``base_move`` + the EI shaper's duration (see
:mod:`flexoc.runners.robustness` for the methods and what is measured).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from pydantic import Field, field_validator

from flexoc.config._input import InputModel
from flexoc.config._messages import show
from flexoc.config.problem_base import RobotFileSpec, robot_loader, robot_of, validated
from flexoc.config.robot import Positive
from flexoc.errors import ConfigError

#: the six designs, in the order of the table and the figure
METHODS = ("rigid", "zv", "zvd", "ei", "nominal_ocp", "robust_ocp")


class ShaperIn(InputModel):
    """How the ZV, ZVD and EI shapers are designed, from the nominal robot's first natural
    frequency (Hz, :meth:`flexoc.Robot.natural_frequencies`)."""

    damping_ratio: float | None = Field(None, ge=0.0, lt=1.0)
    """Damping ratio of the first mode the shapers assume (-); default: that of the nominal robot's linearisation
    (0 for an undamped robot)."""
    vtol: float = Field(0.05, gt=0.0, lt=1.0)
    """The EI shaper's tolerable residual vibration at its design frequency (fraction of the unshaped, -)."""


class RangeIn(InputModel):
    """Evenly spaced relative errors (-)."""

    from_: float = Field(alias="from", gt=-1.0)
    """First error (fraction of the nominal value: -0.3 is 30 % below)."""
    to: float = Field(gt=-1.0)
    """Last error (fraction of the nominal value)."""
    count: int = Field(ge=2, le=201)
    """Number of evenly spaced errors (2 to 201)."""


class RobustOCPIn(InputModel):
    """The robust OCP's plants: the nominal robot with ``parameter`` × each factor, driven by the same torque."""

    factors: list[Positive] = Field(default_factory=lambda: [0.8, 1.2], min_length=1)
    """Each plant's parameter as a multiple of the nominal value (-), e.g. [0.8, 1.2] for k ± 20 %."""
    mode: Literal["constraints", "penalty"] = "constraints"
    """constraints: every plant ends at rest too; penalty: weight × each plant's vibration energy at T is added to
    the cost (see flexoc.solvers.ocp.OCP)."""
    weight: Positive = 1.0
    """Weight of the plants' vibration energy at T in mode penalty (1/J relative to the effort's N²·m²·s)."""

    @field_validator("factors")
    @classmethod
    def _not_nominal(cls, factors: list) -> list:
        if any(abs(f - 1.0) < 1e-12 for f in factors):
            raise ValueError(f"found {factors}; a factor of 1 is the nominal robot itself, which is always a model")
        return factors


class ReplayIn(InputModel):
    """The replays: every method's torque on plants whose ``parameter`` is nominal × (1 + error), as a sweep."""

    errors: RangeIn | list[float] = Field(default_factory=lambda: RangeIn.model_validate(
        {"from": -0.3, "to": 0.3, "count": 13}))
    """Relative errors of the parameter (-): {from, to, count} or a list, each > -1; 0 is the nominal robot."""
    settle: Positive = 3.0
    """How long after T the residual vibration is measured."""
    dt_out: Positive = 0.002
    """Sampling step of the replays (the residual is the largest sample over the settle window)."""
    workers: int = Field(1, ge=1, le=256)
    """Processes: 1 runs the replays here, more on a local Dask cluster (flexoc.runners.sweeps)."""

    @field_validator("errors")
    @classmethod
    def _errors(cls, errors):
        if isinstance(errors, RangeIn) and errors.to <= errors.from_:      # checked here: a message at the key
            raise ValueError(f"found {{from: {errors.from_}, to: {errors.to}}}; expected to above from")
        if isinstance(errors, list):
            if len(errors) < 1 or any(not e > -1.0 for e in errors) or np.any(np.diff(errors) <= 0):
                raise ValueError(f"found {show(errors)}; expected increasing relative errors, each above -1 "
                                 "(a plant with a positive value)")
        return errors


class OCPGridIn(InputModel):
    """The collocation grid and IPOPT options of the nominal and robust OCPs (flexoc.solvers.ocp.OCP)."""

    intervals: int = Field(150, ge=1, le=5000)
    """Grid intervals N over the move."""
    degree: int = Field(4, ge=1, le=9)
    """Collocation degree d."""
    solver_options: dict[str, Any] = Field(default_factory=dict)
    """IPOPT and CasADi options (max_iter, tol, ...)."""


class MinimumTimeIn(InputModel):
    """The second comparison: each method at its own shortest move under a torque bound."""

    torque_bound: Positive = Field(json_schema_extra={"x-unit": "N·m"})
    """|τ| ≤ torque_bound for every method: the rigid bang-bang (applied or shaped) and the OCPs' bound."""
    method: Literal["bisection", "nlp"] = "bisection"
    """How the OCPs' minimum time is found (flexoc.solvers.ocp.minimum_time): bisection on T, or one free-time NLP
    with bisection as the fallback (on the single-link slew the free-time NLP stops at a verified T whose torque
    bound is not active: 3.11 s against the bisection's 2.09 s)."""


class RobustnessProblemFileIn(InputModel):
    """A robustness-study problem file (see the module docstring)."""

    kind: Literal["robustness"]
    """robustness: torques designed six ways on the nominal robot, replayed on plants that are off."""
    name: str
    """Problem name: the default output folder out/<name>."""
    description: str = ""
    """A sentence on what the problem shows (also the figure's title)."""
    robot: str
    """The robot file (one joint, flexible), relative to the problem file."""
    set: dict[str, Any] = Field(default_factory=dict)
    """Robot values of the nominal robot, by dotted 1-based key path (joints.1.stiffness: 50)."""
    slew: float = Field(json_schema_extra={"x-unit": "rad"})
    """The joint's rest-to-rest move (link and motor angle), from the robot's q0; not 0."""
    base_move: Positive = Field(json_schema_extra={"x-unit": "s"})
    """Duration of the rigid move the shapers shape; every method ends at T = base_move + the EI shaper's duration."""
    parameter: str = "joints.1.stiffness"
    """The robot value that is off (a value that can be a symbolic parameter: stiffness, damping, rotor inertia, tip
    mass), by dotted 1-based key path."""
    methods: list[Literal[METHODS]] = Field(default_factory=lambda: list(METHODS), min_length=1)
    """The designs to compare: rigid, zv, zvd, ei, nominal_ocp, robust_ocp (default all six)."""
    shaper: ShaperIn = ShaperIn()
    """How the shapers are designed."""
    ocp: OCPGridIn = OCPGridIn()
    """The OCPs' grid and solver options."""
    robust: RobustOCPIn = RobustOCPIn()
    """The robust OCP's plants."""
    replay: ReplayIn = ReplayIn()
    """The replays on the plants that are off."""
    minimum_time: MinimumTimeIn | None = None
    """Also compare each method at its own minimum time under a torque bound (default: only at equal move time)."""

    @field_validator("slew")
    @classmethod
    def _moves(cls, slew: float) -> float:
        if not (np.isfinite(slew) and slew != 0.0):
            raise ValueError(f"found {show(slew)}; expected a finite, non-zero angle (rad)")
        return slew

    @field_validator("methods")
    @classmethod
    def _once(cls, methods: list) -> list:
        twice = sorted({m for m in methods if methods.count(m) > 1})
        if twice:
            raise ValueError(f"found {methods}; {', '.join(twice)} more than once: name each method once")
        return methods


@dataclass(frozen=True)
class RobustnessProblemSpec(RobotFileSpec):
    """A validated robustness study (SI units): the move, the parameter that is off, the
    methods, the OCP grid, the robust plants and the replays."""

    slew: float
    base_move: float
    parameter: str
    nominal_value: float
    """The parameter's value on the nominal robot (its unit)."""
    methods: tuple
    damping_ratio: float | None
    vtol: float
    intervals: int
    degree: int
    solver_options: dict
    robust_factors: tuple
    robust_mode: str
    robust_weight: float
    robust_specs: tuple
    """The robot specs of the robust OCP's plants."""
    errors: tuple
    settle: float
    replay_dt: float
    workers: int
    torque_bound: float | None = None
    """N·m; None: no comparison at each method's own minimum time."""
    minimum_time_method: str = "bisection"


def robustness_problem(data, file, base, robot_over) -> RobustnessProblemSpec:
    from flexoc.model.chain import parameter_value

    prob = validated(RobustnessProblemFileIn, data, file)
    spec = robot_of(prob, base, robot_over)
    where = f"invalid problem file {file}"
    if len(spec.joints) != 1 or not spec.joints[0].flexible:
        kinds = [("flexible" if j.flexible else "rigid") for j in spec.joints]
        raise ConfigError(f"{where}:\n  robot: found a robot with joints {kinds}; the robustness study shapes the "
                          "move of one flexible joint (the shaped rigid torque is the rigid inverse dynamics of the "
                          "shaped motion only for one joint): expected a robot with exactly one flexible joint")
    try:
        spec.with_values({"parameters": [*spec.parameters, prob.parameter]})
        nominal = parameter_value(spec, prob.parameter)
    except (ConfigError, ValueError, AttributeError, IndexError) as exc:
        raise ConfigError(f"{where}:\n  parameter: found {show(prob.parameter)}; expected a robot value that can be a "
                          "symbolic parameter, such as joints.1.stiffness, joints.1.damping, joints.1.rotor_inertia "
                          f"or links.1.tip_mass ({str(exc).splitlines()[-1].strip()})") from None
    if not nominal > 0:
        raise ConfigError(f"{where}:\n  parameter: {prob.parameter} is {nominal:g} on the nominal robot; relative "
                          "errors need a positive nominal value")
    r = prob.replay.errors
    errors = tuple(float(e) for e in (np.linspace(r.from_, r.to, r.count) if isinstance(r, RangeIn) else r))
    load = robot_loader(prob.robot, base)
    plants = []
    for k, factor in enumerate(prob.robust.factors, start=1):
        try:
            plants.append(load({**prob.set, **robot_over, prob.parameter: nominal * factor}))
        except ConfigError as exc:
            raise ConfigError(f"{where}:\n  robust.factors.{k}: {prob.parameter} = {nominal * factor:g} gives an "
                              f"invalid robot: {exc}") from None
    return RobustnessProblemSpec(prob.name, prob.kind, prob.description, file, base, spec, prob.slew, prob.base_move,
                                 prob.parameter, nominal, tuple(prob.methods), prob.shaper.damping_ratio,
                                 prob.shaper.vtol, prob.ocp.intervals, prob.ocp.degree, dict(prob.ocp.solver_options),
                                 tuple(prob.robust.factors), prob.robust.mode, prob.robust.weight, tuple(plants),
                                 errors, prob.replay.settle, prob.replay.dt_out, prob.replay.workers,
                                 prob.minimum_time.torque_bound if prob.minimum_time else None,
                                 prob.minimum_time.method if prob.minimum_time else "bisection")
