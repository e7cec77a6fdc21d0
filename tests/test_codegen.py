"""C code generation: the exported file compiles with the system compiler and a call from
C gives the Python result (to the last bits: same arithmetic, -O0 keeps the order)."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import flexoc
from flexoc.solvers.integrators import IDAS

MAIN = r"""
#include <stdio.h>
#include <stdlib.h>
#include "paper_single_link.h"

int main(int argc, char** argv) {
  casadi_real q[5], v[5], tau[1], a[5], M[25];
  for (int i = 0; i < 5; ++i) { q[i] = atof(argv[1 + i]); v[i] = atof(argv[6 + i]); }
  tau[0] = atof(argv[11]);
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  paper_single_link_forward_dynamics_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  casadi_real* w = malloc(sizeof(casadi_real) * (sz_w + 1));
  casadi_int* iw = malloc(sizeof(casadi_int) * (sz_iw + 1));
  const casadi_real* arg[8] = {q, v, tau, 0};
  casadi_real* res[4] = {a};
  if (paper_single_link_forward_dynamics(arg, res, iw, w, 0)) return 1;
  paper_single_link_mass_matrix_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  w = realloc(w, sizeof(casadi_real) * (sz_w + 1));
  const casadi_real* arg2[4] = {q, 0};
  casadi_real* res2[2] = {M};
  if (paper_single_link_mass_matrix(arg2, res2, iw, w, 0)) return 1;
  for (int i = 0; i < 5; ++i) printf("%.17g\n", a[i]);
  for (int i = 0; i < 25; ++i) printf("%.17g\n", M[i]);
  return 0;
}
"""


@pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None, reason="no C compiler")
def test_exported_c_compiles_and_matches_python(tmp_path):
    robot = flexoc.load_robot("configs/paper_single_link.yaml")
    paths = robot.export_c(tmp_path)
    assert [p.name for p in paths] == ["paper_single_link.c", "paper_single_link.h"]
    (tmp_path / "main.c").write_text(MAIN)
    cc = shutil.which("cc") or shutil.which("gcc")
    subprocess.run([cc, "-O0", "-o", str(tmp_path / "demo"), str(tmp_path / "main.c"),
                    str(tmp_path / "paper_single_link.c"), "-lm"], check=True, capture_output=True)
    q = np.array([0.3, 0.25, 0.02, -0.004, 0.001])
    v = np.array([1.0, 0.8, -0.1, 0.05, 0.0])
    tau = 0.7
    out = subprocess.run([str(tmp_path / "demo"), *[repr(float(x)) for x in (*q, *v, tau)]],
                         check=True, capture_output=True, text=True).stdout.split()
    values = np.array([float(x) for x in out])
    a, M = values[:5], values[5:].reshape(5, 5, order="F")     # CasADi stores column-major
    assert np.allclose(a, robot.forward_dynamics(q, v, [tau]), rtol=1e-13, atol=0)
    assert np.allclose(M, robot.mass_matrix(q), rtol=1e-13, atol=0)


# ------------------------------------------------------------------ the disk cache
needs_cc = pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None, reason="no C compiler")
ROOT = Path(__file__).resolve().parents[1]


def counting_compiler(tmp_path):
    """A $CC that logs every compilation (not ``--version``) to a file, then runs gcc."""
    log = tmp_path / "cc.log"
    cc = tmp_path / "cc"
    cc.write_text(f'#!/bin/sh\ncase " $* " in *" -shared "*) echo "$*" >> "{log}";; esac\n'
                  f'exec {shutil.which("cc") or shutil.which("gcc")} "$@"\n')
    cc.chmod(0o755)
    return cc, log


def compilations(log):
    return len(log.read_text().splitlines()) if log.exists() else 0


def environment(tmp_path, cc):
    return {**os.environ, "FLEXOC_CACHE_DIR": str(tmp_path / "cache"), "CC": str(cc), "PYTHONPATH": str(ROOT)}


SCRIPT = r"""
import sys, casadi as ca
from flexoc.model import codegen
x = ca.SX.sym("x", 3)
c = float(sys.argv[1])
f = ca.Function("cached_test", [x], [ca.sin(x) * c + ca.dot(x, x)])
g = codegen.compile_function(f, derivatives="jacobian")
print(float(g([1, 2, 3])[0]), codegen.STATS["compiled"], codegen.STATS["loaded"])
"""


def run_script(env, *args):
    out = subprocess.run([sys.executable, "-c", SCRIPT, *args], env=env, capture_output=True, text=True, check=True)
    value, compiled, loaded = out.stdout.split()
    return float(value), int(compiled), int(loaded), out.stderr


@needs_cc
def test_a_second_process_loads_the_library_and_compiles_nothing(tmp_path):
    cc, log = counting_compiler(tmp_path)
    env = environment(tmp_path, cc)
    first = run_script(env, "0.5")
    assert first[1:3] == (1, 1) and compilations(log) == 1
    assert "flexoc: compiling cached_test" in first[3]            # the progress note while gcc runs
    second = run_script(env, "0.5")
    assert second[0] == first[0] == pytest.approx(0.5 * np.sin(1) + 14, rel=1e-15)
    assert second[1:3] == (0, 1) and compilations(log) == 1 and "compiling" not in second[3]
    assert len(list((tmp_path / "cache").glob("cached_test_*.so"))) == 1


@needs_cc
def test_a_changed_graph_never_loads_the_old_library(tmp_path):
    """The key is the serialized graph: a constant changed in its 10th digit is a new library."""
    cc, log = counting_compiler(tmp_path)
    env = environment(tmp_path, cc)
    a = run_script(env, "0.1")
    b = run_script(env, repr(0.1 * (1 + 1e-9)))
    assert compilations(log) == 2
    assert b[0] - a[0] == pytest.approx(0.1e-9 * np.sin(1), rel=1e-4)
    assert len(list((tmp_path / "cache").glob("cached_test_*.so"))) == 2


@needs_cc
def test_concurrent_processes_compile_a_library_once(tmp_path):
    """Three processes asking at once for the same library: one compiles, the others wait
    for it (lock) and load it; no partial file is ever loaded (atomic rename)."""
    cc, log = counting_compiler(tmp_path)
    env = environment(tmp_path, cc)
    procs = [subprocess.Popen([sys.executable, "-c", SCRIPT, "0.25"], env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(3)]
    outs = [p.communicate(timeout=300) for p in procs]
    assert all(p.returncode == 0 for p in procs), [o[1] for o in outs]
    values = {float(o[0].split()[0]) for o in outs}
    assert values == {0.25 * np.sin(1) + 14} and compilations(log) == 1
    assert sorted(int(o[0].split()[1]) for o in outs) == [0, 0, 1]
    leftovers = [p.name for p in (tmp_path / "cache").iterdir() if not p.name.endswith((".so", ".lock"))]
    assert leftovers == []


@needs_cc
def test_compiled_nlpsol_solves_as_the_symbolic_one_and_is_cached(tmp_path):
    import casadi as ca

    from flexoc.model import codegen

    x, p = ca.SX.sym("x", 2), ca.SX.sym("p")
    nlp = {"x": x, "p": p, "f": (x[0] - p) ** 2 + 100 * (x[1] - x[0] ** 2) ** 2, "g": x[0] + x[1]}
    opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.tol": 1e-12}
    args = {"x0": [0.5, 0.5], "p": 0.7, "lbg": -10, "ubg": 10}        # optimum (p, p²), constraint inactive
    ref = ca.nlpsol("s", "ipopt", nlp, opts)(**args)
    before = codegen.STATS["compiled"]
    sol = codegen.compiled_nlpsol("rosenbrock", "ipopt", nlp, opts, directory=tmp_path)(**args)
    again = codegen.compiled_nlpsol("rosenbrock", "ipopt", nlp, opts, directory=tmp_path)(**args)
    # IPOPT's run-time options do not change the code: the same library, not a new one
    other = codegen.compiled_nlpsol("rosenbrock", "ipopt", nlp, {**opts, "ipopt.max_iter": 50, "ipopt.print_level": 0},
                                    directory=tmp_path)(**args)
    assert codegen.STATS["compiled"] == before + 1
    assert np.allclose(np.array(other["x"]).ravel(), [0.7, 0.49], rtol=0, atol=1e-8)
    assert np.allclose(np.array(sol["x"]), np.array(ref["x"]), rtol=0, atol=1e-10)
    assert np.allclose(np.array(again["x"]).ravel(), [0.7, 0.49], rtol=0, atol=1e-8)


NO_CC = r"""
import sys, numpy as np, flexoc
robot = flexoc.load_robot("configs/paper_single_link.yaml")
tr = flexoc.simulate(robot, 1.0, torque=[{"expression": "sin(pi*t)", "from": 0, "to": 2}])
tr2 = flexoc.simulate(robot, 0.5)
np.save(sys.argv[1], tr.q)
print(tr.success, tr2.success)
"""


@needs_cc
def test_without_a_compiler_simulate_says_so_once_and_runs_the_same_arithmetic(tmp_path):
    """No $CC and none on PATH: a one-line notice, CasADi's virtual machine, and the same
    trajectory as the compiled code to within the integrator's tolerance (the residual is
    the same arithmetic, but CasADi may assemble IDAS's Jacobian from the graph's
    directional derivatives instead of the compiled Jacobian, which shifts IDAS's Newton
    iterates by round-off: measured 8e-10 rad at rtol 1e-8 with the exact links, 0 with the
    second-order field)."""
    env = {**environment(tmp_path, "unused"), "PATH": str(tmp_path / "empty")}
    env.pop("CC")
    out = subprocess.run([sys.executable, "-c", NO_CC, str(tmp_path / "q.npy")], env=env, cwd=ROOT,
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["True", "True"]
    assert out.stderr.count("no C compiler found") == 1
    import flexoc

    robot = flexoc.load_robot("configs/paper_single_link.yaml")
    tr = flexoc.simulate(robot, 1.0, torque=[{"expression": "sin(pi*t)", "from": 0, "to": 2}], compiled=True,
                         integrator="idas")         # "auto" without a compiler runs IDAS
    rtol = IDAS.default_rtol
    assert np.max(np.abs(np.load(tmp_path / "q.npy") - tr.q)) < 10 * rtol * np.max(np.abs(tr.q))


@needs_cc
def test_flexoc_run_a_second_time_pays_no_compilation(tmp_path):
    """The acceptance check of issue 13: a fresh process running the stiffness study again
    compiles nothing (every library comes from the disk cache)."""
    cc, log = counting_compiler(tmp_path)
    env = environment(tmp_path, cc)
    problem = ROOT / "problems" / "paper_single_link_stiffness.yaml"
    for k in (1, 2):
        out = subprocess.run([sys.executable, "-m", "flexoc.cli", "run", str(problem), "--out", str(tmp_path / f"o{k}"),
                              "--quiet"], env=env, cwd=tmp_path, capture_output=True, text=True)
        assert out.returncode == 0, out.stderr
        if k == 1:
            first = compilations(log)
            assert first >= 4 and "flexoc: compiling" in out.stderr      # 4 robots (k = 10, 50, 200, rigid)
    assert compilations(log) == first and "compiling" not in out.stderr


BY_DESCRIPTION = r"""
import flexoc
robot = flexoc.load_robot("configs/paper_single_link.yaml", overrides={"joints.1.stiffness": 10.0})
tr = flexoc.simulate(robot, 0.1, integrator="idas")
print(tr.success, "inverse_dynamics" in robot.functions.built())
"""


@needs_cc
def test_a_second_process_finds_the_kernels_by_the_robots_description(tmp_path):
    """The kernels' libraries are also filed under the robot's description (and the code
    that builds its equations), so a later process loads them without building the graphs
    at all — what makes a large robot's second process start in about a second."""
    cc = shutil.which("cc") or shutil.which("gcc")
    env = environment(tmp_path, cc)
    runs = [subprocess.run([sys.executable, "-c", BY_DESCRIPTION], env=env, cwd=ROOT, capture_output=True, text=True)
            for _ in range(2)]
    assert [r.returncode for r in runs] == [0, 0], runs[0].stderr + runs[1].stderr
    assert runs[0].stdout.split() == ["True", "True"]        # first: the graph built, compiled, filed
    assert runs[1].stdout.split() == ["True", "False"]       # then: found by description, no graph built
    assert "compiling" not in runs[1].stderr


