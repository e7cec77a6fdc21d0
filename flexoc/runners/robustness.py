"""Robustness studies (``kind: robustness``): one rest-to-rest move of a flexible joint,
its torque designed six ways on the NOMINAL robot, every torque replayed on plants whose
parameter (the spring stiffness, say) is off, as a sweep; a table, a summary and a figure.

The six designs, all ending at the same move time T = ``base_move`` + the EI shaper's
duration (the shapers are designed from the nominal robot's first natural frequency f₁,
Hz, and damping ratio ζ):

1. ``rigid`` — the rigid model's (flexoc.model.variants.rigid_model) minimum-effort torque
   over T, applied as it is (rigid-model feedforward);
2.–4. ``zv``, ``zvd``, ``ei`` — the rigid model's minimum-effort torque τ_r over
   T − d (d the shaper's duration), shaped: τ(t) = Σ A_i τ_r(t − t_i) (τ_r = 0 outside its
   move). This is the torque applied; for one joint whose rigid model is linear (a link in
   the horizontal plane: J q̈ = τ) it equals the rigid inverse dynamics of the shaped motion
   Σ A_i q_r(t − t_i), which the runner checks and reports
   (``shaped_torque_vs_inverse_dynamics_Nm``). The shaped torque is piecewise linear with
   breaks at t_k + t_i, and is applied exactly as such a table;
5. ``nominal_ocp`` — rest_to_rest on the nominal robot, minimum effort
   (flexoc.solvers.ocp);
6. ``robust_ocp`` — the same with ``plants``: the robot with the parameter × each of
   ``robust.factors``, in ``robust.mode`` (constraints: every plant ends at rest too).

After T every torque is the holding torque of the end configuration (zero in the plane).

With ``minimum_time: {torque_bound: b}`` every method is designed once more at its own
shortest move under |τ| ≤ b (:func:`own_minimum_time`: the rigid bang-bang applied or shaped,
the OCPs' minimum time) and replayed the same way; the rows say which comparison they belong
to (``equal_time`` or ``own_minimum_time``) and their T.

Replays: for each relative error e of ``replay.errors`` the plant is the nominal robot
with the parameter × (1 + e) (a symbolic parameter: one model serves every plant); every
design is simulated on it (IDAS, rtol 1e-10) to T + ``settle`` and the residual vibration
is measured over [T, T + settle]: the largest |tip deflection| (m, transverse, the link's
frame), the largest |spring deflection| |q_motor − q_link| (rad), the vibration energy at T
(J), and each as a fraction of the rigid feedforward's at the same error. The cases (one
per error) run serially or on Dask like a sweep (:mod:`flexoc.runners.sweeps`), with a
progress bar.

Files: ``robustness.csv`` (one row per error, comparison and method), ``designs.csv`` (every
design's torque on a common grid; ``designs_own_minimum_time.csv`` likewise), ``summary.json``,
``robustness.png`` (residual against the error, log axis, with 5 % of the rigid feedforward's
marked; a panel per comparison).
"""

from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path

import numpy as np

from .._common import jsonable, write_atomically
from ..errors import SolverError
from ..model.robot import Robot
from ..model.variants import rigid_model
from ..solvers import shaping
from ..solvers.ocp import OCP, effort, guess_from_rigid, solve_ocp, torque_input
from ..solvers.simulate import simulate
from .ocp import residual_vibration
from .sweeps import one_line, progress_bar, run_on_dask

SHAPERS = {"zv": shaping.zv, "zvd": shaping.zvd, "ei": shaping.ei}
COLUMNS = ("case", "error", "value", "comparison", "method", "T_s", "residual_tip_m", "residual_deflection_rad",
           "energy_at_T_J", "tip_ratio_to_rigid", "deflection_ratio_to_rigid", "status", "message", "wall_time_s")
LABELS = {"rigid": "rigid-model feedforward", "zv": "ZV shaped", "zvd": "ZVD shaped", "ei": "EI shaped",
          "nominal_ocp": "nominal OCP", "robust_ocp": "robust OCP"}
COMPARISONS = ("equal_time", "own_minimum_time")
SIM = {"rtol": 1e-10, "atol": 1e-12}
"""The replays' tolerances: the nominal OCP leaves ~1e-6 of the rigid feedforward's vibration,
which the integrator must resolve."""


