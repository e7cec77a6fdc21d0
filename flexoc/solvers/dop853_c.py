"""The DOP853 back-end's compiled code: an explicit Dormand–Prince 8(5,3) integrator loop in
C around the CasADi-generated right-hand side, built once per system through the disk cache
of :mod:`flexoc.model.codegen` and called through ctypes.

The method is Hairer's DOP853 as scipy implements it (its coefficients are read from
``scipy.integrate.DOP853`` when the source is generated): twelve stages and the FSAL
evaluation per step, the error norm that blends the 5th- and 3rd-order estimates, step
factors 0.9 err^(−1/8) clamped to [0.2, 10] (at most 1 right after a rejection), and scipy's
starting step. Steps end exactly on the output times (a step that would pass one is
shortened to it; the step size the controller chose is kept for the next).
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import threading
from pathlib import Path

import casadi as ca
import numpy as np
from scipy.integrate import DOP853 as _SCIPY_DOP853

from ..errors import ModelError
from ..model import codegen

#: bumped whenever the loop's C source changes (part of the cache key)
LOOP_VERSION = "13"

_LOOP = r"""
/* ---------------- flexoc: DOP853 loop around flexoc_ode(t, x, p) -> dx/dt ---------------- */
#include <stdlib.h>
#include <string.h>
#include <math.h>
#ifndef _WIN32
#include <unistd.h>
#include <signal.h>
/* whether SIGINT or SIGTERM arrived (other signals' bytes are read and passed over) */
static int flexoc_signalled(int fd) {
  unsigned char b;
  while (read(fd, &b, 1) > 0) if (b == SIGINT || b == SIGTERM) return 1;
  return 0;
}
#else
static int flexoc_signalled(int fd) { (void) fd; return 0; }
#endif

static const double A[12][12] = {%(A)s};
static const double B[12] = {%(B)s};
static const double C[12] = {%(C)s};
static const double E5[13] = {%(E5)s};
static const double E3[13] = {%(E3)s};

typedef struct {
  const casadi_real** arg; casadi_real** res; casadi_int* iw; casadi_real* w; const double* p; long evals;
} flexoc_ws;

static int flexoc_rhs(flexoc_ws* ws, double t, const double* x, double* out) {
  ws->arg[0] = &t; ws->arg[1] = x; ws->arg[2] = ws->p; ws->res[0] = out;
  ws->evals++;
  return flexoc_ode(ws->arg, ws->res, ws->iw, ws->w, 0);
}

static double flexoc_rms(int n, const double* v, const double* scale) {
  double s = 0.0;
  for (int i = 0; i < n; ++i) s += (v[i] / scale[i]) * (v[i] / scale[i]);
  return sqrt(s / n);
}

/* the stage state x + h sum_j<s A[s][j] K_j into y */
static void flexoc_stage(int nx, int s, double h, const double* x, const double* K, double* y) {
  for (int i = 0; i < nx; ++i) {
    double acc = 0.0;
    for (int j = 0; j < s; ++j) acc += A[s][j] * K[j * nx + i];
    y[i] = x[i] + h * acc;
  }
}

/* returns 0: reached the last output time; 1: more than max_steps steps; 2: non-finite
   state or derivative; 3: step size below round-off; 4: memory; 5: the right-hand side failed;
   7: SIGINT or SIGTERM arrived (every 64 steps stop_fd is read: the signal wake-up file
   descriptor Python writes a signal's number to when it arrives; -1: none);
   6: stiff (only when stop_if_stiff): 15 accepted steps in a row held at the stability limit
   (h|lambda| > 6.1, Hairer's test) and shorter than stiff_step, where an implicit method's steps pay.
   A step that would pass an output time ends on it (a dense output between the steps was
   tried and dropped: its interpolant is not under the error test, and on the paper's link
   it was seen 600x off between a step's ends, where the oscillation of the highest mode
   spans a phase of ~2 rad per step).
   out: (ng - 1) x nx, row k the state at grid[k + 1]; counts: steps, evaluations, rejections,
   stiff steps; t_reached: the last time reached; t_stiff: when the problem first looked stiff, else -1. */