OCP_JIT = r"""
import json, flexoc
from flexoc.model import codegen
robot = flexoc.load_robot({"name": "rigid", "joints": [{"gear_ratio": 10, "rotor_inertia": 7e-3}],
                           "links": [{"rigid": True, "length": 1.8, "mass_per_length": 0.6915}]})
pb = flexoc.OCP(robot, horizon=1.0, intervals=12, degree=2, final={"q1": 1.0}, rest_to_rest=True, effort=1.0,
                solver_options={"jit": True})
traj, stats = flexoc.solve_ocp(pb)
print(json.dumps({"tau": traj.tau.ravel().tolist(), "ok": bool(stats.verified), "compiled": codegen.STATS["compiled"]}))
"""


@needs_cc
def test_a_compiled_ocp_is_compiled_once_for_every_later_process(tmp_path):
    """``solver_options={"jit": True}``: the NLP's functions go into the disk cache, so a new
    process solving the same problem compiles nothing and finds the same optimum."""
    import json

    cc, log = counting_compiler(tmp_path)
    env = environment(tmp_path, cc)
    runs = []
    for _ in range(2):
        out = subprocess.run([sys.executable, "-c", OCP_JIT], env=env, cwd=ROOT, capture_output=True, text=True)
        assert out.returncode == 0, out.stderr
        runs.append((json.loads(out.stdout.splitlines()[-1]), compilations(log), out.stderr))
    (first, n1, err1), (second, n2, err2) = runs
    assert first["ok"] and second["ok"]
    assert first["compiled"] >= 1 and "compiling ocp" in err1
    assert second["compiled"] == 0 and n2 == n1 and "compiling" not in err2
    assert second["tau"] == first["tau"]