def run_robustness_problem(problem, out: Path, *, progress: bool = True, log=print) -> dict:
    """Design, replay and report a validated
    :class:`~flexoc.config.robustness_file.RobustnessProblemSpec` (see the module docstring)."""
    robot = Robot(problem.robot_spec)
    study = design(problem, robot, log=log)
    summary = {"problem": problem.name, "source": problem.source, "files": [], **study["summary"]}
    if problem.torque_bound is not None:
        own = own_minimum_time(problem, robot, study, log=log)
        study["own_time"] = own["designs"]
        summary["own_minimum_time"] = own["summary"]
    rows = replay_all(problem, study, progress=progress, log=log)
    summary["replays"] = _aggregate(problem, rows)
    files = [_write_rows(out / "robustness.csv", rows), _write_designs(out / "designs.csv", study)]
    from ..plotting import robustness_figure

    files.append(robustness_figure(rows, problem, out / "robustness.png", T=study["T"]))
    if problem.torque_bound is not None:
        files.append(_write_designs(out / "designs_own_minimum_time.csv", study, own=True))
    summary["files"] = [os.fspath(f) for f in files]
    failed = [r for r in rows if r["status"] != "ok"]
    designs_ok = all(d["success"] for d in summary["designs"].values()) and all(
        d["success"] for d in summary.get("own_minimum_time", {}).get("designs", {}).values())
    summary["success"] = bool(designs_ok and not failed)
    for r in failed:
        log(f"  replay failed: error {r['error']:+.3f}, {r['comparison']} {r['method']}: {r['message']}")
    write_atomically(out / "summary.json", json.dumps(summary, indent=2, default=jsonable))
    for f in files:
        log(f"  wrote {f}")
    log(f"  summary {out / 'summary.json'}")
    return summary


# ============================================================== the designs
def design(problem, robot: Robot, *, log=print) -> dict:
    """Every method's torque on the nominal robot: {"T": s, "designs": {method: torque input
    (one {times, values} table per joint, to T + settle)}, "q0", "summary"}."""
    freqs = robot.natural_frequencies()
    f1 = float(freqs[freqs > 1e-9][0])
    zeta = first_mode_damping(robot, f1) if problem.damping_ratio is None else problem.damping_ratio
    shapers = {"zv": shaping.zv(f1, zeta), "zvd": shaping.zvd(f1, zeta),
               "ei": shaping.ei(f1, zeta, vtol=problem.vtol)}
    T = problem.base_move + shapers["ei"].duration
    span = T + problem.settle
    log(f"  nominal robot: f1 = {f1:.5g} Hz, zeta = {zeta:.3g}; shaper durations ZV {shapers['zv'].duration:.4f} s, "
        f"ZVD {shapers['zvd'].duration:.4f} s, EI {shapers['ei'].duration:.4f} s; every move ends at T = "
        f"{problem.base_move:g} + {shapers['ei'].duration:.4f} = {T:.4f} s")
    rig = rigid_model(robot)
    q0 = robot.q0()
    j_link, j_motor = robot.link_indices[0], robot.motor_indices[0]
    start = float(q0[j_link])
    final = {robot.coordinates[j_link]: start + problem.slew, robot.coordinates[j_motor]: float(q0[j_motor])
             + problem.slew}
    q_end = q0.copy()
    q_end[[j_link, j_motor]] += problem.slew
    hold = robot.inverse_dynamics(q_end, np.zeros(robot.nq), np.zeros(robot.nq))[robot.motor_indices]
    rigid_cache = {}

    def rigid_move(duration):
        if duration not in rigid_cache:
            ocp = OCP(rig, horizon=duration, intervals=problem.intervals, degree=problem.degree,
                      initial={rig.coordinates[0]: start}, final={rig.coordinates[0]: start + problem.slew},
                      rest_to_rest=True, effort=1.0)
            traj, stats = solve_ocp(ocp)
            if not stats.success:
                raise SolverError(f"the rigid model's minimum-effort move over {duration:g} s failed: {stats.message}")
            rigid_cache[duration] = (traj, stats)
        return rigid_cache[duration]

    designs, info = {}, {}
    for method in problem.methods:
        t0 = time.perf_counter()
        if method == "rigid":
            traj, stats = rigid_move(T)
            designs[method] = torque_input(traj, until=span)
            info[method] = _design_info(stats, t0, effort=effort(traj))
        elif method in SHAPERS:
            s = shapers[method]
            traj, stats = rigid_move(T - s.duration)
            table = shaped_table(traj.t, traj.tau[:, 0], s, hold=float(hold[0]), until=span)
            designs[method] = [table]
            info[method] = _design_info(stats, t0, effort=_table_effort(table, T))
            info[method].update(shaper={"kind": s.kind, "times_s": s.times.tolist(),
                                        "amplitudes": s.amplitudes.tolist(), "duration_s": s.duration},
                                base_move_s=T - s.duration,
                                shaped_torque_vs_inverse_dynamics_Nm=_shaped_identity(rig, traj, s, table, T))
        else:
            traj, stats = _ocp_design(problem, robot, method, T, final, rigid_move(T)[0])
            if not (stats.success or stats.verified):
                log(f"  {method}: {stats.message}")
            designs[method] = torque_input(traj, until=span)
            info[method] = _design_info(stats, t0, effort=effort(traj))
        log(f"  {LABELS[method]}: {info[method]['message']} ({info[method]['wall_time_s']:.1f} s), "
            f"effort {info[method]['effort_N2m2s']:.4g} N²·m²·s, peak |tau| {_peak(designs[method], T):.4g} N·m")
        info[method]["peak_torque_Nm"] = _peak(designs[method], T)
    summary = {"move_time_s": T, "slew_rad": problem.slew, "base_move_s": problem.base_move,
               "first_frequency_Hz": f1, "natural_frequencies_Hz": freqs.tolist(), "damping_ratio": zeta,
               "parameter": problem.parameter, "nominal_value": problem.nominal_value,
               "robust": {"factors": list(problem.robust_factors), "mode": problem.robust_mode,
                          "weight": problem.robust_weight},
               "settle_s": problem.settle, "designs": info}
    return {"T": T, "span": span, "designs": designs, "q0": q0, "hold": float(hold[0]), "summary": summary}