CASADI_SYMBOL_EXPORT int flexoc_dop853(int nx, const double* x0, const double* p, int ng, const double* grid,
                                       double rtol, double atol, double hmax, long max_steps, int stop_if_stiff,
                                       double stiff_step, int stop_fd,
                                       double* out, long* counts, double* t_reached, double* t_stiff) {
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  flexoc_ode_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  flexoc_ws ws;
  ws.arg = (const casadi_real**) malloc(sizeof(casadi_real*) * (sz_arg > 3 ? sz_arg : 3));
  ws.res = (casadi_real**) malloc(sizeof(casadi_real*) * (sz_res > 1 ? sz_res : 1));
  ws.iw = (casadi_int*) malloc(sizeof(casadi_int) * (sz_iw + 1));
  ws.w = (casadi_real*) malloc(sizeof(casadi_real) * (sz_w + 1));
  ws.p = p; ws.evals = 0;
  double* K = (double*) malloc(sizeof(double) * 13 * nx);
  double* x = (double*) malloc(sizeof(double) * 5 * nx);
  counts[0] = counts[1] = counts[2] = counts[3] = 0;
  *t_reached = grid[0];
  *t_stiff = -1.0;
  if (!ws.arg || !ws.res || !ws.iw || !ws.w || !K || !x) {
    free(ws.arg); free(ws.res); free(ws.iw); free(ws.w); free(K); free(x);
    return 4;
  }
  double *xn = x + nx, *y = x + 2 * nx, *scale = x + 3 * nx, *e = x + 4 * nx;
  int status = 0, rejected_last = 0, g = 1, stiff_run = 0, calm_run = 0;
  long steps = 0, rejected = 0, stiff_steps = 0;
  double t = grid[0], t_end = grid[ng - 1], h;
  memcpy(x, x0, sizeof(double) * nx);
  if (flexoc_rhs(&ws, t, x, K)) { status = 5; goto done; }
  { /* scipy's starting step */
    for (int i = 0; i < nx; ++i) scale[i] = atol + fabs(x[i]) * rtol;
    double d0 = flexoc_rms(nx, x, scale), d1 = flexoc_rms(nx, K, scale);
    double h0 = (d0 < 1e-5 || d1 < 1e-5) ? 1e-6 : 0.01 * d0 / d1;
    if (h0 > t_end - t) h0 = t_end - t;
    for (int i = 0; i < nx; ++i) y[i] = x[i] + h0 * K[i];
    if (flexoc_rhs(&ws, t + h0, y, K + 12 * nx)) { status = 5; goto done; }
    for (int i = 0; i < nx; ++i) e[i] = K[12 * nx + i] - K[i];
    double d2 = flexoc_rms(nx, e, scale) / h0, dm = d1 > d2 ? d1 : d2;
    double h1 = dm <= 1e-15 ? (h0 * 1e-3 > 1e-6 ? h0 * 1e-3 : 1e-6) : pow(0.01 / dm, 1.0 / 8.0);
    h = 100 * h0 < h1 ? 100 * h0 : h1;
    if (hmax > 0 && h > hmax) h = hmax;
  }
  while (g < ng) {
    double hh = h;
    int clipped = 0;
    /* end on the output the step would pass, or reach within a millionth of its length
       (no sliver of a step left before it) */
    if (t + hh >= grid[g] - 1e-6 * hh - 1e-12 * fabs(grid[g])) { hh = grid[g] - t; clipped = 1; }
    for (int s = 1; s < 12; ++s) {
      flexoc_stage(nx, s, hh, x, K, y);
      if (flexoc_rhs(&ws, t + C[s] * hh, y, K + s * nx)) { status = 5; goto done; }
    }
    for (int i = 0; i < nx; ++i) {
      double acc = 0.0;
      for (int j = 0; j < 12; ++j) acc += B[j] * K[j * nx + i];
      xn[i] = x[i] + hh * acc;
    }
    if (flexoc_rhs(&ws, t + hh, xn, K + 12 * nx)) { status = 5; goto done; }
    double n5 = 0.0, n3 = 0.0;
    int finite = 1;
    for (int i = 0; i < nx; ++i) {
      double a = fabs(x[i]), b = fabs(xn[i]);
      double sc = atol + (a > b ? a : b) * rtol, e5 = 0.0, e3 = 0.0;
      for (int j = 0; j < 13; ++j) { e5 += E5[j] * K[j * nx + i]; e3 += E3[j] * K[j * nx + i]; }
      n5 += (e5 / sc) * (e5 / sc);
      n3 += (e3 / sc) * (e3 / sc);
      if (!isfinite(xn[i]) || !isfinite(K[12 * nx + i])) finite = 0;
    }
    if (!finite) { status = 2; goto done; }
    double err = n5 == 0.0 ? 0.0 : hh * n5 / sqrt((n5 + 0.01 * n3) * nx);
    double factor = err == 0.0 ? 10.0 : 0.9 * pow(err, -1.0 / 8.0);
    if (factor > 10.0) factor = 10.0;
    if (factor < 0.2) factor = 0.2;
    if (err <= 1.0) {
      /* stiffness: h|lambda| from the last stage (at t + h, C[11] = 1) and the new state */
      double num = 0.0, den = 0.0;
      for (int i = 0; i < nx; ++i) {
        double dk = K[12 * nx + i] - K[11 * nx + i], dy = xn[i] - y[i];
        num += dk * dk;
        den += dy * dy;
      }
      if (den > 0.0 && hh < stiff_step && hh * sqrt(num / den) > 6.1) {
        calm_run = 0;
        stiff_steps++;
        if (++stiff_run == 15 && *t_stiff < 0) {
          *t_stiff = t + hh;
          if (stop_if_stiff) { status = 6; goto done; }   /* the caller starts again with IDAS */
        }
      } else if (++calm_run == 6) {
        stiff_run = 0;
      }
      double t_new = clipped ? grid[g] : t + hh;
      if (clipped) { memcpy(out + (g - 1) * nx, xn, sizeof(double) * nx); ++g; }
      t = t_new;
      memcpy(x, xn, sizeof(double) * nx);
      memcpy(K, K + 12 * nx, sizeof(double) * nx);
      if (rejected_last && factor > 1.0) factor = 1.0;
      if (!clipped) h = hh * factor;
      else if (hh * factor < h) h = hh * factor;   /* a step shortened to an output keeps the chosen size */
      rejected_last = 0;
      if (++steps > max_steps) { status = 1; goto done; }
      if (stop_fd >= 0 && steps %% 64 == 0 && flexoc_signalled(stop_fd)) { status = 7; goto done; }
    } else {
      h = hh * factor;
      rejected++;
      rejected_last = 1;
    }
    if (hmax > 0 && h > hmax) h = hmax;
    if (h < 1e-14 * (fabs(t) > 1.0 ? fabs(t) : 1.0)) { status = 3; goto done; }
  }
done:
  counts[0] = steps; counts[1] = ws.evals; counts[2] = rejected; counts[3] = stiff_steps;
  *t_reached = t;
  free(ws.arg); free(ws.res); free(ws.iw); free(ws.w); free(K); free(x);
  return status;
}
"""

MESSAGES = {1: "more steps than max_num_steps", 2: "the state or its derivative is not finite",
            3: "the step size fell below round-off", 4: "out of memory", 5: "the right-hand side failed",
            6: "the problem is stiff (15 steps in a row held at the explicit method's stability limit)",
            7: "interrupted"}

_LIBS: dict[Path, ctypes.CDLL] = {}

@contextlib.contextmanager
def signal_fd():
    """A file descriptor that receives a byte when a signal arrives (Python's signal wake-up
    fd, non-blocking), for the C loop to stop on: a signal cannot run Python's handler while
    the loop runs, so without it Ctrl-C would wait for the end of the run. -1 outside the
    main thread or where there is no such fd; the previous wake-up fd is restored."""
    if threading.current_thread() is not threading.main_thread() or os.name == "nt":
        yield -1
        return
    r, w = os.pipe()
    os.set_blocking(r, False)
    os.set_blocking(w, False)
    try:
        previous = signal.set_wakeup_fd(w, warn_on_full_buffer=False)
    except (ValueError, OSError):
        os.close(r)
        os.close(w)
        yield -1
        return
    try:
        yield r
    finally:
        signal.set_wakeup_fd(previous)
        os.close(r)
        os.close(w)


def _numbers(values) -> str:
    return ", ".join(repr(float(v)) for v in np.asarray(values, dtype=float).ravel())


def loop_source() -> str:
    """The C of the loop, coefficients filled in from scipy's DOP853."""
    D = _SCIPY_DOP853
    return _LOOP % {"A": _numbers(D.A[:12, :12]), "B": _numbers(D.B[:12]), "C": _numbers(D.C[:12]),
                    "E5": _numbers(D.E5[:13]), "E3": _numbers(D.E3[:13])}