@needs_cc
def test_libraries_started_together_compile_side_by_side_and_a_failure_frees_its_lock(tmp_path):
    """Two libraries started before either is waited for (as a robot's kernels are) both
    compile and load; a compiler error is a ModelError naming the library, and leaves no
    lock or partial file behind (the same library then compiles)."""
    import casadi as ca

    from flexoc.model import codegen

    x = ca.SX.sym("x", 2)
    f = ca.Function("side_a", [x], [ca.sin(x) * 2])
    g = ca.Function("side_b", [x], [ca.exp(x) + x[0] * x[1]])
    pending = [codegen.start_function(fn, tmp_path, quiet=True) for fn in (f, g)]
    F, G = (p() for p in pending)
    assert F.class_name() == G.class_name() == "External"
    assert np.allclose(np.array(F([0.3, 0.4])).ravel(), 2 * np.sin([0.3, 0.4]), rtol=1e-15)
    assert np.allclose(np.array(G([0.3, 0.4])).ravel(), np.exp([0.3, 0.4]) + 0.12, rtol=1e-15)
    h = ca.Function("side_c", [x], [x * 3])
    with pytest.raises(flexoc.ModelError, match="compiling side_c"):
        codegen.compile_function(h, tmp_path, ("-O1", "-fno-such-option", *codegen.BASE_FLAGS), quiet=True)
    H = codegen.compile_function(h, tmp_path, ("-O1", *codegen.BASE_FLAGS), quiet=True)
    assert np.allclose(np.array(H([1.0, 2.0])).ravel(), [3.0, 6.0])
    leftovers = [p.name for p in tmp_path.iterdir() if not p.name.endswith((".so", ".lock"))]
    assert leftovers == []
