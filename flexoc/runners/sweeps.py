"""Parameter sweeps: every case of a problem's ``sweep`` section, serially or on Dask.

A sweep varies robot or problem values of one simulation problem (see
:mod:`flexoc.config.sweep`), simulates every case, reduces each trajectory to metrics
(:mod:`flexoc.results.metrics`) and writes one tidy table, one row per case::

    case, <path>..., <metric>..., status, message, wall_time_s

``status`` is ``ok``, ``failed`` (the integrator or the model failed; ``message`` says
why, metrics are NaN) or ``invalid`` (the values give an invalid robot or problem).

Execution. ``workers=1`` runs in this process; otherwise the cases go in batches to a
Dask cluster: a ``dask.distributed.LocalCluster`` of ``workers`` processes (default one
per core), or the scheduler at ``scheduler`` (its workers need flexoc installed and, for
``trajectories``, the output folder on a shared file system). Each process builds the
model once per structure and reuses it: swept values that can be symbolic parameters
(stiffness, damping, rotor inertia, joint and tip masses, gravity) only change the
parameter vector p of one (compiled) graph; other values (mode counts, lengths, joint
types, problem values) build one model per distinct combination.

Files (in ``out_dir``): ``sweep.csv`` (and ``sweep.parquet`` when pyarrow is installed),
rewritten atomically after every batch, so a killed sweep leaves a valid table of the
finished cases; ``sweep.json`` with the definition, its hash, the seed and package
versions; ``trajectories/case_<n>.npz`` if asked; figures ``sweep_<metric>.png``. Run
again with the same definition and the finished cases are skipped (``resume``).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import platform
import signal
import sys
import time
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from .._common import (
    Interrupted,
    WallTimeExceeded,
    check_interrupt,
    interrupt_requested,
    interruptible,
    wall_time_limit,
    write_atomically,
)
from ..config._messages import show
from ..config._yaml import read_yaml
from ..config.problem import Problem, load_problem
from ..config.sweep import SweepIn
from ..errors import ConfigError, SolverError
from ..results.sanity import result_problem
from .checks import built_robot, check_simulate
from .outputs import check_out_dir
from .sweep_table import STATUSES, as_table, read_table, resume_rows, write_table

ROBOT_ROOTS = ("joints", "links", "gravity", "geometry", "foreshortening")
TABLE, PARQUET, SIDECAR = "sweep.csv", "sweep.parquet", "sweep.json"
#: how long to wait for an existing Dask scheduler (--scheduler) to answer
SCHEDULER_TIMEOUT = "20s"


# ============================================================== plan
@dataclass(frozen=True)
class SweepPlan:
    """A validated sweep: the base problem, every case's values and the metrics.

    ``cases[k]`` holds the values of case ``k + 1`` by path; ``parametric`` are the robot
    paths that vary only the parameter vector p; ``seed`` the seed of random/LHS samples.
    """

    problem: Problem
    spec: SweepIn
    source: Any
    overrides: dict
    cases: tuple
    paths: tuple
    parametric: tuple
    metrics: tuple            # (name, unit) per metric
    metric_entries: tuple
    seed: int | None
    auto_seed: bool
    fingerprint: str = ""
    definition: dict = field(default_factory=dict)

    @property
    def name(self) -> str:
        return self.problem.name

    def reseeded(self, seed: int) -> SweepPlan:
        """The same plan with random/LHS samples drawn from ``seed``."""
        return replace(self, seed=seed, auto_seed=False, cases=tuple(self.spec.expand(seed)),
                       definition={**self.definition, "seed": seed})


def load_sweep(source, *, sweep: Mapping | None = None, overrides: Mapping | None = None,
               seed: int | None = None, allow_outside: bool = False) -> SweepPlan:
    """Read a simulation problem with a ``sweep`` section (or add ``sweep`` to it) and
    check it before anything runs: every case of a grid or list whole (unknown paths,
    wrong types, values the robot or problem refuses), the metrics against the robot and
    the horizon, overrides that clash with swept values; errors are :class:`ConfigError`
    naming the file, the sweep key or case and the value. ``seed`` draws random/LHS
    samples when the section gives none (default: a fresh seed, recorded). More cases than
    the problem's ``limits.max_cases`` are refused before they are listed; the base problem
    gets the checks of ``flexoc check`` (:mod:`flexoc.runners.checks`); ``allow_outside``
    as for :func:`~flexoc.config.problem.load_problem`."""
    over = dict(overrides or {})
    if sweep is not None:
        over["sweep"] = sweep.model_dump() if isinstance(sweep, SweepIn) else dict(sweep)
    problem = load_problem(source, overrides=over, allow_outside=allow_outside)
    file = problem.source
    if not isinstance(problem, Problem):
        raise ConfigError(f"{file}: sweeps run simulation problems (kind: simulate); this is kind {problem.kind}")
    if problem.sweep is None:
        raise ConfigError(f"{file}: no `sweep` section; add one (see flexoc.config.sweep) or pass sweep=...")
    spec: SweepIn = problem.sweep
    count, most = spec.count(), problem.limits.max_cases
    if count > most:
        raise ConfigError(f"invalid sweep in {file}: sweep: {count:,} cases, more than limits.max_cases = {most:,}; "
                          "use fewer values (or samples), or raise the limit (limits: {max_cases: ...} in the file, "
                          "or --set limits.max_cases=...)")
    check_simulate(problem)
    auto = spec.method in ("random", "lhs") and spec.seed is None and seed is None
    if spec.method in ("random", "lhs"):
        seed = spec.seed if spec.seed is not None else seed
        if seed is None:
            seed = int(np.random.SeedSequence().entropy % 2**32)
    else:
        seed = None
    cases = spec.expand(seed)
    paths = spec.paths()
    base = problem.cases[0].robot_spec
    where = f"invalid sweep in {file}"
    for path in paths:
        if path == "parameters" or path.split(".")[0] in ("sweep", "cases", "kind", "robot", "name"):
            raise ConfigError(f"{where}: sweep path {show(path)} cannot vary; sweep robot values (joints.<i>.<key>, "
                              "links.<i>.<key>, gravity) or problem values (t_final, solver.rtol, torque.1.to, ...)")
    parametric = _parameter_paths(base, [p for p in paths if _is_robot_path(p)])
    swept = [k for k in (overrides or {}) if k in paths]
    if swept:
        raise ConfigError(f"{where}: the override(s) {', '.join(swept)} (--set) set value(s) the sweep varies; "
                          "remove the override or the path from sweep.values")
    _check_cases(spec, cases, base, source, over, where, allow_outside)
    from ..results.metrics import default_metrics, make_metric

    robot = built_robot(base)
    entries = list(spec.metrics) or default_metrics(robot)
    metrics = [make_metric(e, robot, where=f"{where}: sweep.metrics.{k}", base_dir=problem.base_dir,
                           t_final=problem.t_final) for k, e in enumerate(entries, start=1)]
    names = [m.name for m in metrics]
    clash = sorted({n for n in names if names.count(n) > 1} | (set(names) & {*paths, "case", "status", "message"}))
    if clash:
        raise ConfigError(f"{where}: sweep.metrics: column name(s) {', '.join(clash)} repeat; give each a `name`")
    definition = {"problem": file, "sweep": spec.model_dump(mode="json"), "overrides": _jsonable(overrides or {}),
                  "seed": seed}
    plan = SweepPlan(problem, spec, source if isinstance(source, Mapping) else os.path.abspath(source), over,
                     tuple(cases), tuple(paths), tuple(parametric), tuple((m.name, m.unit) for m in metrics),
                     tuple(_jsonable(entries)), seed, auto, definition=definition)
    return replace(plan, fingerprint=_fingerprint(plan))


def _check_cases(spec, cases, base, source, over, where, allow_outside):
    """Every case of a grid or list, whole, on the base problem (so a list case may, e.g.,
    make a joint rigid and drop its stiffness at once); for samples, the ends of bounded
    distributions (an unbounded one's samples are checked case by case when run)."""
    if spec.method in ("random", "lhs"):
        for path, axis in spec.values.items():
            for value in ([] if axis.form == "normal" else getattr(axis, axis.form)):
                _check_case({path: value}, base, source, over, {}, f"{where}: sweep.values.{path} = {show(value)}",
                            allow_outside)
        return
    problems = {}
    for k, case in enumerate(cases, start=1):
        label = (f"sweep.cases.{k}" if spec.method == "list" else
                 f"case {k} of the grid (" + ", ".join(f"{p} = {show(v)}" for p, v in case.items()) + ")")
        _check_case(case, base, source, over, problems, f"{where}: {label}", allow_outside)


def _check_case(values, base, source, over, problems, label, allow_outside):
    robot_vals = {p: v for p, v in values.items() if _is_robot_path(p)}
    prob_vals = {p: v for p, v in values.items() if not _is_robot_path(p)}
    try:
        spec = base
        if prob_vals:
            key = json.dumps(prob_vals, sort_keys=True, default=str)
            if key not in problems:
                problems[key] = load_problem(source, overrides={**over, **prob_vals}, allow_outside=allow_outside)
            spec = problems[key].cases[0].robot_spec
        if robot_vals:
            spec.with_values(robot_vals)
    except ConfigError as exc:
        raise ConfigError(f"{label} is not valid:\n{exc}") from None


def _parameter_paths(spec, paths) -> list:
    """The paths that ``spec`` accepts as symbolic parameters besides its own (stiffness of a
    flexible joint: yes; of a rigid one, a length, a mode count: no, those are structural)."""
    accepted = []
    for path in paths:
        if path in spec.parameters:
            continue
        try:
            spec.with_values({"parameters": [*spec.parameters, *accepted, path]})
            accepted.append(path)
        except ConfigError:
            pass
    return accepted


def _counts(rows) -> dict:
    return {s: sum(1 for r in rows.values() if r.get("status") == s) for s in STATUSES}


def _is_robot_path(path: str) -> bool:
    return path.split(".")[0] in ROBOT_ROOTS


def _fingerprint(plan: SweepPlan) -> str:
    """Hash of what decides the results: the problem and robot files' text, the overrides
    and the sweep definition (without the seed of an auto-seeded sweep)."""
    h = hashlib.sha256()
    data = dict(plan.source) if isinstance(plan.source, Mapping) else read_yaml(Path(plan.source), kind="problem")
    data.pop("sweep", None)                       # the sweep counts through its definition below
    h.update(json.dumps(_jsonable(data), sort_keys=True, default=str).encode())
    robot_file = plan.problem.cases[0].robot_spec.source
    if robot_file and os.path.exists(robot_file):
        h.update(Path(robot_file).read_bytes())
    d = dict(plan.definition)
    if plan.auto_seed:
        d.pop("seed", None)
    # how the cases are batched and drawn does not change their numbers
    d["sweep"] = {k: v for k, v in d["sweep"].items() if k not in ("batch", "plots")}
    over = {k: v for k, v in plan.overrides.items() if k != "sweep" and not k.startswith("sweep.")}
    h.update(json.dumps({**d, "problem": None, "overrides": _jsonable(over)}, sort_keys=True, default=str).encode())
    return h.hexdigest()[:16]


def _jsonable(x):
    if isinstance(x, Mapping):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    return x


# ============================================================== one case (in a worker)
class _Worker:
    """What one process keeps between cases: the problem, and one model per structure."""

    def __init__(self, payload):
        self.payload = payload
        # the plan was checked where it was made (paths included): workers, possibly on other
        # machines with another working directory, read the same files
        self.problem = load_problem(payload["source"], overrides=payload["overrides"], allow_outside=True)
        self.parametric = set(payload["parametric"])
        self._problems = {"{}": self.problem}
        self._models = {}

    def _problem_for(self, values):
        key = json.dumps(values, sort_keys=True, default=str)
        if key not in self._problems:
            self._problems[key] = load_problem(self.payload["source"], overrides={**self.payload["overrides"],
                                                                                  **values}, allow_outside=True)
        return self._problems[key]

    def _model_for(self, problem, structural):
        """(robot, metrics) of one structure: parametric paths become symbolic parameters."""
        from ..model.robot import Robot
        from ..results.metrics import make_metric

        key = (id(problem), json.dumps(structural, sort_keys=True, default=str))
        if key not in self._models:
            base = problem.cases[0].robot_spec
            shaped = base.with_values(structural) if structural else base
            # the parameters this structure still has (a joint made rigid has no k)
            extra = _parameter_paths(shaped, [p for p in sorted(self.parametric) if p not in structural])
            robot = Robot(shaped.with_values({"parameters": [*shaped.parameters, *extra]}))
            metrics = [make_metric(e, robot, base_dir=problem.base_dir, t_final=problem.t_final)
                       for e in self.payload["metrics"]]
            self._models[key] = (robot, metrics)
        return self._models[key]

    def run(self, case_id: int, values: dict) -> dict:
        from ..model.chain import parameter_value
        from .simulate import simulate_case

        t0 = time.perf_counter()
        names = self.payload["metric_names"]
        row = {"case": case_id, **values, **{n: math.nan for n in names}, "status": "ok", "message": ""}
        robot_vals = {k: v for k, v in values.items() if _is_robot_path(k)}
        prob_vals = {k: v for k, v in values.items() if not _is_robot_path(k)}
        try:
            problem = self._problem_for(prob_vals)
            case = problem.cases[0]
            spec = case.robot_spec.with_values(robot_vals) if robot_vals else case.robot_spec
        except ConfigError as exc:
            row.update(status="invalid", message=one_line(exc))
            return _timed(row, t0)
        try:
            structural = {k: v for k, v in robot_vals.items() if not (k in self.parametric and _numeric(v))}
            robot, metrics = self._model_for(problem, structural)
            p = np.array([parameter_value(spec, n) for n in robot.parameters])
            limit_s = problem.limits.max_wall_time
            with wall_time_limit(limit_s) as limit:
                traj = simulate_case(problem, case, robot=robot, p=p)
            check_interrupt()                  # Ctrl-C inside SUNDIALS comes back as a failed step
            seen = (f"stopped after the per-case wall-time limit of {limit_s:g} s (limits.max_wall_time) at t = "
                    f"{traj.t[-1]:.6g} s" if limit.expired else
                    None if not traj.success else result_problem(traj, problem.limits))
            if seen:
                traj.success, traj.status, traj.message = False, -2, seen
            if not traj.success:
                row.update(status="failed", message=one_line(traj.message))
            else:
                for m in metrics:
                    row[m.name] = m(traj)
            if self.payload.get("traj_dir"):
                suffix = "" if traj.success else ".incomplete"
                traj.to_npz(Path(self.payload["traj_dir"]) / f"case_{case_id:06d}{suffix}.npz")
        except KeyboardInterrupt:
            raise
        except WallTimeExceeded:
            check_interrupt()
            row.update(status="failed", message=f"stopped after the per-case wall-time limit of "
                                                f"{problem.limits.max_wall_time:g} s (limits.max_wall_time)")
        except Exception as exc:            # a failing case is a result, not the end of the sweep
            if "KeyboardInterrupt" in str(exc) or interrupt_requested():   # Ctrl-C inside CasADi: an error
                raise KeyboardInterrupt from None
            row.update(status="failed", message=one_line(f"{type(exc).__name__}: {exc}"))
        return _timed(row, t0)


def _numeric(value) -> bool:
    """A number, or a vector of numbers (gravity): a value a parameter can take."""
    if isinstance(value, (list, tuple)):
        return bool(value) and all(_numeric(v) for v in value)
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)


