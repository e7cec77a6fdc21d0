"""Running an integrator back-end over an output grid: one call where it can, restarts
where they pay.

:func:`integrate` takes a :class:`~flexoc.solvers.integrators.DynamicSystem`, a back-end
(a name or class of :data:`~flexoc.solvers.integrators.INTEGRATORS`), initial states and
the output grid, and returns an :class:`IntegrationResult`. It integrates in one back-end
call over the whole grid — each restart of a BDF method begins again at order 1 with a
small step — except

* with ``progress``: a short first run times the problem; if the rest is projected to take
  more than :data:`PROGRESS_MIN_WALL` it runs in :data:`PROGRESS_CHUNKS` pieces that drive a
  progress bar on stderr, else in one call without a bar;
* after a failure: the failed run is repeated in :data:`DATING_CHUNKS` pieces from its
  start, which dates the failure to within one piece and keeps the trajectory up to it.

Back-ends are built once per relative grid and kept in a ``cache`` dict the caller owns
(pieces of equal length share one), so repeated calls build nothing.

:func:`integrate_dae` is the same for a DAE given as a CasADi dict (the inverse dynamics
uses it); :func:`time_grid` makes the output grid of a time span.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from .._common import wall_time_expired, wall_time_limited
from ..errors import ModelError
from .integrators import STAT_KEYS, DynamicSystem, IntegrationFailure, StiffProblem, integrator_class

#: with ``progress``, the rest of a run that is projected to take longer than this (s of
#: wall time) is split into PROGRESS_CHUNKS restarts that move the bar; shorter runs go in one call
PROGRESS_MIN_WALL = 1.0
PROGRESS_CHUNKS = 20
#: a failed run is repeated in this many pieces to date the failure
DATING_CHUNKS = 20
#: pieces of a run under a wall-time limit (flexoc._common.wall_time_limit): a failure after
#: the limit cannot be repeated in pieces to date it, so the pieces date it as it happens
LIMITED_CHUNKS = 4


def time_grid(t_final: float, t_eval=None, dt_out: float = 0.01) -> np.ndarray:
    """Output times (s): ``t_eval`` checked (finite, strictly increasing, from 0), else
    0, dt_out, ..., t_final (``t_final`` must be a multiple of ``dt_out``)."""
    if t_eval is not None:
        g = np.asarray(t_eval, dtype=float).ravel()
        if g.size < 2 or np.any(np.diff(g) <= 0) or not np.all(np.isfinite(g)):
            raise ModelError("`t_eval` must be a finite, strictly increasing array of at least 2 times")
        if abs(g[0]) > 0:
            raise ModelError(f"`t_eval` must start at 0 (the initial time), got {g[0]:g}")
        return g
    n = max(1, int(round(t_final / dt_out)))
    if abs(n * dt_out - t_final) > 1e-9 * t_final:
        raise ModelError(f"`t_final` = {t_final:g} s is not a multiple of `dt_out` = {dt_out:g} s; "
                         "choose them so, or pass `t_eval`")
    return np.linspace(0.0, t_final, n + 1)


@dataclass
class IntegrationResult:
    """What :func:`integrate` returns: the times reached and the states there.

    ``t`` (K,) s and ``x`` (nx, K) stop at the last output time reached; ``success``,
    ``status`` (0, or -1 on failure) and ``message`` (None, or where it failed and what to
    try) as scipy's ``solve_ivp``; ``stats`` sums the back-end counts of every run and adds
    ``wall_time`` (s, building back-ends included), ``build_time`` (s spent building
    back-ends, 0 when all were reused), ``integrator`` (its name) and ``runs`` (back-end calls)."""

    t: np.ndarray
    x: np.ndarray
    stats: dict = field(default_factory=dict)
    success: bool = True
    status: int = 0
    message: str | None = None


class _Progress:
    """A minimal text progress bar on stderr (tqdm when installed)."""

    def __init__(self, total, enabled, desc):
        self.bar = None
        self.enabled = enabled
        if enabled:
            try:
                from tqdm.auto import tqdm

                self.bar = tqdm(total=total, desc=desc, unit="s sim", leave=False,
                                bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} s [{elapsed}<{remaining}]")
            except ImportError:
                self.total, self.done = total, 0.0

    def update(self, dt):
        if not self.enabled:
            return
        if self.bar is not None:
            self.bar.update(dt)
        else:
            self.done += dt
            frac = min(1.0, self.done / self.total) if self.total else 1.0
            sys.stderr.write(f"\r[{'#' * int(30 * frac):<30s}] {100 * frac:5.1f}%")
            sys.stderr.flush()

    def close(self):
        if self.bar is not None:
            self.bar.close()
        elif self.enabled:
            sys.stderr.write("\n")


class _Runner:
    """Back-end runs over pieces [b0, b1] of the grid (indices), with their bookkeeping."""

    def __init__(self, system, cls, grid, p, tolerances, cache):
        self.system, self.cls, self.grid, self.p = system, cls, grid, np.asarray(p, dtype=float).ravel()
        self.tolerances, self.cache = tolerances, {} if cache is None else cache
        self.stats = dict.fromkeys(STAT_KEYS, 0)
        self.stats.update(runs=0, build_time=0.0)

    def backend(self, b0, b1):
        rel = np.round(self.grid[b0:b1 + 1] - self.grid[b0], 12)
        key = (self.cls, rel.tobytes(), tuple(sorted(self.tolerances.items())))
        if key not in self.cache:
            t0 = time.perf_counter()
            self.cache[key] = self.cls(self.system, rel, **self.tolerances)
            self.stats["build_time"] += time.perf_counter() - t0
        return self.cache[key]

    def run(self, b0, b1, xk):
        """States at grid[b0+1 .. b1] from xk at grid[b0]; raises IntegrationFailure."""
        backend = self.backend(b0, b1)
        z0 = self.system.consistent_z(xk, self.grid[b0], self.p) if self.cls.form == "dae" else None
        X, st = backend.run(xk, z0, np.r_[self.p, self.grid[b0]])
        for k in STAT_KEYS:
            self.stats[k] += st[k]
        self.stats["runs"] += 1
        return X


def _pieces(b0, b1, n):
    """Split the index range [b0, b1] into at most n pieces of near-equal length."""
    cuts = np.unique(np.linspace(b0, b1, min(n, b1 - b0) + 1).round().astype(int))
    return list(zip(cuts[:-1], cuts[1:]))


def _advice(name, rtol, atol):
    other = "cvodes" if name == "idas" else "idas"
    return (f"Try: tighter or looser rtol/atol (now {rtol:g}/{atol:g}), a max_step, fewer high-frequency "
            f"modes (axial and torsion modes of metal links are kHz), or integrator='{other}'.")


def integrate(system: DynamicSystem, integrator, x0, grid, p, *, rtol: float, atol: float,
              max_step: float | None = None, max_num_steps: int = 1_000_000, progress: bool = False,
              desc: str = "simulate", cache: dict | None = None) -> IntegrationResult:
    """Integrate ``system`` from the states ``x0`` at ``grid[0]`` over ``grid`` (s).

    Parameters
    ----------
    system : the equations (see :class:`~flexoc.solvers.integrators.DynamicSystem`).
    integrator : a name of :data:`~flexoc.solvers.integrators.INTEGRATORS` or a back-end class.
    x0 : initial states (nx). grid : output times (s), strictly increasing.
    p : the system's parameters without the trailing t0 (the driver appends it).
    rtol, atol, max_step, max_num_steps : the back-end's tolerances (see ``Integrator``).
    progress : a progress bar on stderr for runs longer than :data:`PROGRESS_MIN_WALL`.
    cache : a dict the caller keeps to reuse back-ends between calls (same system only).

    Returns
    -------
    IntegrationResult; on failure the states up to the last output time reached.
    """
    cls = integrator_class(integrator)
    grid = np.asarray(grid, dtype=float)
    tol = {"rtol": rtol, "atol": atol, "max_step": max_step, "max_num_steps": int(max_num_steps)}
    runner = _Runner(system, cls, grid, p, tol, cache)
    xs, last = [np.asarray(x0, dtype=float).ravel()], len(grid) - 1
    wall = time.perf_counter()
    bar = _Progress(grid[-1] - grid[0], progress, desc=desc)
    failure, done = None, 0
    try:
        plan = _pieces(0, last, LIMITED_CHUNKS) if wall_time_limited() and last > LIMITED_CHUNKS else [(0, last)]
        timing = progress and last > 2 * PROGRESS_CHUNKS
        if timing:                              # a short timed first piece decides the rest
            first = max(1, last // (2 * PROGRESS_CHUNKS))
            plan = [(0, first), (first, last)]
        while plan:
            b0, b1 = plan.pop(0)
            try:
                t_run = time.perf_counter()
                X = runner.run(b0, b1, xs[-1])
            except StiffProblem:
                raise                           # not a failure to date: the caller changes back-end
            except IntegrationFailure as exc:
                if b1 - b0 > 1 and not failure and not wall_time_expired():    # repeat in pieces: date it,
                    # keep what was reached (not when the case's wall time is up: that is the failure)
                    failure = str(exc)
                    plan = _pieces(b0, b1, DATING_CHUNKS) + plan
                    continue
                failure = failure or str(exc)
                at = (grid[b0], grid[b1])
                break
            xs.extend(X.T)
            bar.update(grid[b1] - grid[b0])
            done = b1
            if timing:
                timing = False
                rate = (time.perf_counter() - t_run) / (grid[b1] - grid[b0])
                if plan and rate * (grid[last] - grid[b1]) > PROGRESS_MIN_WALL:
                    plan = _pieces(b1, last, PROGRESS_CHUNKS)
        else:
            failure = None                      # a failure the pieces got through is none
    except (KeyboardInterrupt, StiffProblem):
        bar.close()
        raise
    bar.close()
    stats = dict(runner.stats, wall_time=time.perf_counter() - wall, integrator=cls.name)
    t = grid[:done + 1]
    X = np.array(xs[:done + 1]).T.reshape(system.nx, done + 1)
    if failure is None:
        return IntegrationResult(t, X, stats)
    message = (f"{cls.name.upper()} failed between t = {at[0]:.6g} s and t = {at[1]:.6g} s: {failure}. "
               + _advice(cls.name, rtol, atol))
    return IntegrationResult(t, X, stats, success=False, status=-1, message=message)


def integrate_dae(dae: Mapping, x0, consistent_z: Callable, grid, p, *, integrator="idas", rtol=1e-8,
                  atol=1e-10, max_step=None, progress=False, desc="simulate", skip=False,
                  max_num_steps=1_000_000, cache: dict | None = None):
    """Integrate a DAE given as a CasADi dict ``{"t", "x", "z", "p", "ode", "alg"}`` (an
    ODE without ``z``/``alg``), parameters ``[p, t0]`` with time measured from ``t0``,
    from ``x0`` over ``grid``; ``consistent_z(x, t)`` gives the algebraic values at a
    state (restarts begin from them). ``skip``: nothing to integrate (x stays x0).

    Returns (t, X, stats, success, status, message), X of shape (nx, K); on failure the
    arrays stop at the last output time reached and the message says where and what to try.
    """
    grid = np.asarray(grid, dtype=float)
    nx = int(dae["x"].numel())
    if skip:
        X = np.tile(np.asarray(x0, dtype=float).reshape(nx, 1), (1, len(grid)))
        stats = dict.fromkeys(STAT_KEYS, 0) | {"runs": 0, "wall_time": 0.0,
                                                "integrator": integrator_class(integrator).name}
        return grid, X, stats, True, 0, None
    sym = type(dae["x"])
    z = dae.get("z", sym(0, 1))
    has_z = z.numel() > 0
    system = DynamicSystem(t=dae["t"], x=dae["x"], z=z, p=dae["p"], ode=dae["ode"], alg=dae.get("alg", sym(0, 1)),
                           explicit=None if has_z else dae["ode"],
                           consistent_z=lambda x, t, _p: consistent_z(x, t) if has_z else np.zeros(0))
    res = integrate(system, integrator, x0, grid, p, rtol=rtol, atol=atol, max_step=max_step,
                    max_num_steps=max_num_steps, progress=progress, desc=desc, cache=cache)
    return res.t, res.x, res.stats, res.success, res.status, res.message


__all__ = ["DATING_CHUNKS", "PROGRESS_CHUNKS", "PROGRESS_MIN_WALL", "IntegrationResult", "integrate",
           "integrate_dae", "time_grid"]
