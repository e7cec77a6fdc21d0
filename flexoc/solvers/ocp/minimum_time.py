"""The shortest move: one NLP with a free final time where it works, bisection on the
horizon as the fallback. Units: s."""

from __future__ import annotations

from dataclasses import replace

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
                 effort=problem.effort * FREE_TIME_EFFORT)
    traj, stats = solve_ocp(pb, guess=guess)
    if log:
        log(f"    free final time from T = {T0:.4f} s: {stats.return_status}, T = {stats.horizon:.4f} s, "
            f"{stats.iterations} iterations, {stats.wall_time:.1f} s")
    return traj, stats


FREE_TIME_EFFORT = 1e-3
"""The effort weight of the free-time NLP, relative to the problem's: small enough that T is
what is minimised, large enough that the torques between the bounds are determined."""


def minimum_time(problem: OCP, t_min: float, t_max: float, *, method: str = "nlp", rel_tol: float = 5e-3,
                 guess: Trajectory | None = None, log=None) -> tuple[Trajectory, OCPStats, list]:
    """Shortest horizon in [t_min, t_max] s for which the (bounded) problem is feasible.

    ``method="nlp"``: solve the fixed-horizon problem at ``t_max`` (feasible, else nothing
    is), then one NLP with the final time free from that solution; if IPOPT does not
    converge or the answer is not verified, fall back to the bisection. ``"bisection"``:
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
    traj, stats = free_time(replace(problem, time_bounds=(t_min, t_max)), start, log=log)
    trials.append((stats.horizon, stats.verified, "free"))
    if stats.verified:
        return traj, stats, trials
    if log:
        log(f"    the free-time NLP did not give a verified answer ({stats.message}); bisection instead")
    traj, stats, more = bisection(problem, t_min, t_max, rel_tol=rel_tol, guess=start, log=log)
    return traj, stats, trials + more