def own_minimum_time(problem, robot: Robot, study: dict, *, log=print) -> dict:
    """Each method at its own shortest move under |τ| ≤ ``minimum_time.torque_bound`` (N·m):
    the rigid model's bang-bang (+b for T_r/2, −b after, T_r = 2√(|θ| J / b), J the rigid
    model's inertia: exact for a linear rigid model, which is checked), applied as is or shaped
    (the shapers' amplitudes are positive and sum to 1, so the shaped torque keeps the bound;
    T = T_r + the shaper's duration); the nominal OCP through
    :func:`flexoc.solvers.ocp.minimum_time` (``minimum_time.method``: bisection on T, or one
    free-time NLP from the fixed-horizon solution at the upper bound with bisection as the
    fallback) in [T_r, T_r + 1/f₁]: no move of the
    flexible robot is shorter than T_r (its angular momentum about the axis obeys dH/dt = τ as
    the rigid model's does, and the inertia-weighted mean angle must turn by θ: exact for the
    linearised robot, the exact geometry changing the inertia at second order in the
    deflection), and T_r + 1/f₁
    is the EI-shaped bang-bang's duration. The robust OCP: in mode ``constraints`` likewise
    (every plant must end at rest); in mode ``penalty`` the plants constrain nothing, so its
    shortest move is the nominal OCP's T, at which it is solved (the plants' vibration then
    penalised as at equal time)."""
    from ..errors import ModelError
    from ..solvers.ocp import minimum_time

    b = problem.torque_bound
    rig = rigid_model(robot)
    q0 = robot.q0()
    start = float(q0[robot.link_indices[0]])
    M0, M1 = (float(rig.mass_matrix([x])[0, 0]) for x in (start, start + problem.slew))
    bias = float(np.abs(rig.bias([start + 0.5 * problem.slew], [1.0])[0]))
    if abs(M1 - M0) > 1e-12 * M0 or bias > 1e-12 * M0:
        raise ModelError("minimum_time: the rigid bang-bang move is exact only for a linear rigid model (constant "
                         f"inertia, no bias); this robot's rigid model has J = {M0:g} .. {M1:g} kg·m², bias {bias:g}")
    T_r = 2.0 * math.sqrt(abs(problem.slew) * M0 / b)
    sign = math.copysign(b, problem.slew)
    d = 1e-9 * T_r
    bang_t = np.array([0.0, 0.5 * T_r - d, 0.5 * T_r + d, T_r])
    bang_tau = np.array([sign, sign, -sign, -sign])
    f1 = study["summary"]["first_frequency_Hz"]
    zeta = study["summary"]["damping_ratio"]
    hold = study["hold"]
    designs, info, nominal_traj = {}, {}, None
    log(f"  own minimum time under |tau| <= {b:g} N·m: rigid bang-bang T_r = {T_r:.4f} s")
    for method in problem.methods:
        t0 = time.perf_counter()
        if method == "rigid" or method in SHAPERS:
            if method == "rigid":
                s = shaping.Shaper([0.0], [1.0], kind="none")     # the bang-bang as it is
            elif method == "ei":
                s = shaping.ei(f1, zeta, vtol=problem.vtol)
            else:
                s = SHAPERS[method](f1, zeta)
            T = T_r + s.duration
            table = shaped_table(bang_t, bang_tau, s, hold=hold, until=T + problem.settle)
            designs[method] = {"T": T, "torque": [table]}
            info[method] = {"success": True, "T_s": T, "message": f"bang-bang over {T_r:.4f} s" + (
                f", shaped ({s.kind}, +{s.duration:.4f} s)" if method != "rigid" else ""),
                "effort_N2m2s": _table_effort(table, T), "wall_time_s": time.perf_counter() - t0}
        else:
            final = {robot.coordinates[i]: float(q0[i]) + problem.slew
                     for i in (robot.link_indices[0], robot.motor_indices[0])}
            lo, hi = T_r, T_r + 1.0 / f1
            base = dict(horizon=hi, intervals=problem.intervals, degree=problem.degree, final=final,
                        rest_to_rest=True, effort=1.0, torque_bounds=(-b, b), time_bounds=(lo, hi),
                        # an infeasible trial of the bisection (T near T_r) stops after 200 iterations,
                        # not 1000; the feasible ones here converge in < 50
                        solver_options={"max_iter": 200, **problem.solver_options})
            if method == "robust_ocp":
                base.update(plants=[Robot(spec) for spec in problem.robust_specs], robust=problem.robust_mode,
                            robust_weight=problem.robust_weight)
            nominal_T = designs.get("nominal_ocp", {}).get("T")
            if method == "robust_ocp" and problem.robust_mode == "penalty" and nominal_T is not None:
                traj, stats = solve_ocp(OCP(robot, **{**base, "horizon": nominal_T}), guess=nominal_traj)
                trials = [(nominal_T, stats.success, "the nominal OCP's minimum time (penalty mode)")]
            else:
                traj, stats, trials = minimum_time(OCP(robot, **base), lo, hi, method=problem.minimum_time_method,
                                                   log=log)
            if method == "nominal_ocp":
                nominal_traj = traj
            T = float(stats.horizon)
            designs[method] = {"T": T, "torque": torque_input(traj, until=T + problem.settle)}
            info[method] = {"success": bool(stats.verified), "T_s": T, "message": stats.message,
                            "trials": [{"T": t, "feasible": ok, "how": how} for t, ok, how in trials],
                            "effort_N2m2s": effort(traj), "wall_time_s": time.perf_counter() - t0}
        info[method]["peak_torque_Nm"] = _peak(designs[method]["torque"], designs[method]["T"])
        log(f"  {LABELS[method]} at its own minimum time: T = {designs[method]['T']:.4f} s, {info[method]['message']} "
            f"({info[method]['wall_time_s']:.1f} s), peak |tau| {info[method]['peak_torque_Nm']:.4g} N·m")
    return {"designs": designs, "summary": {"torque_bound_Nm": b, "rigid_bang_bang_s": T_r, "designs": info}}


