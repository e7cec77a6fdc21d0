"""Optimal-control benchmark: the issue's timing targets, then every shipped OCP problem file.

Part 1 (targets, issues 5 and 13): the single-link slew with >= 100 intervals in under 3 s in
all (transcription + IPOPT + re-simulation, uncompiled), and a warm-started re-solve in under
1 s; the same slew with the NLP compiled (``solver_options={"jit": True}``, flexoc's disk
cache), in two new processes: the first compiles, the second loads the library and re-solves
(target: a warm re-solve in a new process in under 1 s).
Part 2: minimum time on problems/ocp_time_optimal.yaml, side by side: the free-time NLP
(method "nlp") and the bisection (method "bisection"): T*, solves, IPOPT iterations, wall
time, and the ratio. Part 3: ``flexoc run`` of each problems/ocp_*.yaml (rigid-model or DAE
comparison, replays and figures included): IPOPT iterations and wall time, total wall time,
verification, active limits. The three-link circle takes minutes; ``--quick`` skips it.
Run:  python benchmarks/bench_ocp.py [--quick]
"""

import glob
import json
import os
import subprocess
import sys
import tempfile
import time
from math import pi
from pathlib import Path

import flexoc
from flexoc.runners import run_problem

CONFIG = "configs/paper_single_link.yaml"
SLEW = dict(horizon=2.0, final={"q1_link": pi / 2, "q1_motor": pi / 2}, rest_to_rest=True, effort=1.0)


def timed(ocp, guess=None):
    t0 = time.perf_counter()
    traj, stats = flexoc.solve_ocp(ocp, guess=guess)
    return traj, stats, time.perf_counter() - t0


def targets():
    robot = flexoc.load_robot(CONFIG, overrides={"joints.1.stiffness": 50.0})
    rows = []
    for N, d in ((100, 3), (200, 3), (200, 4)):
        pb = flexoc.OCP(robot, intervals=N, degree=d, **SLEW)
        traj, s, wall = timed(pb)
        rows.append((f"slew, {N} intervals, degree {d}" + (" (file)" if d == 4 else ""), s, wall))
        _, s, wall = timed(pb, guess=traj)
        rows.append((f"slew, {N} × {d}, warm re-solve", s, wall))
    processes = compiled_in_new_processes()

    print(f"{'problem':<40s}{'status':>24s}{'iter':>6s}{'IPOPT s':>9s}{'total s':>9s}"
          f"{'err rad':>10s}{'err m':>10s}{'verified':>10s}")
    for name, s, wall in rows:
        print(f"{name:<40s}{s.return_status:>24s}{s.iterations:>6d}{s.wall_time:>9.3f}{wall:>9.3f}"
              f"{s.resimulation_error_rad:>10.1e}{s.resimulation_error_m:>10.1e}{str(s.verified):>10s}")
    cold = min(wall for name, s, wall in rows if "warm" not in name and "jit" not in name)
    warm = min(wall for name, s, wall in rows if "warm" in name and "jit" not in name)
    print(f"\ntarget: single-link slew (>= 100 intervals) under 3 s — {'met' if cold < 3.0 else 'NOT met'} "
          f"(fastest uncompiled {cold:.2f} s total, graph construction and re-simulation included)")
    print(f"target: warm-started re-solve under 1 s — uncompiled {'met' if warm < 1.0 else 'NOT met'} "
          f"({warm:.2f} s total)")
    if processes:
        first, second = processes
        print(f"compiled (jit), 200 × 3: first process {first['first']:.1f} s for its first solve (gcc "
              f"{first['compile']:.1f} s, {first['compiled']} libraries), IPOPT {first['ipopt']:.2f} s")
        print(f"target: warm re-solve in a new process under 1 s — {'met' if second['warm'] < 1.0 else 'NOT met'}: "
              f"second process compiles {second['compiled']} libraries, first solve {second['first']:.2f} s (IPOPT "
              f"{second['ipopt']:.2f} s), warm re-solve {second['warm']:.2f} s (IPOPT {second['warm_ipopt']:.2f} s)")


