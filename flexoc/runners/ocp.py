"""Optimal-control problems (``kind: ocp``): solved, verified by re-simulation, compared
with the rigid model's answer (and the DAE inverse's) on the flexible robot; files,
figures, a summary."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from .._common import jsonable, write_atomically
from ..errors import SolverError
from ..export import write_controller_trajectory
from ..model.robot import Robot
from ..model.statics import rest_state
from ..model.variants import rigid_model
from ..results.trajectory import Trajectory
from ..solvers.inverse import inverse_dynamics, path_error
from ..solvers.ocp import OCP, effort, guess_from_rigid, minimum_time, solve_ocp, torque_input
from ..solvers.ocp import limits as ocp_limits
from ..solvers.simulate import simulate


def run_ocp_problem(problem, out: Path, *, progress: bool = True, log=print) -> dict:
    """Solve an optimal-control problem, verify it by re-simulation, compare it with the
    rigid model's answer applied to the flexible robot, and write files and figures."""
    robot = Robot(problem.robot_spec)
    opts = dict(problem.options)
    if opts.get("initial") == "equilibrium":    # at rest, statically deflected, at the file's link angles
        opts["initial"] = rest_state(robot, hold="links").named()
    summary = {"problem": problem.name, "source": problem.source, "files": []}
    guess = rigid_traj = reference = None
    if problem.compare_inverse is not None:
        reference, ref_effort = _inverse_reference(problem, robot, opts, summary, out, progress, log)
    if problem.guess == "rigid" or problem.compare_rigid:
        rig = rigid_model(robot)
        own = ("initial", "final", "state_bounds", "robust", "robust_weight")     # the flexible robot's
        r_opts = {k: v for k, v in opts.items() if k not in own}
        r_opts["initial"] = {_rigid_name(rig, k): v for k, v in opts["initial"].items() if _rigid_name(rig, k)}
        r_opts["final"] = {_rigid_name(rig, k): v for k, v in opts["final"].items() if _rigid_name(rig, k)}
        rigid_traj, rstats = solve_ocp(OCP(rig, tracking=list(problem.tracking), path=list(problem.path), **r_opts),
                                       guess=_rigid_guess(rig, reference))
        log(f"  rigid model: {rstats.return_status}, {rstats.iterations} iterations, {rstats.wall_time:.2f} s")
        summary["rigid_model"] = {"success": rstats.success, "iterations": rstats.iterations,
                                  "wall_time": rstats.wall_time, "cost": rstats.cost, "horizon": rstats.horizon}
        if problem.guess == "rigid":
            guess = guess_from_rigid(robot, rigid_traj) if rig.nq != robot.nq else rigid_traj
    if problem.guess == "inverse" and problem.guess_task is None:
        guess = reference               # the DAE answer of compare_inverse (it keeps within the limits)
    elif problem.guess == "inverse":
        guess = inverse_dynamics(robot, problem.guess_task, extra=list(problem.guess_extra), t_final=opts["horizon"],
                                 dt_out=opts["horizon"] / opts["intervals"])
    plants = [Robot(spec) for spec in problem.plant_specs]
    ocp = OCP(robot, tracking=list(problem.tracking), path=list(problem.path), plants=plants, **opts)
    if problem.minimum_time:
        log(f"  minimum time in {list(opts['time_bounds'])} s ({problem.minimum_time}):")
        traj, stats, trials = minimum_time(ocp, *opts["time_bounds"], method=problem.minimum_time, guess=guess,
                                           log=log)
        summary["minimum_time_trials"] = [{"T": t, "feasible": ok, "how": how} for t, ok, how in trials]
    else:
        traj, stats = solve_ocp(ocp, guess=guess)
    suffix = "" if traj.success else ".incomplete"
    summary["files"].append(os.fspath(traj.to_csv(out / f"ocp_solution{suffix}.csv")))
    if problem.outputs.get("controller"):
        summary["files"] += [os.fspath(p) for p in write_controller_trajectory(traj, out, "ocp_solution",
                                                                                problem.outputs["controller"])]
    summary["ocp"] = {k: getattr(stats, k) for k in ("success", "return_status", "iterations", "wall_time", "cost",
                                                     "constraint_violation", "horizon", "resimulation_error_rad",
                                                     "resimulation_error_m", "verified", "message")}
    summary["ocp"]["limits"] = [vars(u) for u in stats.limits]
    summary["ocp"]["active_limits"] = stats.active_limits
    log(f"  ocp: {stats.message} ({stats.wall_time:.2f} s, T = {stats.horizon:.4g} s)")
    for u in stats.limits:
        log(f"    limit {u.describe()}")
    if reference is not None:
        summary["ocp"]["effort_N2m2s"] = effort(traj)
        summary["ocp"]["effort_ratio_to_inverse"] = summary["ocp"]["effort_N2m2s"] / ref_effort
        summary["ocp"]["path_error_nodes_max_m"] = max(path_error(traj, task)["max"] for task in problem.path)
        log(f"  ocp effort {summary['ocp']['effort_N2m2s']:.4g} N²·m²·s = "
            f"{summary['ocp']['effort_ratio_to_inverse']:.3f} × the DAE answer's; path error at the nodes "
            f"{summary['ocp']['path_error_nodes_max_m']:.2e} m")
        _inverse_within_limits(summary, reference, ocp, log)
    runs = {}
    if stats.success or stats.verified:
        runs = _replays(problem, robot, traj, rigid_traj, stats, opts, summary, out, progress, log)
    from ..plotting import ocp_figures

    for path in ocp_figures(robot, traj, rigid_traj, runs, problem, out, reference=reference, limits=stats.limits):
        summary["files"].append(os.fspath(path))
        log(f"  figure {path}")
    summary["success"] = bool(stats.verified)
    write_atomically(out / "summary.json", json.dumps(summary, indent=2, default=jsonable))
    log(f"  summary {out / 'summary.json'}")
    return summary