def _ocp_design(problem, robot, method, T, final, rigid_traj):
    """The nominal (or robust) minimum-effort OCP over T, from the rigid move as the guess
    (the robust one from the nominal solution when there is one)."""
    base = dict(horizon=T, intervals=problem.intervals, degree=problem.degree, final=final, rest_to_rest=True,
                effort=1.0, solver_options=dict(problem.solver_options))
    guess = guess_from_rigid(robot, rigid_traj)
    if method == "nominal_ocp":
        return solve_ocp(OCP(robot, **base), guess=guess)
    nominal, nstats = solve_ocp(OCP(robot, **base), guess=guess)
    if nstats.success:
        guess = nominal
    plants = [Robot(spec) for spec in problem.robust_specs]
    return solve_ocp(OCP(robot, plants=plants, robust=problem.robust_mode, robust_weight=problem.robust_weight,
                         **base), guess=guess)


def _design_info(stats, t0, *, effort):
    return {"success": bool(stats.success or stats.verified), "converged": stats.return_status,
            "verified": bool(stats.verified), "iterations": stats.iterations, "message": stats.message,
            "wall_time_s": time.perf_counter() - t0, "effort_N2m2s": float(effort)}


def first_mode_damping(robot: Robot, f1: float) -> float:
    """Damping ratio ζ = −Re s / |s| of the nominal robot's eigenvalue pair whose undamped
    frequency |s|/2π is nearest f₁ (Hz), from its linearisation at rest (0 if undamped)."""
    lam = np.linalg.eigvals(robot.linearize().A)
    lam = lam[np.abs(lam) > 1e-9 * max(1.0, float(np.max(np.abs(lam))))]
    s = lam[np.argmin(np.abs(np.abs(lam) / (2 * math.pi) - f1))]
    return float(min(max(-s.real / abs(s), 0.0), 0.999))