NEW_PROCESS = r"""
import json, time
from math import pi
import flexoc
from flexoc.model import codegen
robot = flexoc.load_robot("configs/paper_single_link.yaml", overrides={"joints.1.stiffness": 50.0})
pb = flexoc.OCP(robot, intervals=200, degree=3, solver_options={"jit": True}, horizon=2.0,
                final={"q1_link": pi / 2, "q1_motor": pi / 2}, rest_to_rest=True, effort=1.0)
t0 = time.perf_counter()
traj, s = flexoc.solve_ocp(pb)
t1 = time.perf_counter()
_, s2 = flexoc.solve_ocp(pb, guess=traj)
t2 = time.perf_counter()
print(json.dumps({"first": t1 - t0, "ipopt": s.wall_time, "warm": t2 - t1, "warm_ipopt": s2.wall_time,
                  "compile": codegen.STATS["compile_time"], "compiled": codegen.STATS["compiled"]}))
"""


def compiled_in_new_processes():
    """The jit slew in two new processes sharing a fresh cache: [first, second] results."""
    root = Path(__file__).resolve().parents[1]
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "FLEXOC_CACHE_DIR": tmp, "PYTHONPATH": str(root)}
        for _ in range(2):
            run = subprocess.run([sys.executable, "-c", NEW_PROCESS], env=env, cwd=root, capture_output=True, text=True)
            if run.returncode != 0:
                print(f"compiled slew in a new process failed: {run.stderr[-500:]}")
                return None
            out.append(json.loads(run.stdout.splitlines()[-1]))
    return out


def minimum_time_side_by_side():
    from flexoc.config.problem import load_problem
    from flexoc.solvers.ocp import OCP, minimum_time

    problem = load_problem("problems/ocp_time_optimal.yaml")
    robot = flexoc.Robot(problem.robot_spec)
    ocp = OCP(robot, **problem.options)
    print(f"\nminimum time, problems/ocp_time_optimal.yaml ({robot.nq} coordinates, {ocp.intervals} intervals, "
          f"degree {ocp.degree}, |τ| ≤ 3 N·m)")
    print(f"{'method':<12s}{'T* s':>10s}{'solves':>8s}{'wall s':>9s}{'verified':>10s}  trials")
    walls = {}
    for method in ("nlp", "bisection"):
        t0 = time.perf_counter()
        _, stats, trials = minimum_time(ocp, *problem.options["time_bounds"], method=method)
        walls[method] = time.perf_counter() - t0
        shown = ", ".join(f"{t:.4f}{'' if ok else ' ✗'} ({how})" for t, ok, how in trials)
        print(f"{method:<12s}{stats.horizon:>10.4f}{len(trials):>8d}{walls[method]:>9.1f}{str(stats.verified):>10s}"
              f"  {shown}")
    print(f"the free-time NLP is {walls['bisection'] / walls['nlp']:.1f}x faster than the bisection "
          "(target: 5x)")


def problem_files(quick):
    print(f"\n{'problem file':<36s}{'iter':>6s}{'IPOPT s':>9s}{'total s':>9s}{'err rad':>10s}{'err m':>10s}"
          f"{'verified':>10s}  notes")
    for path in sorted(glob.glob("problems/ocp_*.yaml")):
        if quick and "three_link" in path:
            print(f"{path:<36s}  (skipped: --quick)")
            continue
        with tempfile.TemporaryDirectory() as out:
            t0 = time.perf_counter()
            s = run_problem(path, out_dir=out, progress=False, log=lambda *a: None)
            wall = time.perf_counter() - t0
        o = s["ocp"]
        notes = []
        if "optimal_torques" in s and "energy_at_T_J" in s["optimal_torques"]:
            notes.append(f"energy at T {s['optimal_torques']['energy_at_T_J']:.1e} J")
        if "effort_ratio_to_inverse" in o:
            notes.append(f"effort {o['effort_ratio_to_inverse']:.3f} × DAE, path {o['path_error_nodes_max_m']:.1e} m")
        if o.get("active_limits"):
            notes.append("active: " + ", ".join(o["active_limits"]))
        if "minimum_time_trials" in s:
            notes.append(f"T* = {o['horizon']:.4f} s, {len(s['minimum_time_trials'])} trials (iter/IPOPT: last)")
        print(f"{path:<36s}{o['iterations']:>6d}{o['wall_time']:>9.2f}{wall:>9.2f}{o['resimulation_error_rad']:>10.1e}"
              f"{o['resimulation_error_m']:>10.1e}{str(o['verified']):>10s}  {'; '.join(notes)}")


def main():
    targets()
    minimum_time_side_by_side()
    problem_files("--quick" in sys.argv[1:])


if __name__ == "__main__":
    main()