def ode_function(system) -> ca.Function:
    """The right-hand side ``flexoc_ode(t, x, p) -> dx/dt`` of a DynamicSystem's explicit form."""
    return ca.Function("flexoc_ode", [system.t, system.x, system.p], [system.explicit])


def _library(ode: ca.Function, quiet: bool = False) -> Path:
    """Path of the library holding ``ode`` and the loop, from the disk cache (compiled on first use)."""
    source = loop_source()
    key = "\0".join(["dop853", LOOP_VERSION, ca.__version__, source, ode.serialize()])

    def write_source(folder: Path) -> tuple[Path, int]:
        cg = ca.CodeGenerator("flexoc_ode.c", {"with_header": False})
        cg.add(ode)
        cg.generate(str(folder) + os.sep)
        path = folder / "flexoc_ode.c"
        text = path.read_text()
        if "#error" in text:        # CasADi writes #error where a part has no C code (a Python callback)
            raise ModelError("integrator 'dop853' needs C code for the whole model and its inputs; a Python "
                             "callable (torque or input) has none: give formulas or a table, or use "
                             "integrator='idas'")
        path.write_text(text + source)
        try:                        # the size of everything inlined decides the optimisation level
            size = ode.expand().n_instructions()
        except RuntimeError:        # parts that cannot be expanded (interpolants): count the graph's nodes
            size = ode.n_instructions()
        return path, size

    return codegen.cached_library("flexoc_dop853", key, write_source, quiet=quiet)


