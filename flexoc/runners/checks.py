"""What can be known of a problem without integrating it, checked by the same functions for
``flexoc check`` and before ``flexoc run`` writes anything: a file that passes ``check``
does not fail ``run`` for a reason ``check`` could see.

On top of what loading the file checks (keys, values, robots, formulas and tables, inputs
finite over the run, file paths, output grid size; :func:`flexoc.config.problem.load_problem`),
:func:`check_problem` builds each robot and checks

* its mass matrix at q0: a joint that drives nothing with inertia about its axis (a rod
  turning about its own axis without a rotor) makes it singular, and no torque would give a
  defined acceleration;
* the names a problem uses against the robot's coordinates and series: initial states, plot
  series, OCP boundary conditions and bounds, inverse-kinematics guesses;
* the names of the files it will write (plots, applied cases) against the output folder.

Errors are :class:`~flexoc.errors.ConfigError` naming the file and the key.
"""

from __future__ import annotations

import functools

import numpy as np

from ..config._messages import show
from ..config.paths import name_problem
from ..errors import ConfigError, ModelError
from ..model.robot import Robot
from ..results.series import coordinate_index, joint_of
from ..results.trajectory import Trajectory

__all__ = ["CHECKS", "built_robot", "check_problem", "check_robot", "initial_state", "robots_of"]



def check_robot(robot: Robot, where: str | None = None) -> None:
    """Refuse a robot whose mass matrix at q0 is singular (:meth:`Robot.check_inertia`);
    ``where`` prefixes the message (the problem file and case), None for a robot file."""
    robot.check_inertia(where=where)


def initial_state(robot: Robot, q_named: dict, v_named: dict, where: str = "initial"):
    """q0, v0 from values by coordinate name (others: the robot's q0, rest).

    Raises
    ------
    ConfigError
        For a name that is not one of the robot's coordinates, at ``<where>.q.<name>``.
    """
    q, v = robot.q0(), np.zeros(robot.nq)
    for names, vec, what in ((q_named, q, "q"), (v_named, v, "v")):
        for name, val in names.items():
            if name not in robot.coordinates:
                raise ConfigError(f"{where}.{what}.{name}: unknown coordinate; coordinates are "
                                  f"{', '.join(robot.coordinates)}")
            vec[robot.coordinates.index(name)] = float(val)
    return q, v


def robots_of(problem) -> dict:
    """One :class:`Robot` per case of a simulation problem, by case name (cases with the
    same robot share one; see :func:`built_robot`)."""
    return {case.name: built_robot(case.robot_spec) for case in problem.cases}


@functools.lru_cache(maxsize=32)
def built_robot(spec) -> Robot:
    """The :class:`Robot` of a spec, built once per process for the check and the run."""
    return Robot(spec)


def _series(plot: dict) -> list:
    """(key, series name) of every series a plot draws."""
    ys = plot["y"] if isinstance(plot["y"], list) else [plot["y"]]
    return [("y", y) for y in ys] + [("x", plot.get("x", "t"))]


def check_simulate(problem) -> dict:
    """Robots, initial states and plot series of every case; returns the robots by case."""
    robots = robots_of(problem)
    file = problem.source
    for k, case in enumerate(problem.cases, start=1):
        where = f"invalid problem file {file}: case {show(case.name)} (cases.{k})"
        robot = robots[case.name]
        check_robot(robot, where)
        try:
            initial_state(robot, case.q_init, case.v_init)
        except ConfigError as exc:
            raise ConfigError(f"{where}: {exc}") from None
        empty = Trajectory.at_rest(robot)
        for n, plot in enumerate(problem.plots, start=1):
            if plot.get("cases") and case.name not in plot["cases"]:
                continue
            for key, y in _series(plot):
                try:
                    empty.column(y)
                except KeyError:
                    raise ConfigError(f"invalid problem file {file}: plots.{n}.{key}: no series {show(y)} for case "
                                      f"{show(case.name)}; series are {', '.join(empty.columns())}") from None
    return {"robots": robots}


def _state_names(robot: Robot) -> set:
    return set(robot.coordinates) | {f"v_{c}" for c in robot.coordinates}