def _timed(row, t0):
    row["wall_time_s"] = time.perf_counter() - t0
    return row


def one_line(text) -> str:
    return " | ".join(ln.strip() for ln in str(text).strip().splitlines() if ln.strip())[:1000]


_WORKERS: dict[str, _Worker] = {}


def _run_batch(payload: dict, batch: list) -> list:
    """Run a batch of (case id, values) in this process (the Dask task)."""
    key = json.dumps(payload, sort_keys=True, default=str)
    if key not in _WORKERS:
        _WORKERS[key] = _Worker(payload)
    worker = _WORKERS[key]
    return [worker.run(cid, values) for cid, values in batch]


# ============================================================== the table
def _columns(plan: SweepPlan) -> list[str]:
    return ["case", *plan.paths, *(n for n, _ in plan.metrics), "status", "message", "wall_time_s"]


def _versions() -> dict:
    from importlib import metadata

    out = {"python": sys.version.split()[0], "platform": platform.platform()}
    for pkg in ("flexoc", "casadi", "numpy", "scipy", "dask", "distributed", "pyarrow", "pandas"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            pass
    return out


# ============================================================== running
@dataclass
class SweepResult:
    """Outcome of :func:`run_sweep` (cf. scipy's ``OdeResult``).

    ``table`` is a DataFrame (pandas installed) or a dict of arrays, one row per case;
    ``counts`` the number of cases per status; ``ran`` how many ran now (the others came
    from a previous run of the same sweep); ``files`` what was written.
    """

    plan: SweepPlan
    table: Any
    counts: dict
    ran: int
    out_dir: Path | None
    files: list = field(default_factory=list)
    wall_time: float = 0.0

    @property
    def success(self) -> bool:
        return self.counts.get("ok", 0) == len(self.plan.cases)


def default_workers() -> int:
    """One worker per core available to this process."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def run_sweep(plan: SweepPlan, out_dir=None, *, workers: int | None = None, scheduler: str | None = None,
              resume: bool = True, retry_failed: bool = False, progress: bool = True, log=print) -> SweepResult:
    """Run every case of ``plan`` not already in ``out_dir``'s table; see the module docstring.

    ``out_dir`` None keeps everything in memory (no files, nothing to resume).
    """
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ConfigError(f"workers: found {show(workers)}; expected a whole number >= 1")
    if scheduler is not None and workers is not None:
        raise ConfigError("give either workers (a local cluster of that many processes) or scheduler (an "
                          "existing Dask cluster), not both")
    out = Path(out_dir) if out_dir is not None else None
    if out is not None:
        check_out_dir(out, kind="sweep", what="out_dir (--out)")
    with interruptible():
        return _run(plan, out, workers=workers, scheduler=scheduler, resume=resume, retry_failed=retry_failed,
                    progress=progress, log=log)


def _run(plan: SweepPlan, out: Path | None, *, workers, scheduler, resume, retry_failed, progress, log) -> SweepResult:
    """The body of :func:`run_sweep` (its arguments checked), within :func:`interruptible`.

    (Longer than most functions here: it is the one sequence of a sweep, resume -> batches ->
    table -> figures, and splitting it would only pass its dozen locals around.)
    """
    wall = time.perf_counter()
    columns = _columns(plan)
    rows: dict[int, dict] = {}
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        plan, rows = _resume(plan, out, columns, resume, log)
        if retry_failed:
            rows = {k: r for k, r in rows.items() if r.get("status") == "ok"}
    pending = [(k + 1, values) for k, values in enumerate(plan.cases) if k + 1 not in rows]
    files = []
    if out is not None:
        _write_sidecar(plan, out, rows, state="running", workers=workers, scheduler=scheduler)
    traj_dir = None
    if plan.spec.trajectories and out is not None:
        traj_dir = out / "trajectories"
        traj_dir.mkdir(exist_ok=True)
    payload = {"source": plan.source, "overrides": plan.overrides, "parametric": list(plan.parametric),
               "metrics": list(plan.metric_entries), "metric_names": [n for n, _ in plan.metrics],
               "traj_dir": os.path.abspath(traj_dir) if traj_dir else None}
    size = plan.spec.batch
    batches = [pending[i:i + size] for i in range(0, len(pending), size)]
    n_workers = 1 if (scheduler is None and workers == 1) else (workers or default_workers())
    where = f"Dask scheduler {scheduler}" if scheduler else ("this process" if n_workers == 1 and scheduler is None
                                                              else f"a local Dask cluster of {n_workers} workers")
    if batches:
        log(f"sweep {plan.name}: {len(plan.cases)} cases ({len(rows)} already done), {len(pending)} to run "
            f"in {len(batches)} batch{'es' if len(batches) != 1 else ''} on {where}")
    else:
        log(f"sweep {plan.name}: all {len(plan.cases)} cases are already in the table")
    bar = progress_bar(len(pending), progress, plan.name)

    def done(batch_rows):
        for r in batch_rows:
            rows[r["case"]] = r
        if out is not None:
            write_table(rows, columns, out)
        bar.update(len(batch_rows))

    try:
        if batches:
            if scheduler is None and n_workers == 1:
                for batch in batches:
                    done(_run_batch(payload, batch))
            else:
                run_on_dask(payload, batches, n_workers if scheduler is None else None, scheduler, done)
    except BaseException as exc:
        bar.close()
        stopped = isinstance(exc, KeyboardInterrupt)
        if out is not None:
            _write_sidecar(plan, out, rows, state="interrupted" if stopped else "failed", workers=workers,
                           scheduler=scheduler)
        where = (f"are in {out / TABLE} (marked interrupted in {out / SIDECAR}); run the same command again to resume"
                 if out is not None else "were kept in memory only")
        if stopped:
            raise Interrupted(f"interrupted: {len(rows)} of {len(plan.cases)} cases {where}") from None
        log(f"stopped by an error: {len(rows)} of {len(plan.cases)} cases {where}")
        raise
    bar.close()
    counts = _counts(rows)
    if out is not None:
        files = write_table(rows, columns, out)
        files.append(_write_sidecar(plan, out, rows, state="complete", workers=workers, scheduler=scheduler))
        if plan.spec.plots:
            from ..plotting import sweep_figures

            figs = sweep_figures(plan, rows, out)
            files += figs
            for f in figs:
                log(f"  figure {f}")
        log(f"  table {out / TABLE}")
    log(f"  {counts['ok']} ok, {counts['failed']} failed, {counts['invalid']} invalid "
        f"({time.perf_counter() - wall:.1f} s)")
    table = as_table(rows, columns)
    if hasattr(table, "attrs"):               # a DataFrame: say how to draw the same samples again
        table.attrs.update(seed=plan.seed, fingerprint=plan.fingerprint)
    return SweepResult(plan, table, counts, len(pending), out, files, time.perf_counter() - wall)


def _resume(plan: SweepPlan, out: Path, columns: list, resume: bool, log):
    """(plan, rows already done) from the table in ``out``, checked row by row
    (:func:`~flexoc.runners.sweep_table.resume_rows`); a table of another sweep is an error.
    Without a table to resume from, the files of an earlier sweep in ``out`` are removed."""
    table, side = out / TABLE, out / SIDECAR
    if not resume or not table.exists():
        _remove_earlier_sweep(out)
        return plan, {}
    try:
        meta = read_yaml(side, kind="sweep side-car")
        if not isinstance(meta, dict):
            raise ConfigError("not a mapping")
    except ConfigError:
        raise ConfigError(f"{table} exists but its {SIDECAR} is missing or unreadable, so it cannot be "
                          "checked against this sweep; pass --fresh (resume=False) to start over, or "
                          "choose another --out") from None
    if meta.get("fingerprint") != plan.fingerprint:
        raise ConfigError(f"{table} was written by a different sweep (fingerprint {meta.get('fingerprint')} vs "
                          f"{plan.fingerprint}: the problem, robot or sweep definition changed); pass --fresh "
                          "(resume=False) to start over, or choose another --out")
    if plan.auto_seed and meta.get("seed") is not None:
        plan = plan.reseeded(int(meta["seed"]))
        log(f"  resuming with the recorded seed {plan.seed}")
    rows = resume_rows(table, columns, list(plan.cases), [n for n, _ in plan.metrics], log=log)
    return plan, rows


def _remove_earlier_sweep(out: Path) -> None:
    """Remove what an earlier sweep wrote into ``out`` (its table, side-car, figures and
    trajectories), so that no file of it can pass for this sweep's."""
    for name in (TABLE, PARQUET, SIDECAR):
        (out / name).unlink(missing_ok=True)
    for fig in out.glob("sweep_*.png"):
        fig.unlink()
    traj = out / "trajectories"
    if traj.is_dir():
        for f in traj.glob("case_*.npz"):
            f.unlink()


def _write_sidecar(plan, out, rows, *, state, workers, scheduler) -> Path:
    counts = _counts(rows)
    meta = {"problem": plan.problem.name, "source": plan.problem.source, "state": state,
            "fingerprint": plan.fingerprint, "seed": plan.seed, "cases": len(plan.cases), "done": len(rows),
            "counts": counts, "paths": list(plan.paths), "parametric": list(plan.parametric),
            "metrics": [{"name": n, "unit": u} for n, u in plan.metrics], "definition": plan.definition,
            "execution": {"workers": workers, "scheduler": scheduler, "local_workers": None if scheduler else
                          (workers or default_workers())}, "versions": _versions(),
            "updated": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
    return write_atomically(out / SIDECAR, json.dumps(meta, indent=2, default=str))


def progress_bar(total, enabled, name):
    class _Null:
        def update(self, n):
            pass

        def close(self):
            pass

    if not enabled or not total:
        return _Null()
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=f"sweep {name}", unit="case", leave=False)


def _main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


def run_on_dask(payload, batches, n_workers, scheduler, done, task=None):
    """Submit the batches to Dask and hand each finished batch's rows to ``done``; ``task``
    (payload, batch) -> rows is what each batch runs (default: a simulation sweep's
    :func:`_run_batch`; the robustness study passes its replays)."""
    task = task or _run_batch
    import logging

    from dask.distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is None:
        # the worker processes inherit an ignored SIGINT: Ctrl-C reaches this process only,
        # which closes the cluster (and the workers print no tracebacks)
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if _main_thread() else None
        try:
            cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None, silence_logs=logging.CRITICAL)
        except RuntimeError as exc:
            raise SolverError(
                f"could not start a local Dask cluster of {n_workers} worker processes: {exc}. If flexoc.sweep "
                "is called at the top level of a script, put the call under `if __name__ == \"__main__\":` "
                "(Dask's worker processes import the script again); or run with workers=1 (--workers 1)"
            ) from None
        finally:
            if previous is not None:
                signal.signal(signal.SIGINT, previous)
        client = Client(cluster)
    else:
        try:
            client = Client(scheduler, timeout=SCHEDULER_TIMEOUT)
        except OSError as exc:
            raise ConfigError(f"cannot reach the Dask scheduler at {scheduler!r}: {exc}; start one "
                              "(`dask scheduler` and `dask worker ADDRESS`) or use --workers N") from None
    try:
        futures = {client.submit(task, payload, batch, pure=False): batch for batch in batches}
        for fut in as_completed(futures):
            try:
                rows = fut.result()
            except Exception as exc:          # the worker died (memory, a crash): the batch failed
                rows = [{"case": cid, **values, "status": "failed", "wall_time_s": math.nan,
                         "message": one_line(f"worker lost: {type(exc).__name__}: {exc}")}
                        for cid, values in futures[fut]]
            done(rows)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def sweep(source, *, sweep: Mapping | None = None, out_dir=None, workers: int | None = None,
          scheduler: str | None = None, resume: bool = True, progress: bool = True, overrides=None, log=None,
          allow_outside: bool = False):
    """Run a parameter sweep and return its table.

    Parameters
    ----------
    source : a simulation problem file (or dict) with a ``sweep`` section.
    sweep : the sweep section, given here instead of (or replacing) the file's.
    out_dir : folder for the table, sidecar, figures (and resume); None: in memory only.
    workers : processes of a local Dask cluster (default: one per core); 1 runs here.
    scheduler : address of an existing Dask scheduler instead.
    allow_outside : read robot and table files outside the problem's folder and the working
        directory (see :mod:`flexoc.config.paths`).

    Returns
    -------
    A pandas DataFrame (pandas installed) or a dict of numpy arrays: one row per case,
    columns ``case``, the swept paths, the metrics, ``status``, ``message``, ``wall_time_s``.
    """
    plan = load_sweep(source, sweep=sweep, overrides=overrides, allow_outside=allow_outside)
    result = run_sweep(plan, out_dir, workers=workers, scheduler=scheduler, resume=resume, progress=progress,
                       log=log or (lambda *a, **k: None))
    return result.table


__all__ = ["sweep", "load_sweep", "run_sweep", "SweepPlan", "SweepResult", "read_table", "write_table"]