def shaped_table(t, tau, shaper: shaping.Shaper, *, hold: float, until: float) -> dict:
    """The shaped torque Σ A_i τ(t − t_i) of a piecewise-linear torque τ (N·m, samples at
    ``t``, 0 outside [t₀, t_N]) as a {times, values} table, exact: its breaks are t_k + t_i,
    each jump (at t_i and t_N + t_i) a ramp of 1e-9 of the move; then ``hold`` (N·m) to
    ``until`` (s)."""
    t, tau = np.asarray(t, float), np.asarray(tau, float)
    end = float(t[-1] + shaper.duration)
    breaks = np.unique(np.round(np.concatenate([t + ti for ti in shaper.times]), 12))
    eps = 1e-9 * end

    def value(s, side):
        out = 0.0
        for ti, ai in zip(shaper.times, shaper.amplitudes):
            x = s - ti
            inside = (t[0] + 1e-12 < x < t[-1] - 1e-12) or (abs(x - t[0]) <= 1e-12 and side > 0) or \
                (abs(x - t[-1]) <= 1e-12 and side < 0)      # at an end: the side the copy is on
            if inside:
                out += ai * float(np.interp(min(max(x, t[0]), t[-1]), t, tau))
        return out

    times, values = [], []
    for b in breaks:
        left, right = value(b, -1), value(b, +1)
        if b > 0 and abs(left - right) > 1e-12 * (1 + abs(left)):
            times += [float(b), float(b + eps)]
            values += [left, right]
        else:
            times.append(float(b))
            values.append(right if b == 0 else left)
    times += [times[-1] + eps, float(until)]      # (after the last copy's jump to 0) the holding torque
    values += [hold, hold]
    if np.any(np.diff(times) <= 0):
        raise SolverError(f"shaped_table: breaks closer than {eps:.3g} s; the table's times must increase")
    return {"times": times, "values": values}


def _shaped_identity(rig, traj, shaper, table, T) -> float:
    """max |shaped torque − rigid inverse dynamics of the shaped motion| (N·m) on a grid of
    the move, away from the jumps: 0 (to rounding) for a linear rigid model."""
    t = np.linspace(0.0, T, 2001)[1:-1] + 0.37 * T / 2000     # off the breaks
    q, v, a = (traj.column(c) for c in (rig.coordinates[0], "v_" + rig.coordinates[0], "a_" + rig.coordinates[0]))

    def shaped(y, hold_end):
        out = np.zeros_like(t)
        for ti, ai in zip(shaper.times, shaper.amplitudes):
            x = t - ti
            val = np.interp(x, traj.t, y)
            val = np.where(x < traj.t[0], y[0] if hold_end else 0.0, val)
            val = np.where(x > traj.t[-1], y[-1] if hold_end else 0.0, val)
            out += ai * val
        return out

    qs, vs, as_ = shaped(q, True), shaped(v, False), shaped(a, False)
    ident = np.array([rig.inverse_dynamics([qq], [vv], [aa])[0] for qq, vv, aa in zip(qs, vs, as_)])
    applied = np.interp(t, table["times"], table["values"])
    return float(np.max(np.abs(ident - applied)))