def _inverse_reference(problem, robot, opts, summary, out, progress, log):
    """The DAE answer with the redundancy resolved by compare_inverse's extra constraints;
    the OCP starts where it starts (``opts["initial"]`` is set), so that it is one of the
    OCP's feasible motions. Returns (the answer, its effort ∫|τ|² dt in N²·m²·s)."""
    ci = problem.compare_inverse
    T, N, d = opts["horizon"], opts["intervals"], opts["degree"]
    reference = inverse_dynamics(robot, problem.path[0], extra=list(problem.path[1:]) + list(ci["extra"]),
                                 t_final=T, dt_out=T / (N * d), q_guess=ci["q_guess"] or None,
                                 stabilization=ci["stabilization"], progress=progress)
    if not reference.success:
        raise SolverError(f"compare_inverse: the DAE inverse failed: {reference.message}")
    opts["initial"] = {**{c: float(reference.q[0, j]) for j, c in enumerate(robot.coordinates)},
                       **{"v_" + c: float(reference.v[0, j]) for j, c in enumerate(robot.coordinates)}}
    ref_effort = float(np.trapezoid(np.sum(reference.tau**2, axis=1), reference.t))
    summary["inverse_reference"] = {
        "constraints": "; ".join(t.describe() for t in (*problem.path, *ci["extra"])),
        "effort_N2m2s": ref_effort, "max_abs_torque_Nm": [float(x) for x in np.max(np.abs(reference.tau), 0)],
        "path_error_max_m": float(np.max(reference.column("constraint_residual"))),
        "wall_time": reference.stats.get("wall_time")}
    reference.to_csv(out / "inverse_reference.csv")
    summary["files"].append(os.fspath(out / "inverse_reference.csv"))
    log(f"  DAE inverse ({summary['inverse_reference']['constraints']}): effort ∫|τ|² = {ref_effort:.4g} N²·m²·s")
    return reference, ref_effort


