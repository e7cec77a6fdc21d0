"""Problem files (``problems/*.yaml``): which robot, which cases, inputs, solver, outputs.

A simulation problem::

    kind: simulate
    name: paper_single_link_stiffness
    robot: ../configs/paper_single_link.yaml      # relative to this file
    set: {links.1.modes.bending_y: 4}             # robot overrides for every case
    t_final: 10.0                                 # s
    dt_out: 0.01                                  # s, output grid
    solver: {integrator: idas, rtol: 1.0e-8, atol: 1.0e-10, compiled: false}
    torque: {1: {expression: "sin(pi*t)", from: 0, to: 2}}   # N·m, per joint (1-based)
    prescribed: {1: "0.5*t**2"}                   # rad, actuated coordinate of joint 1
    initial: {q: {d1_1: 0.01}, v: {}}             # by coordinate name, else the robot's q0 / rest
    cases:
      - {name: k10, label: "k = 10 N·m/rad", set: {joints.1.stiffness: 10}}
    plots:
      - {file: fig5.png, y: q1_motor, title: "...", ylabel: "q1 (rad)", ylim: [-1, 1]}
    outputs: {csv: true, npz: false}
    limits: {max_wall_time: 600}                  # s per case (see flexoc.config.limits)

Each case may also override ``torque``, ``prescribed`` and ``initial``. Inputs are those of
:mod:`flexoc.solvers.inputs`. Key paths in messages are dotted and 1-based, as for robot files.

Every kind of problem file takes ``limits`` (:mod:`flexoc.config.limits`), and the files it
names (``robot``, tables) must lie in the problem's folder tree or the working directory
unless ``allow_outside`` (:mod:`flexoc.config.paths`).
"""

from __future__ import annotations

import dataclasses
import difflib
import os
from collections.abc import Mapping
from pathlib import Path

from flexoc.config._input import InputModel
from flexoc.config._messages import show
from flexoc.config._yaml import plain, read_yaml
from flexoc.config.campbell_file import CampbellProblemSpec, campbell_problem
from flexoc.config.inverse_file import InverseProblemSpec, inverse_problem
from flexoc.config.limits import Limits
from flexoc.config.ocp_file import OCPProblemSpec, ocp_problem
from flexoc.config.paths import confine_paths
from flexoc.config.problem_base import check_samples, set_key, validated
from flexoc.config.robustness_file import RobustnessProblemSpec, robustness_problem
from flexoc.config.simulate_file import Case, Problem, simulate_problem
from flexoc.errors import ConfigError

#: problem kind -> loader(data, file, base_dir, robot_overrides) -> validated spec
KINDS = {"simulate": simulate_problem, "inverse": inverse_problem, "ocp": ocp_problem,
         "campbell": campbell_problem, "robustness": robustness_problem}

#: keys that only problem files have (a file with one of them and no ``kind`` is a problem file)
PROBLEM_KEYS = ("kind", "robot", "t_final", "horizon", "cases", "task", "sweep", "torque", "prescribed", "plots")

#: first parts of an override path that address the robot of every case
ROBOT_ROOTS = ("joints", "links", "gravity", "geometry", "foreshortening")


def looks_like_problem(data) -> bool:
    """Whether parsed YAML is a problem file rather than a robot file (it has a ``kind``, or
    keys only problem files have and no ``joints``)."""
    if not isinstance(data, dict):
        return False
    return "kind" in data or (any(k in data for k in PROBLEM_KEYS) and "joints" not in data)


def load_problem(source: str | os.PathLike | Mapping, *, overrides: Mapping | None = None,
                 allow_outside: bool = False) -> Problem | InverseProblemSpec | OCPProblemSpec:
    """Read and validate a problem file; every robot of every case is validated too.

    Parameters
    ----------
    source
        Path of a problem file, or its content as a dict (paths in it are then relative to
        the working directory).
    overrides
        Dotted keys of the problem to set (``t_final``, ``solver.rtol``, ``limits.max_samples``);
        keys that start with ``joints.``, ``links.``, ``gravity``, ``geometry`` or
        ``foreshortening`` override the robot of every case.
    allow_outside
        Read robot and table files wherever they are; by default only inside the problem's
        folder tree or the working directory (see :mod:`flexoc.config.paths`).

    Raises
    ------
    ConfigError
        Naming the file, the key, the value found and what is expected.
    """
    if isinstance(source, Mapping):
        data, file, base = plain(source), "<dict>", Path.cwd()
    else:
        path = Path(source)
        data, file, base = read_yaml(path, kind="problem"), os.fspath(source), path.parent
    if not isinstance(data, dict):
        raise ConfigError(f"invalid problem file {file}: expected a mapping of keys, found {show(data)}")
    robot_over = {}
    for key, value in (overrides or {}).items():
        if key.split(".")[0] in ROBOT_ROOTS:
            robot_over[key] = value
        else:
            set_key(data, key.split("."), value, file)
    loader = KINDS.get(_kind(data, file))
    limits = validated(_LimitsSection, {"limits": data.pop("limits")}, file).limits if "limits" in data else Limits()
    confine_paths(data, file, base, allow_outside=allow_outside)
    spec = loader(data, file, base, robot_over)
    spec = dataclasses.replace(spec, limits=limits)
    _check_grid(spec, limits)
    return spec


def _kind(data: dict, file: str) -> str:
    """The problem's kind; a missing or unknown one is an error listing the kinds."""
    kind = data.get("kind")
    if isinstance(kind, str) and kind in KINDS:
        return kind
    kinds = ", ".join(KINDS)
    if "kind" not in data:
        found = "required key is missing"
    else:
        close = difflib.get_close_matches(str(kind), list(KINDS), n=1) if isinstance(kind, str) else []
        found = f"found {show(kind)}" + (f"; did you mean {close[0]!r}?" if close else "")
    raise ConfigError(f"invalid problem file {file}:\n  kind: {found}; expected one of {kinds} (simulate: forward "
                      "simulation of cases or a sweep, inverse: torques for a task, ocp: optimal control, "
                      "campbell: frequencies about steady spins, robustness: torque designs replayed on "
                      "plants that are off)")


def _check_grid(spec, limits: Limits) -> None:
    """Output grids within ``limits.max_samples`` (every case's robot)."""
    if not hasattr(spec, "dt_out"):
        return
    robots = [c.robot_spec for c in spec.cases] if hasattr(spec, "cases") else [spec.robot_spec]
    biggest = max(robots, key=lambda r: sum(2 if j.flexible else 1 for j in r.joints) + sum(lk.n_modes
                                                                                           for lk in r.links))
    check_samples(spec.source, spec.t_final, spec.dt_out, biggest, limits)


class _LimitsSection(InputModel):
    """The ``limits`` section alone, so that its messages carry its key (``limits.max_cases``)."""

    limits: Limits


__all__ = ["KINDS", "PROBLEM_KEYS", "CampbellProblemSpec", "Case", "InverseProblemSpec", "OCPProblemSpec", "Problem",
           "RobustnessProblemSpec", "load_problem", "looks_like_problem"]