def _table_effort(table, T) -> float:
    """∫τ² dt (N²·m²·s) over the move of a piecewise-linear table (exact: Simpson per piece)."""
    t, y = np.asarray(table["times"]), np.asarray(table["values"])
    keep = t <= T * (1 + 1e-6)
    t, y = t[keep], y[keep]
    h = np.diff(t)
    return float(np.sum(h * (y[:-1] ** 2 + y[:-1] * y[1:] + y[1:] ** 2) / 3.0))


def _peak(torques, T) -> float:
    """Largest |τ| (N·m) of a design over the move (samples of its inputs)."""
    t = np.linspace(0.0, T, 4001)
    return float(max(np.max(np.abs([_evaluate(f, x) for x in t])) for f in torques))


def _evaluate(f, t):
    if callable(f):
        return f(t)
    return float(np.interp(t, f["times"], f["values"]))


# ============================================================== the replays (a sweep)
def replay_all(problem, study, *, progress=True, log=print) -> list[dict]:
    """Every design on every plant of ``replay.errors``: one case per error, serially or on
    a local Dask cluster of ``replay.workers`` processes; rows in case order."""
    entries = [{"comparison": "equal_time", "method": m, "T": study["T"], "torque": tq}
               for m, tq in study["designs"].items()]
    entries += [{"comparison": "own_minimum_time", "method": m, "T": d["T"], "torque": d["torque"]}
                for m, d in study.get("own_time", {}).items()]
    payload = {"spec": problem.robot_spec, "parameter": problem.parameter, "nominal": problem.nominal_value,
               "entries": entries, "settle": problem.settle, "q0": study["q0"], "dt": problem.replay_dt}
    order = [(e["comparison"], e["method"]) for e in entries]
    cases = [(k + 1, {"error": e}) for k, e in enumerate(problem.errors)]
    batches = [[c] for c in cases]
    where = "this process" if problem.workers == 1 else f"a local Dask cluster of {problem.workers} workers"
    log(f"  replays: {len(entries)} designs on "
        f"{len(cases)} plants ({problem.parameter} x (1 + error), errors {problem.errors[0]:+g} ... "
        f"{problem.errors[-1]:+g}) on {where}")
    bar = progress_bar(len(cases), progress, problem.name)
    rows = {}

    def done(batch_rows):
        for r in batch_rows:
            rows[(r["case"], r["comparison"], r["method"])] = r
        bar.update(1)
        first = batch_rows[0]
        log(f"    error {first['error']:+.3f}: " + ", ".join(
            f"{r['method']}{'' if r['comparison'] == 'equal_time' else ' (own T)'} {r['residual_tip_m']:.3g} m"
            for r in batch_rows))

    try:
        if problem.workers == 1:
            for batch in batches:
                done(replay_batch(payload, batch))
        else:
            run_on_dask(payload, batches, problem.workers, None, lambda rs: done(_expand_failed(rs, entries)),
                         task=replay_batch)
    finally:
        bar.close()
    ordered = [rows[k] for k in sorted(rows, key=lambda k: (k[0], order.index(k[1:])))]
    return _with_ratios(ordered)


def _expand_failed(rows, entries):
    """A batch lost with its worker comes back as one row per case: one per design."""
    out = []
    for r in rows:
        if "method" in r:
            out.append(r)
        else:
            out += [{**{c: math.nan for c in COLUMNS}, **r, "comparison": e["comparison"], "method": e["method"],
                     "T_s": e["T"]} for e in entries]
    return out


_PLANTS: dict = {}