def _replays(problem, robot, traj, rigid_traj, stats, opts, summary, out, progress, log) -> dict:
    """The optimal torques (and the rigid model's, with compare_rigid) simulated on the robot
    and on each plant of a robust problem for ``settle`` s beyond T, the holding torque
    applied after T. Residual vibration is reported only for problems that end at rest;
    tracking and path errors over the move."""
    T = stats.horizon
    dt = T / opts["intervals"]
    span = round((T + problem.settle) / dt) * dt
    at_rest = bool(opts.get("rest_to_rest"))
    models = [("", robot)] + [(f" plant {k}", sol.robot) for k, sol in enumerate(stats.plant_solutions, start=1)]
    runs = {}
    for name, src in (("optimal torques", traj), ("rigid-model torques", rigid_traj)):
        if src is None or (src is rigid_traj and not problem.compare_rigid):
            continue
        for tag, model in models:
            run = simulate(model, span, torque=torque_input(src, until=span), q0=traj.q[0], v0=traj.v[0], dt_out=dt,
                           rtol=1e-10, atol=1e-12, progress=progress)
            res = {"success": run.success}
            if at_rest:
                res.update(residual_vibration(run, T))
            during = run.t <= T + 1e-12
            for k, (task, _) in enumerate(problem.tracking, start=1):
                err = path_error(run, task)["series"][during]
                res[f"tracking{k}_error_max"] = float(np.max(err))
                res[f"tracking{k}_error_rms"] = float(np.sqrt(np.mean(err**2)))
            for k, task in enumerate(problem.path, start=1):
                res[f"path{k}_error_max"] = float(np.max(path_error(run, task)["series"][during]))
            key = (name + tag).replace(" ", "_").replace("-", "_")
            summary[key] = res
            fname = ("resimulated_optimal" if src is traj else "rigid_torques_on_flexible") + tag.replace(" ", "_")
            summary["files"].append(os.fspath(run.to_csv(out / f"{fname}.csv")))
            log(f"  {name} on the {'robot' if not tag else tag.strip()}: "
                + ", ".join(f"{k} {v:.3g}" for k, v in res.items() if k != "success"))
            runs[name + tag] = run
    return runs


def residual_vibration(run: Trajectory, T: float) -> dict:
    """What is left after a move that should end at rest, over t ≥ T: the largest tip
    deflection of each flexible link (m), the largest spring deflection of each flexible
    joint (rad), and the vibration energy at T (J)."""
    robot = run.robot
    after = run.t >= T - 1e-12
    res = {}
    for j, link in enumerate(robot.spec.links, start=1):
        if not link.rigid:
            res[f"residual_tip{j}_amplitude_m"] = float(np.max(np.abs(run.tip_deflection(j)[after])))
    for j, joint in enumerate(robot.spec.joints, start=1):
        if joint.flexible:
            res[f"residual_joint{j}_deflection_rad"] = float(np.max(np.abs(run.joint_deflection(j)[after])))
    e = run.energy
    res["energy_at_T_J"] = float(e["kinetic"][after][0] + e["elastic"][after][0])
    return res


def _inverse_within_limits(summary, reference, ocp, log):
    """How the DAE answer uses the same limits as the OCP (the comparison is fair only if it
    keeps within them too)."""
    lims = ocp_limits.resolve(ocp)
    uses = ocp_limits.use(lims, ocp.robot, reference)
    summary["inverse_reference"]["limits"] = [vars(u) for u in uses]
    over = [u.describe() for u in uses if u.sense * (u.peak - u.limit) > 1e-3 * (abs(u.limit) or 1.0)]
    summary["inverse_reference"]["within_limits"] = not over
    if over:
        log("  the DAE answer exceeds the OCP's limits: " + "; ".join(over))


def _rigid_guess(rig, reference):
    """The rigid model's guess from the DAE reference (its link motion), if there is one."""
    if reference is None:
        return None
    K = len(reference.t)
    q, v = np.zeros((K, rig.nq)), np.zeros((K, rig.nq))
    for j, c in enumerate(rig.coordinates):
        name = c + "_link" if c + "_link" in reference.coordinates else c
        if name in reference.coordinates:
            q[:, j], v[:, j] = reference.column(name), reference.column("v_" + name)
    return Trajectory(reference.t, q, v, np.zeros_like(q), reference.tau, rig.coordinates, robot=rig)


def _rigid_name(rig, name):
    """Map a flexible-robot state name (q1_link, v_q1_motor) to the rigid model's (q1, v_q1)."""
    pre = "v_" if name.startswith("v_") else ""
    base = name[len(pre):]
    if base in rig.coordinates:
        return name
    for suffix in ("_link", "_motor"):
        if base.endswith(suffix) and base[: -len(suffix)] in rig.coordinates:
            return pre + base[: -len(suffix)] if suffix == "_link" else None
    return None