def dop853_library(ode: ca.Function, *, quiet: bool = False):
    """The ctypes function ``flexoc_dop853`` of a library holding ``ode`` (a Function named
    ``flexoc_ode``, (t, x, p) -> dx/dt, with C code for every call in it) and the loop,
    from the disk cache (compiled on first use)."""
    lib = _library(ode, quiet)
    if lib not in _LIBS:
        handle = ctypes.CDLL(str(lib))
        fn = handle.flexoc_dop853
        dbl, lng = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_long)
        fn.argtypes = [ctypes.c_int, dbl, dbl, ctypes.c_int, dbl, ctypes.c_double, ctypes.c_double,
                       ctypes.c_double, ctypes.c_long, ctypes.c_int, ctypes.c_double, ctypes.c_int, dbl, lng,
                       dbl, dbl]
        fn.restype = ctypes.c_int
        _LIBS[lib] = handle
    return _LIBS[lib].flexoc_dop853


def compiled_ode(system) -> ca.Function:
    """The system's right-hand side as the casadi.Function of the DOP853 library that
    integrates it (for the output sampling; compiled on first use)."""
    return codegen.load_library("flexoc_ode", _library(ode_function(system)))


def as_pointer(a: np.ndarray, kind=ctypes.c_double):
    return a.ctypes.data_as(ctypes.POINTER(kind))