def replay_batch(payload: dict, batch: list) -> list[dict]:
    """Simulate every design on the plant of each (case, {"error": e}) of ``batch`` (the
    Dask task); the plant model (the parameter symbolic) is built once per process."""
    key = (payload["spec"], payload["parameter"])        # specs are frozen and hashable
    if key not in _PLANTS:
        spec = payload["spec"]
        _PLANTS.clear()
        _PLANTS[key] = Robot(spec.with_values({"parameters": [*spec.parameters, payload["parameter"]]}))
    plant = _PLANTS[key]
    from ..model.chain import parameter_value

    out = []
    for case, values in batch:
        e = float(values["error"])
        value = payload["nominal"] * (1.0 + e)
        p = np.array([value if name == payload["parameter"] else parameter_value(payload["spec"], name)
                      for name in plant.parameters])
        for entry in payload["entries"]:
            t0 = time.perf_counter()
            T = entry["T"]
            step = T / max(1, round(T / payload["dt"]))           # T on the output grid
            t_eval = step * np.arange(0, round((T + payload["settle"]) / step) + 1)
            row = {"case": case, "error": e, "value": value, "comparison": entry["comparison"],
                   "method": entry["method"], "T_s": T, "residual_tip_m": math.nan, "residual_deflection_rad": math.nan,
                   "energy_at_T_J": math.nan, "status": "ok", "message": ""}
            try:
                run = simulate(plant, float(t_eval[-1]), torque=entry["torque"], q0=payload["q0"], p=p, t_eval=t_eval,
                               **SIM)
                if not run.success:
                    row.update(status="failed", message=one_line(run.message))
                else:
                    res = residual_vibration(run, T)
                    row.update(residual_tip_m=res["residual_tip1_amplitude_m"],
                               residual_deflection_rad=res["residual_joint1_deflection_rad"],
                               energy_at_T_J=res["energy_at_T_J"])
            except KeyboardInterrupt:
                raise
            except Exception as exc:            # a failed replay is a result, not the end of the study
                row.update(status="failed", message=one_line(f"{type(exc).__name__}: {exc}"))
            row["wall_time_s"] = time.perf_counter() - t0
            out.append(row)
    return out


def _with_ratios(rows):
    """Each residual as a fraction of the rigid feedforward's on the same plant, in the same
    comparison (equal time, or each at its own minimum time)."""
    rigid = {(r["case"], r["comparison"]): r for r in rows if r["method"] == "rigid"}
    for r in rows:
        ref = rigid.get((r["case"], r["comparison"]))
        for col, src in (("tip_ratio_to_rigid", "residual_tip_m"), ("deflection_ratio_to_rigid",
                                                                    "residual_deflection_rad")):
            r[col] = r[src] / ref[src] if ref is not None and ref[src] > 0 else math.nan
    return rows


def _aggregate(problem, rows) -> dict:
    """Per method: the residuals at every error, and the worst ratio to the rigid
    feedforward's over |error| ≤ 20 % (and over the whole range)."""
    out = {}
    for comparison, method in dict.fromkeys((r["comparison"], r["method"]) for r in rows):
        mine = [r for r in rows if r["method"] == method and r["comparison"] == comparison]
        entry = {"T_s": mine[0]["T_s"], "errors": [r["error"] for r in mine],
                 "residual_tip_m": [r["residual_tip_m"] for r in mine],
                 "residual_deflection_rad": [r["residual_deflection_rad"] for r in mine]}
        for label, bound in (("within_20pct", 0.2 + 1e-9), ("all", math.inf)):
            ratios = [r["tip_ratio_to_rigid"] for r in mine if abs(r["error"]) <= bound]
            entry[f"worst_tip_ratio_to_rigid_{label}"] = float(np.nanmax(ratios)) if ratios and not \
                np.all(np.isnan(ratios)) else math.nan
        out[method if comparison == "equal_time" else f"{method} (own minimum time)"] = entry
    return out


def _write_rows(path, rows) -> Path:
    def cell(v):
        if isinstance(v, float):
            return f"{v:.10g}"
        text = str(v)
        return f'"{text}"' if ("," in text or '"' in text) else text

    lines = [",".join(COLUMNS)] + [",".join(cell(r.get(c, "")) for c in COLUMNS) for r in rows]
    return write_atomically(path, "\n".join(lines) + "\n")


def _write_designs(path, study, own: bool = False) -> Path:
    """Every design's torque (N·m) on a grid of 2000 steps over [0, T + settle] s (``own``: the
    designs at their own minimum time, over the longest of them)."""
    torques = {m: d["torque"] for m, d in study["own_time"].items()} if own else study["designs"]
    span = max(d["T"] for d in study["own_time"].values()) + study["span"] - study["T"] if own else study["span"]
    t = np.linspace(0.0, span, 2001)
    names = list(torques)
    cols = [[_evaluate(torques[m][0], x) for x in t] for m in names]
    lines = ["t_s," + ",".join(f"tau_{m}_Nm" for m in names)]
    lines += [",".join(f"{v:.10g}" for v in row) for row in zip(t, *cols)]
    return write_atomically(path, "\n".join(lines) + "\n")
