"""Optimal-control benchmark: the vibration-free single-link slew and the tip-tracking OCP.

Prints IPOPT iterations, IPOPT wall time, total time (transcription + IPOPT + IDAS
re-simulation) and the verification errors of each solve. Targets (issue): the single-link
slew (>= 100 intervals) in under 3 s, a warm-started re-solve in under 1 s.
Run:  python benchmarks/bench_ocp.py
"""

import time
from math import pi

import flexoc
from flexoc.tasks import Coordinate

CONFIG = "configs/paper_single_link.yaml"
# problems/ocp_single_link_slew.yaml (3 bending modes from the config)
SLEW = dict(horizon=2.0, degree=3, final={"q1_link": pi / 2, "q1_motor": pi / 2}, rest_to_rest=True, effort=1.0)
# problems/ocp_tip_tracking.yaml
LAW = "0.6*(0 if t < 1 else (1 if t > 3 else ((t-1)/2)**4*(35 - 84*((t-1)/2) + 70*((t-1)/2)**2 - 20*((t-1)/2)**3)))"


def timed(ocp, guess=None):
    t0 = time.perf_counter()
    traj, stats = flexoc.solve_ocp(ocp, guess=guess)
    return traj, stats, time.perf_counter() - t0


def main():
    slew_robot = flexoc.load_robot(CONFIG, overrides={"joints.1.stiffness": 50.0})
    track_robot = flexoc.load_robot(CONFIG, overrides={"joints.1.stiffness": 200.0, "links.1.modes.bending_y": 2})
    rows = []

    traj200, s, wall = timed(flexoc.OCP(slew_robot, intervals=200, **SLEW))
    rows.append(("slew, 200 intervals (problem file)", s, wall))
    _, s, wall = timed(flexoc.OCP(slew_robot, intervals=100, **SLEW))
    rows.append(("slew, 100 intervals", s, wall))
    _, s, wall = timed(flexoc.OCP(slew_robot, intervals=200, **SLEW), guess=traj200)
    rows.append(("slew, 200 intervals, warm start", s, wall))
    _, s, wall = timed(flexoc.OCP(track_robot, 4.0, intervals=100, degree=3, rest_to_rest=True, effort=1e-3,
                                  tracking=[(Coordinate(axis="y", value=LAW), 1e4)]))
    rows.append(("tip tracking, 100 intervals", s, wall))
    # the same slew with the NLP compiled (CasADi JIT): the solver is kept on the problem,
    # so the warm re-solve skips the compilation
    jit = {"jit": True, "compiler": "shell", "jit_options": {"flags": ["-O1"], "verbose": False}}
    pb = flexoc.OCP(slew_robot, intervals=200, solver_options=jit, **SLEW)
    trj, s, wall = timed(pb)
    rows.append(("slew 200, jit (compilation incl.)", s, wall))
    _, s, wall = timed(pb, guess=trj)
    rows.append(("slew 200, jit, warm re-solve", s, wall))

    print(f"{'problem':<36s}{'status':>24s}{'iter':>6s}{'IPOPT s':>9s}{'total s':>9s}"
          f"{'err rad':>10s}{'err m':>10s}{'verified':>10s}")
    for name, s, wall in rows:
        print(f"{name:<36s}{s.return_status:>24s}{s.iterations:>6d}{s.wall_time:>9.3f}{wall:>9.3f}"
              f"{s.resimulation_error_rad:>10.1e}{s.resimulation_error_m:>10.1e}{str(s.verified):>10s}")

    cold = min(wall for name, s, wall in rows[:2])
    warm = min(rows[2][2], rows[5][2])
    ok = all(s.verified for _, s, _ in rows)
    print(f"\ntarget: single-link slew (>= 100 intervals) under 3 s — {'met' if cold < 3.0 else 'NOT met'} "
          f"(fastest uncompiled {cold:.2f} s total, graph construction and re-simulation included; "
          f"compiled IPOPT time {rows[4][1].wall_time:.2f} s after {rows[4][2] - rows[4][1].wall_time:.0f} s of "
          "compilation)")
    print(f"target: warm-started re-solve under 1 s — {'met' if warm < 1.0 else 'NOT met'} ({warm:.2f} s total)")
    print(f"all solutions verified by re-simulation: {ok}")


if __name__ == "__main__":
    main()
