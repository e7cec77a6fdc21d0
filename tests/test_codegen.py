"""C code generation: the exported file compiles with the system compiler and a call from
C gives the Python result (to the last bits: same arithmetic, -O0 keeps the order)."""

import shutil
import subprocess

import numpy as np
import pytest

import flexoc

MAIN = r"""
#include <stdio.h>
#include <stdlib.h>
#include "paper_single_link.h"

int main(int argc, char** argv) {
  casadi_real q[5], v[5], tau[1], a[5], M[25];
  for (int i = 0; i < 5; ++i) { q[i] = atof(argv[1 + i]); v[i] = atof(argv[6 + i]); }
  tau[0] = atof(argv[11]);
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  forward_dynamics_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  casadi_real* w = malloc(sizeof(casadi_real) * (sz_w + 1));
  casadi_int* iw = malloc(sizeof(casadi_int) * (sz_iw + 1));
  const casadi_real* arg[8] = {q, v, tau, 0};
  casadi_real* res[4] = {a};
  if (forward_dynamics(arg, res, iw, w, 0)) return 1;
  mass_matrix_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  w = realloc(w, sizeof(casadi_real) * (sz_w + 1));
  const casadi_real* arg2[4] = {q, 0};
  casadi_real* res2[2] = {M};
  if (mass_matrix(arg2, res2, iw, w, 0)) return 1;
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