def check_inverse(problem) -> dict:
    """The robot, the names of the guess, the applied cases' file names."""
    file = problem.source
    where = f"invalid problem file {file}"
    robot = built_robot(problem.robot_spec)
    check_robot(robot, where)
    for name in problem.q_guess:      # a coordinate of the robot, or of its rigid-joint variant (q<i>)
        try:
            coordinate_index(robot.coordinates, name if joint_of(name) is None or name in robot.coordinates
                             or f"{name}_link" not in robot.coordinates else f"{name}_link")
        except KeyError:
            raise ConfigError(f"{where}:\n  q_guess.{name}: unknown coordinate; coordinates are "
                              f"{', '.join(robot.coordinates)}") from None
    seen = {f"inverse_{j}_joints" for j in problem.joints}
    for k, case in enumerate(problem.apply, start=1):
        problem_text = name_problem(case["name"])
        if problem_text or case["name"] in seen:
            raise ConfigError(f"{where}:\n  apply.{k}.name: found {show(case['name'])}; "
                              + (problem_text or "already the name of another output file; expected a unique name"))
        seen.add(case["name"])
    return {"robot": robot}


def check_ocp(problem) -> dict:
    """The robot, the states named in initial, final and state_bounds, the options."""
    from ..solvers.ocp import OCP

    file = problem.source
    where = f"invalid problem file {file}"
    robot = built_robot(problem.robot_spec)
    check_robot(robot, where)
    states = _state_names(robot)
    for key in ("initial", "final", "state_bounds"):
        values = problem.options.get(key) or {}
        for name in values if isinstance(values, dict) else ():      # initial: equilibrium is a word
            if name not in states:
                raise ConfigError(f"{where}:\n  {key}.{name}: unknown state; states are the coordinates "
                                  f"({', '.join(robot.coordinates)}) and their velocities v_<coordinate>")
    plants = [built_robot(spec) for spec in problem.plant_specs]
    options = {k: v for k, v in problem.options.items() if not (k == "initial" and isinstance(v, str))}
    try:
        OCP(robot, tracking=list(problem.tracking), path=list(problem.path), plants=plants, **options)
    except (ModelError, TypeError) as exc:
        raise ConfigError(f"{where}: {exc}") from None
    return {"robot": robot}


def check_campbell(problem) -> dict:
    """The robot, and that the spinning joint's rates leave a steady state to linearise
    about (at the first rate: a gravity that turns with the links has none)."""
    from ..errors import SolverError
    from ..model.linear import spinning_state

    where = f"invalid problem file {problem.source}"
    robot = built_robot(problem.robot_spec)
    check_robot(robot, where)
    try:
        spinning_state(robot, {problem.joint: problem.rates[0]})
    except SolverError as exc:
        raise ConfigError(f"{where}:\n  rates: {exc}") from None
    return {"robot": robot}


def check_robustness(problem) -> dict:
    """The nominal robot and the robust OCP's plants (mass matrices), and that the nominal
    robot has a vibration mode to design the shapers for (a positive first natural frequency)."""
    where = f"invalid problem file {problem.source}"
    robot = built_robot(problem.robot_spec)
    check_robot(robot, where)
    for k, spec in enumerate(problem.robust_specs, start=1):
        check_robot(built_robot(spec), f"{where}: robust.factors.{k}")
    try:
        freqs = robot.natural_frequencies()
    except ModelError as exc:
        raise ConfigError(f"{where}:\n  robot: {exc}") from None
    if not np.any(freqs > 1e-9):
        raise ConfigError(f"{where}:\n  robot: no vibration mode (natural frequencies {freqs.tolist()} Hz): the "
                          "shapers need a first natural frequency above 0")
    return {"robot": robot}


#: problem kind -> check(problem) -> what was built (robots), raising ConfigError
CHECKS = {"simulate": check_simulate, "inverse": check_inverse, "ocp": check_ocp, "campbell": check_campbell,
          "robustness": check_robustness}


def check_problem(problem) -> dict:
    """Everything about a validated problem that can be known without integrating it (see
    the module docstring); returns what was built on the way (the robots)."""
    return CHECKS[problem.kind](problem)
