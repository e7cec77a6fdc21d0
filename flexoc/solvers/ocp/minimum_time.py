"""The shortest move: one NLP with a free final time where it works, bisection on the
horizon as the fallback. Units: s."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ...errors import ModelError, SolverError
from ...results.trajectory import Trajectory
from .problem import OCP, OCPStats
from .transcription import solve_ocp


def bisection(problem: OCP, t_min: float, t_max: float, *, rel_tol: float = 5e-3, guess: Trajectory | None = None,
              log=None) -> tuple[Trajectory, OCPStats, list]:
    """Shortest horizon for which the (bounded) problem is feasible, by bisection on T.

    Each trial solves the fixed-horizon problem (its cost — e.g. effort — picks the
    solution among the feasible ones); IPOPT's "infeasible" answers shrink the bracket from
    below, successes from above. More robust than a free final time in one NLP, whose
    bang-bang optimum IPOPT reaches only locally. Returns the solution at the smallest
    feasible T found (within ``rel_tol``), its stats, and the trials [(T, feasible, "bisection")].
    """

    if not 0 < t_min < t_max:
        raise ModelError(f"minimum_time: need 0 < t_min < t_max, got {t_min}, {t_max}")
    trials = []

    def attempt(T, g):
        pb = replace(problem, horizon=T, free_time=False, time_weight=0.0)
        traj, stats = solve_ocp(pb, guess=g)
        ok = stats.return_status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
        trials.append((T, ok, "bisection"))
        if log:
            log(f"    T = {T:.4f} s: {'feasible' if ok else stats.return_status}")
        return ok, traj, stats

    ok, best, best_stats = attempt(t_max, guess)
    if not ok:
        raise SolverError(f"minimum_time: the problem is infeasible even at T = {t_max:g} s "
                          f"({best_stats.return_status}); raise time_bounds[1] or loosen the bounds")
    lo, hi = t_min, t_max
    while (hi - lo) > rel_tol * hi:
        mid = 0.5 * (lo + hi)
        ok, traj, stats = attempt(mid, best)
        if ok:
            hi, best, best_stats = mid, traj, stats
        else:
            lo = mid
    return best, best_stats, trials


def free_time(problem: OCP, guess: Trajectory, *, log=None) -> tuple[Trajectory, OCPStats]:
    """One NLP with the final time free: minimise T (plus the problem's effort weight, which
    picks the torques among the fastest ones) within ``time_bounds``, from ``guess`` (a
    solution of the fixed-horizon problem: its horizon is where T starts)."""
    T0 = float(guess.t[-1])
    lo, hi = problem.time_bounds
    pb = replace(problem, horizon=min(max(T0, lo), hi), free_time=True, time_weight=1.0,
                 effort=problem.effort * FREE_TIME_EFFORT,
                 solver_options={"mu_init": FREE_TIME_MU_INIT, **problem.solver_options})
    traj, stats = solve_ocp(pb, guess=guess)
    if log:
        log(f"    free final time from T = {T0:.4f} s: {stats.return_status}, T = {stats.horizon:.4f} s, "
            f"{stats.iterations} iterations, {stats.wall_time:.1f} s")
    return traj, stats


FREE_TIME_MU_INIT = 1e-3
"""IPOPT's initial barrier parameter for the free-time NLP: it starts from a solution of the
fixed-horizon problem, close to the optimum, which the default (0.1) would push away
(measured on problems/ocp_time_optimal.yaml: 28 iterations against 76)."""

RIGID_MARGIN = 1.1
"""The free-time NLP starts from the fixed-horizon solution at this multiple of the
rigid-body estimate: a flexible robot needs a little longer than a rigid one (5 % on
problems/ocp_time_optimal.yaml), and a start just above the optimum is both feasible and
close to it."""


def rigid_estimate(problem: OCP, solution: Trajectory) -> float:
    """The shortest move of a rigid body doing what ``solution`` (a minimum-effort
    rest-to-rest motion of horizon T) does, under the problem's torque bounds: scaling time
    by s scales the torques of a rigid body by 1/s², and the bang-bang move needs 2/3 of the
    minimum-effort move's peak torque (6 θ J/T² against 4 θ J/T²), so T* = T √(2/3 · peak /
    bound) — the worst joint decides. Without torque bounds, T."""
    from .limits import resolve

    lims = resolve(problem)
    if lims.torque is None:
        return float(solution.t[-1])
    bound = np.minimum(np.abs(lims.torque[0]), np.abs(lims.torque[1]))
    peak = np.max(np.abs(solution.tau), axis=0)
    ratio = np.where(np.isfinite(bound) & (bound > 0), peak / bound, 0.0)
    return float(solution.t[-1] * np.sqrt(2.0 / 3.0 * np.max(ratio))) if np.max(ratio) > 0 else float(solution.t[-1])


def time_scaled(traj: Trajectory, T: float) -> Trajectory:
    """``traj`` played at another speed so that it ends at ``T``: q(t·T₀/T), velocities ×T₀/T,
    accelerations and torques ×(T₀/T)² — exact for a rigid body without gravity, a guess
    for anything else."""
    s = float(traj.t[-1]) / T
    return Trajectory(traj.t / s, traj.q, traj.v * s, traj.a * s**2, traj.tau * s**2, traj.coordinates,
                      robot=traj.robot, meta={"guess_from": f"time-scaled to {T:.4g} s"})


FREE_TIME_EFFORT = 1e-3
"""The effort weight of the free-time NLP, relative to the problem's: small enough that T is
what is minimised, large enough that the torques between the bounds are determined."""


def minimum_time(problem: OCP, t_min: float, t_max: float, *, method: str = "nlp", rel_tol: float = 5e-3,
                 guess: Trajectory | None = None, log=None) -> tuple[Trajectory, OCPStats, list]:
    """Shortest horizon in [t_min, t_max] s for which the (bounded) problem is feasible.

    ``method="nlp"``: solve the fixed-horizon problem at ``t_max`` (feasible, else nothing
    is) and at 1.1 × the rigid-body estimate of the shortest move (:func:`rigid_estimate`,
    from the first solution's peak torques), then one NLP with the final time free from that
    solution; if IPOPT does not converge, the answer is not verified, or no limit is active
    in it (a local optimum: the shortest move presses on a limit), fall back to the
    bisection. ``"bisection"``:
    bisection on T (:func:`bisection`). Returns the solution, its stats and the trials
    [(T, feasible, how)].
    """
    if method not in ("nlp", "bisection"):
        raise ModelError(f"minimum_time: `method` must be 'nlp' or 'bisection', got {method!r}")
    if not 0 < t_min < t_max:
        raise ModelError(f"minimum_time: need 0 < t_min < t_max, got {t_min}, {t_max}")
    if method == "bisection":
        return bisection(problem, t_min, t_max, rel_tol=rel_tol, guess=guess, log=log)
    start, stats0 = solve_ocp(replace(problem, horizon=t_max, free_time=False, time_weight=0.0), guess=guess)
    trials = [(t_max, stats0.success, "fixed")]
    if not stats0.success:
        raise SolverError(f"minimum_time: the problem is infeasible even at T = {t_max:g} s "
                          f"({stats0.return_status}); raise time_bounds[1] or loosen the limits")
    T0 = min(max(RIGID_MARGIN * rigid_estimate(problem, start), t_min), t_max)
    if log:
        log(f"    T = {t_max:.4f} s: feasible; the rigid-body estimate of the shortest move, ×{RIGID_MARGIN}, "
            f"is {T0:.4f} s")
    if T0 < t_max:
        near, stats1 = solve_ocp(replace(problem, horizon=T0, free_time=False, time_weight=0.0),
                                 guess=time_scaled(start, T0))
        trials.append((T0, stats1.success, "fixed"))
        if log:
            log(f"    T = {T0:.4f} s: {'feasible' if stats1.success else stats1.return_status}")
        if stats1.success:
            start = near
    traj, stats = free_time(replace(problem, time_bounds=(t_min, t_max)), start, log=log)
    trials.append((stats.horizon, stats.verified, "free"))
    pressed = [u.name for u in stats.limits if u.active]
    if stats.verified and pressed:
        return traj, stats, trials
    if log:
        why = (f"not a verified answer ({stats.message})" if not stats.verified else
               f"T = {stats.horizon:.4f} s with no limit active — a local optimum: the shortest move presses on "
               "a limit")
        log(f"    the free-time NLP gave {why}; bisection instead")
    traj, stats, more = bisection(problem, t_min, t_max, rel_tol=rel_tol, guess=start, log=log)
    return traj, stats, trials + more
