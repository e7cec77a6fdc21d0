"""Simulation benchmark (issue 13): flexoc's default ``simulate`` on the paper's single link
beside the same model written by hand in numpy and integrated by scipy's DOP853, in one run.

Case: configs/paper_single_link.yaml with k = 50 N·m/rad, 4 bending modes (the case of the
README's earlier tables) and the paper's second-order field (``geometry: second_order``,
the model the peer writes by hand; section 2b times the default exact geometry too),
τ(t) = sin(πt) N·m for t ≤ 2 s then 0, from rest, 10 s, output every 0.01 s.
Compared quantities: the link's tip deflection in its own frame (m) and the motor and link
angles (rad), as max |Δ| over the output grid against a tight reference (IDAS rtol 1e-12,
atol 1e-14, checked against CVODES and against the numpy model).

The peer ("numpy + DOP853") is :class:`NumpySingleLink` below: the flexible joint (Spong)
and the cantilever's assumed modes with the exact kinetic energy of the foreshortened beam,
its modal integrals precomputed once by Gauss–Legendre quadrature, M(q) and h(q, v) written
out by hand (written for this benchmark, no flexoc model code; it matches flexoc's M and h to
1e-12, printed), q̈ = M⁻¹(Sτ − h) by ``numpy.linalg.solve``, ``solve_ivp(..., "DOP853",
rtol=1e-8, atol=1e-10, t_eval=grid)``.

Every section prints the peer's figure beside flexoc's:

1. the reference and the peer's agreement with it;
2. the default call (cache warm) and its variants: ≥ 200× real time, ≥ 10× the peer;
3. the tolerance study behind the defaults (error per rtol/atol; the README's table);
4. per-state atol scaling (velocities scaled by each coordinate's frequency);
5. explicit high-order integrators against BDF at equal accuracy: the ``dop853`` back-end
   (Dormand–Prince 8(5,3), a loop in C), and two candidates — CVODES Adams, and the same
   DOP853 step as a CasADi graph with the loop in Python;
6. fixed costs: compilation per optimisation level, the cache key, a first and a second
   call, restarts, output sampling;
7. the 6-link robot with 2 modes per link (first compiled call, then a second process);
8. ``flexoc run problems/paper_single_link_stiffness.yaml`` a second time;
9. the targets, met or not; ``--exudyn`` adds the Exudyn (ANCF) comparison of issue 4.

Timings are best of ``--repeats`` and depend on the machine's load, which is printed.
Run:  python benchmarks/bench_simulation.py  [--repeats 3] [--quick] [--exudyn]
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import io
import math
import os
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import casadi as ca
import numpy as np
from scipy.integrate import DOP853, solve_ivp
from scipy.optimize import brentq

import flexoc
from flexoc.model import codegen
from flexoc.solvers import integration
from flexoc.solvers.integrators import DOP853 as FlexocDOP853
from flexoc.solvers.integrators import IDAS, IntegrationFailure, Integrator
from flexoc.solvers.simulate import AUTO_EXPLICIT_MAX_NQ, kernel, simulate
from flexoc.solvers.simulator_options import SimulatorOptions

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "paper_single_link.yaml"
# the peer writes the paper's second-order (foreshortened) field by hand, so the side-by-side
# case is flexoc's second_order geometry; section 2b times the default exact geometry
OVERRIDES = {"joints.1.stiffness": 50.0, "links.1.modes.bending_y": 4, "geometry": "second_order"}
EXACT_CASES = (("exact geometry (the default), this case's 4 modes", {"joints.1.stiffness": 50.0,
                                                                      "links.1.modes.bending_y": 4}),
               ("exact geometry (the default), the shipped file (3 modes)", {}))
T_FINAL, DT_OUT, T_OFF = 10.0, 0.01, 2.0
TORQUE = [{"expression": "sin(pi*t)", "from": 0, "to": T_OFF}]
REF_TOL = (1e-12, 1e-14)
PEER_TOL = (1e-8, 1e-10)
TARGET_REALTIME, TARGET_PEER = 200.0, 10.0
TARGET_FIRST_CALL_6, TARGET_SECOND_6 = 60.0, 2.0
STUDY_RTOL = (1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10)
STUDY_ATOL_RATIO = (1e-1, 1e-2, 1e-3)
#: accuracy the defaults must reach on this case, with a margin of MARGIN (see section 3)
TIP_TARGET, ANGLE_TARGET, MARGIN = 1.5e-7, 1e-7, 2.0          # m (1e-6 of the 0.15 m peak), rad


def torque_np(t):
    return math.sin(math.pi * t) if 0.0 <= t <= T_OFF else 0.0


def best_of(fn, repeats):
    """(result of the fastest of ``repeats`` calls of fn(), its wall time in s)."""
    best, best_t = None, math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        dt = time.perf_counter() - t0
        if dt < best_t:
            best, best_t = out, dt
    return best, best_t


def load():
    return "load average {:.1f} / {:.1f} / {:.1f} on {} cores".format(*os.getloadavg(), os.cpu_count())


# ============================================================================ the peer
class NumpySingleLink:
    """One flexible joint (motor angle θm, reflected inertia Jm = n²J_r, spring k) driving
    one Euler–Bernoulli cantilever (link angle θ, n tip-normalised clamped-free modes δ),
    written by hand in numpy.

    A point at arc length η sits at (η − ½ δᵀX(η)δ, φ(η)ᵀδ) in the link frame, X_jk(η) =
    ∫₀^η φ_j' φ_k' dξ (foreshortening); with a = X(η)δ its velocity in the rotating frame is
    c = (−aᵀδ̇ − φᵀδ θ̇, φᵀδ̇ + (η − ½δᵀa) θ̇), and T = ½ Jm θ̇m² + ½ ∫ μ |c|² dη exactly.
    Lagrange's equations with c = J(q) q̇ give M = ∫ μ JᵀJ and h = ∫ μ (JᵀJ̇q̇ + J̇ᵀc − (∂c/∂q)ᵀc)
    + ∂V/∂q, here contracted with the modal integrals P0 = ∫μη², Pφ = ∫μφφᵀ, Pηφ = ∫μηφ,
    PηX = ∫μηX, PXφ = ∫μ X⊗φ, PXX = ∫μ X⊗X (64-point Gauss–Legendre; X(η) by a
    64-point rule on [0, η]); V = ½k(θm − θ)² + ½ δᵀ(EI ∫φ''φ''ᵀ)δ.
    """

    def __init__(self, L, mu, EI, k, Jm, n_modes, nodes=64):
        self.k, self.Jm, self.n = k, Jm, n_modes
        betas = [brentq(lambda b: np.cos(b) * np.cosh(b) + 1, (2 * i - 1) * np.pi / 2 - 0.5,
                        (2 * i - 1) * np.pi / 2 + 0.5, xtol=1e-15) for i in range(1, n_modes + 1)]

        def shapes(s):      # φ, dφ/dη, d²φ/dη² at s = η/L, one row per mode
            rows = []
            for b in betas:
                sg = (np.cosh(b) + np.cos(b)) / (np.sinh(b) + np.sin(b))
                tip = np.cosh(b) - np.cos(b) - sg * (np.sinh(b) - np.sin(b))
                z = b * s
                rows.append(((np.cosh(z) - np.cos(z) - sg * (np.sinh(z) - np.sin(z))) / tip,
                             (np.sinh(z) + np.sin(z) - sg * (np.cosh(z) - np.cos(z))) * b / L / tip,
                             (np.cosh(z) + np.cos(z) - sg * (np.sinh(z) + np.sin(z))) * (b / L) ** 2 / tip))
            return [np.array([r[i] for r in rows]) for i in range(3)]

        x, w = np.polynomial.legendre.leggauss(nodes)
        s = (x + 1) / 2
        eta, m = L * s, mu * w * L / 2
        phi, _, d2 = shapes(s)
        X = np.array([(lambda d1, sg=sg: (d1 * (w * sg * L / 2)) @ d1.T)(shapes(sg * s)[1]) for sg in s])
        self.P0 = m @ eta**2
        self.Pphi = (phi * m) @ phi.T
        self.Peta_phi = phi @ (m * eta)
        self.PetaX = np.einsum("g,gij->ij", m * eta, X)
        self.PXphi = np.einsum("g,gij,kg->ijk", m, X, phi)
        self.PXphi_j = self.PXphi.transpose(1, 0, 2).copy()
        self.PXX = np.einsum("g,gij,gkl->ijkl", m, X, X)
        self.Kd = EI * (d2 * (w * L / 2)) @ d2.T

    def mass_and_bias(self, q, v):
        """M(q) and h(q, v) for q = (θm, θ, δ), v = q̇ (SI)."""
        n = self.n
        om, d, dd = v[1], q[2:], v[2:]
        Pphi, PetaX, PXphi, PXX = self.Pphi, self.PetaX, self.PXphi, self.PXX
        XXd = PXX @ d                          # [i,j,k] = Σ_l PXX[i,j,k,l] d_l
        XXdd = XXd @ d                         # [i,j]   = Σ_kl PXX[i,j,k,l] d_k d_l
        A = d @ self.PXphi_j                   # [i,k] = Σ_j PXφ[i,j,k] d_j: ∫μ a_i φ_k
        B = d @ PXphi                          # [k,i] = Σ_j PXφ[j,k,i] d_j: ∫μ a_k φ_i
        Pd, PXd = Pphi @ d, PetaX @ d
        M = np.zeros((n + 2, n + 2))
        M[0, 0] = self.Jm
        M[1, 1] = self.P0 - d @ PXd + 0.25 * d @ XXdd @ d + d @ Pd
        M[1, 2:] = M[2:, 1] = A @ d + self.Peta_phi - 0.5 * d @ B
        M[2:, 2:] = d @ XXd.transpose(1, 0, 2) + Pphi
        spring = self.k * (q[0] - q[1])
        h = np.empty(n + 2)
        h[0] = spring
        h[1] = -spring + 2 * om * (Pd @ dd - PXd @ dd) + dd @ (dd @ PXphi) @ d + om * d @ XXdd @ dd
        h[2:] = (2 * om * (A - B.T) @ dd + ((PXX @ dd) @ dd) @ d
                 + om**2 * (PXd - 0.5 * XXdd @ d - Pd) + self.Kd @ d)
        return M, h

    def rhs(self, t, x):
        n = self.n + 2
        M, h = self.mass_and_bias(x[:n], x[n:])
        f = -h
        f[0] += torque_np(t)
        return np.concatenate([x[n:], np.linalg.solve(M, f)])


def peer_model(robot):
    lk, jt = robot.spec.links[0], robot.spec.joints[0]
    return NumpySingleLink(float(lk.length), float(lk.mass_per_length), float(lk.EIz), float(jt.stiffness),
                           float(jt.gear_ratio) ** 2 * float(jt.rotor_inertia), lk.n_bending_y)


def peer_run(model, grid, rtol, atol):
    """The peer: DOP853 on the numpy model; (q (K × nq), nfev, wall s)."""
    n = model.n + 2
    t0 = time.perf_counter()
    sol = solve_ivp(model.rhs, (0.0, grid[-1]), np.zeros(2 * n), method="DOP853", rtol=rtol, atol=atol, t_eval=grid)
    wall = time.perf_counter() - t0
    if not sol.success:
        raise RuntimeError(sol.message)
    return sol.y[:n].T, sol.nfev, wall


def tip_of(robot):
    """q (K × nq) -> tip deflection in the link's frame (K,), from flexoc's frames."""
    q = ca.SX.sym("q", robot.nq)
    fr = robot.functions["frames"](q=q)
    T0, T1 = fr["link1"], fr["link1_distal"]
    f = ca.Function("tip_y", [q], [(T0[:3, :3].T @ (T1[:3, 3] - T0[:3, 3]))[1]])
    return lambda Q: np.array(f.map(Q.shape[0])(Q.T)).ravel()


# ============================================================================ candidates
class CVODESAdams(Integrator):
    """Candidate back-end: CVODES with Adams–Moulton (orders 1–12) and functional
    iteration, no Jacobian — SUNDIALS' non-stiff method, on the explicit ODE."""

    name = "cvodes-adams"
    form = "ode"
    description = "CVODES Adams-Moulton, functional iteration"

    def __init__(self, system, grid, **kw):
        super().__init__(system, grid, **kw)
        s = system
        opts = {"abstol": self.atol, "reltol": self.rtol, "max_num_steps": self.max_num_steps,
                "linear_multistep_method": "adams", "nonlinear_solver_iteration": "functional"}
        self._F = ca.integrator("adams", "cvodes", {"t": s.t, "x": s.x, "p": s.p, "ode": s.explicit}, 0.0,
                                list(self.grid[1:]), opts)

    def _run(self, x0, z0, p):
        try:
            res = self._F(x0=x0, p=p)
        except RuntimeError as exc:
            raise IntegrationFailure(str(exc).strip().splitlines()[-1][:200]) from None
        st = self._F.stats()
        return np.array(res["xf"]), {"steps": st["nsteps"], "residual_evals": st["nfevals"]}


class CasadiDOP853(Integrator):
    """Candidate back-end: Dormand–Prince 8(5,3) (scipy's DOP853 coefficients, its error
    norm and step control), one step — twelve stages, the FSAL stage and both error
    estimates — as one CasADi Function around the compiled forward-dynamics kernel; the
    adaptive loop in Python, steps ending on the output times. Its evaluations times the
    cost of one evaluation in C bound what a loop in C could reach."""

    name = "dop853-casadi"
    form = "ode"
    description = "Dormand-Prince 8(5,3), step as a CasADi graph"

    def __init__(self, system, grid, **kw):
        super().__init__(system, grid, **kw)
        s = system
        f = ca.Function("f", [s.t, s.x, s.p], [s.explicit])
        t, x, p, h, k0 = (ca.MX.sym(n, m) for n, m in (("t", 1), ("x", s.nx), ("p", s.p.numel()), ("h", 1),
                                                         ("k0", s.nx)))
        A, B, C = DOP853.A, DOP853.B, DOP853.C
        K = [k0]
        for i in range(1, DOP853.n_stages):
            K.append(f(t + C[i] * h, x + h * sum(A[i, j] * K[j] for j in range(i) if A[i, j] != 0), p))
        x_new = x + h * sum(B[i] * K[i] for i in range(DOP853.n_stages))
        K.append(f(t + h, x_new, p))
        e5 = sum(DOP853.E5[i] * K[i] for i in range(len(K)) if DOP853.E5[i] != 0)
        e3 = sum(DOP853.E3[i] * K[i] for i in range(len(K)) if DOP853.E3[i] != 0)
        self.f, self.step = f, ca.Function("dop853_step", [t, x, p, h, k0], [x_new, K[-1], e5, e3])

    def _run(self, x0, z0, p):
        x, k = x0, np.array(self.f(0.0, x0, p)).ravel()
        t, h, steps, evals, out = 0.0, 1e-4, 0, 1, []
        for target in self.grid[1:]:
            while t < target - 1e-13:
                hh = min(h, target - t)
                xn, kn, e5, e3 = (np.array(o).ravel() for o in self.step(t, x, p, hh, k))
                evals += DOP853.n_stages
                scale = self.atol + np.maximum(np.abs(x), np.abs(xn)) * self.rtol
                n5, n3 = np.sum((e5 / scale) ** 2), np.sum((e3 / scale) ** 2)
                err = 0.0 if n5 == 0 else hh * n5 / np.sqrt((n5 + 0.01 * n3) * len(scale))
                factor = 10.0 if err == 0 else min(10.0, max(0.2, 0.9 * err ** (-1 / 8)))
                if err <= 1.0:
                    t, x, k, steps = t + hh, xn, kn, steps + 1
                    if hh == h:
                        h *= factor
                else:
                    h = hh * factor
                if steps > self.max_num_steps or not np.all(np.isfinite(xn)):
                    raise IntegrationFailure(f"no progress at t = {t:.6g} s")
            out.append(x)
        return np.array(out).T, {"steps": steps, "residual_evals": evals}


def _timed(fn):
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


# ============================================================================ flexoc runs
def run_flexoc(robot, repeats=1, **kw):
    """simulate() on the case; (trajectory of the fastest call, its whole-call wall time)."""
    def call():
        tr = simulate(robot, T_FINAL, torque=TORQUE, dt_out=DT_OUT, **kw)
        if not tr.success:
            raise RuntimeError(tr.message)
        return tr
    return best_of(call, repeats)


class Errors:
    """max |Δ| of the tip deflection (m) and of the motor and link angles (rad) against the reference."""

    def __init__(self, q_ref, tip, robot=None):
        self.q_ref, self.tip, self.robot = q_ref, tip, robot
        self.y_ref = tip(q_ref)

    def of(self, q):
        return float(np.max(np.abs(self.tip(q) - self.y_ref))), float(np.max(np.abs(q[:, :2] - self.q_ref[:, :2])))


def row(label, wall, steps, evals, err, note=""):
    tip, ang = err
    return (f"{label:<46s} {wall:9.4f} {T_FINAL / wall:8.0f} {steps:>7} {evals:>8} {tip:10.2e} {ang:10.2e}  {note}")


HEADER = (f"{'':<46s} {'wall [s]':>9s} {'× real':>8s} {'steps':>7s} {'f-evals':>8s} {'tip [m]':>10s}"
          f" {'angle [rad]':>10s}")


# ============================================================================ sections
def section_reference(robot, peer, grid):
    print("1. Reference: IDAS rtol 1e-12, atol 1e-14 (compiled kernels)")
    ref, wall = run_flexoc(robot, integrator="idas", rtol=REF_TOL[0], atol=REF_TOL[1])
    errors = Errors(ref.q, tip_of(robot), robot)
    cv, _ = run_flexoc(robot, rtol=REF_TOL[0], atol=REF_TOL[1], integrator="cvodes")
    q_peer, nfev, pwall = peer_run(peer, grid, 1e-12, 1e-14)
    rng = np.random.default_rng(1)
    dev = []
    for _ in range(5):
        q = rng.normal(size=robot.nq) * np.r_[1, 1, 0.1, 0.02, 0.005, 0.001][:robot.nq]
        v = rng.normal(size=robot.nq)
        M, h = peer.mass_and_bias(q, v)
        dev.append(max(np.max(np.abs(M - robot.mass_matrix(q))) / np.max(np.abs(M)),
                       np.max(np.abs(h - robot.bias(q, v).ravel())) / np.max(np.abs(h))))
    print(f"   peak tip deflection {np.max(np.abs(errors.y_ref)):.6f} m; reference {wall:.2f} s, "
          f"{ref.stats['steps']} steps")
    print(f"   CVODES at the same tolerances differs by {errors.of(cv.q)[0]:.1e} m (tip), {errors.of(cv.q)[1]:.1e} rad")
    print(f"   peer: numpy M, h equal flexoc's to {max(dev):.1e} (relative, 5 random states); "
          f"numpy + DOP853 rtol 1e-12 ({pwall:.1f} s, {nfev} evaluations) differs by {errors.of(q_peer)[0]:.1e} m, "
          f"{errors.of(q_peer)[1]:.1e} rad: the same model\n")
    return errors


def section_default(robot, peer, grid, errors, R):
    print("2. The default call, cache warm (compiled kernels loaded, graphs built by a first call)")
    d = SimulatorOptions()
    print(f"   defaults: integrator={d.integrator} (DOP853 up to {AUTO_EXPLICIT_MAX_NQ} coordinates, IDAS if stiff), "
          f"tolerances per back-end: DOP853 rtol {FlexocDOP853.default_rtol:g}/atol {FlexocDOP853.default_atol:g}, "
          f"IDAS {IDAS.default_rtol:g}/{IDAS.default_atol:g}; compiled={d.compiled}")
    run_flexoc(robot)
    print("   " + HEADER)
    out = {}
    for label, kw in (("flexoc simulate() default", {}),
                      ("  integrator='idas' (its defaults)", {"integrator": "idas"}),
                      ("  same, compiled=False (CasADi VM)", {"integrator": "idas", "compiled": False}),
                      ("  integrator='cvodes'", {"integrator": "cvodes"}),
                      ("  the former default: IDAS rtol 1e-8, atol 1e-9", {"integrator": "idas", "rtol": 1e-8,
                                                                         "atol": 1e-9})):
        tr, wall = run_flexoc(robot, R, **kw)
        out[label] = (tr, wall)
        s = tr.stats
        print("   " + row(label, wall, s["steps"], s["residual_evals"], errors.of(tr.q),
                          f"{s['integrator']} {s['rtol']:g}/{s['atol']:g}: integration {s['wall_time']:.4f} s, "
                          f"outputs {s['output_time'] * 1e3:.1f} ms"))
    (q_peer, nfev, _), pwall = best_of(lambda: peer_run(peer, grid, *PEER_TOL), max(1, R - 1))
    print("   " + row("peer: numpy + scipy DOP853 rtol 1e-8", pwall, "-", nfev, errors.of(q_peer), "atol 1e-10"))
    wall = out["flexoc simulate() default"][1]
    print(f"   → default: {T_FINAL / wall:.0f}× real time, {pwall / wall:.1f}× faster than the peer\n")
    return wall, pwall, out


def section_exact(R):
    """The default link model (exact geometry): speed of the default call, and its error
    against its own tight reference. Returns the wall time of the shipped file's."""
    print("2b. The default call on the default link model (exact geometry), cache warm")
    print("   " + HEADER)
    wall = None
    for label, over in EXACT_CASES:
        robot = flexoc.load_robot(CONFIG, overrides=over or None)
        ref, _ = run_flexoc(robot, integrator="idas", rtol=REF_TOL[0], atol=REF_TOL[1])
        errs = Errors(ref.q, tip_of(robot))
        run_flexoc(robot)
        tr, wall = run_flexoc(robot, R)
        s = tr.stats
        print("   " + row(label, wall, s["steps"], s["residual_evals"], errs.of(tr.q), f"nq = {robot.nq}"))
    print(f"   → the shipped file by default: {T_FINAL / wall:.0f}× real time\n")
    return wall


def section_study(robot, peer, grid, errors, R, quick):
    print("3. Tolerance study (IDAS, compiled): error of each setting against the reference; DOP853's in 3b")
    print(f"   {'rtol':>7s} {'atol':>7s} {'steps':>7s} {'wall [s]':>9s} {'tip [m]':>10s} {'% peak':>8s}"
          f" {'angle [rad]':>11s}")
    peak = float(np.max(np.abs(errors.y_ref)))
    table = []
    rtols = STUDY_RTOL[1:-1] if quick else STUDY_RTOL
    for rtol in rtols:
        for ratio in STUDY_ATOL_RATIO:
            atol = rtol * ratio
            tr, wall = run_flexoc(robot, R, integrator="idas", rtol=rtol, atol=atol)
            tip, ang = errors.of(tr.q)
            table.append({"rtol": rtol, "atol": atol, "steps": tr.stats["steps"], "wall": wall, "tip": tip,
                          "angle": ang})
            mark = "  ← default" if (rtol, atol) == (IDAS.default_rtol, IDAS.default_atol) else ""
            print(f"   {rtol:7.0e} {atol:7.0e} {tr.stats['steps']:7d} {wall:9.4f} {tip:10.2e} {100 * tip / peak:8.5f}"
                  f" {ang:11.2e}{mark}")
    ok = [r for r in table if r["tip"] <= TIP_TARGET / MARGIN and r["angle"] <= ANGLE_TARGET / MARGIN]
    best = min(ok, key=lambda r: r["steps"]) if ok else None
    print(f"   target: tip error ≤ {TIP_TARGET:g} m (1e-6 of the peak) and angle error ≤ {ANGLE_TARGET:g} rad, with "
          f"a margin of {MARGIN:g}; "
          + (f"fewest steps: rtol {best['rtol']:g}, atol {best['atol']:g} ({best['steps']} steps)" if best
             else "no setting reaches it"))
    print("   peer, numpy + DOP853 at the same rtol (atol = rtol/100):")
    for rtol in (1e-6, 1e-7, 1e-8, 1e-9):
        q_peer, nfev, pwall = peer_run(peer, grid, rtol, rtol * 1e-2)
        tip, ang = errors.of(q_peer)
        print(f"   {rtol:7.0e} {rtol * 1e-2:7.0e} {'-':>7s} {pwall:9.4f} {tip:10.2e} {100 * tip / peak:8.5f}"
              f" {ang:11.2e}  ({nfev} evaluations)")
    print()
    return table


DOP853_STUDY = ((1e-6, 1e-7), (1e-6, 1e-8), (1e-7, 1e-8), (1e-7, 1e-9), (1e-8, 1e-9), (1e-8, 1e-10))
#: output steps (s) the DOP853 defaults must hold at: it ends a step on every output time,
#: so a coarse grid lets its steps grow (and its error with them)
STUDY_DT_OUT = (0.01, 0.5)


def section_study_dop853(errors, R):
    """DOP853's defaults: the setting with the fewest steps on the side-by-side case that
    meets the accuracy target there and on the shipped file (exact geometry, 3 modes) at
    output steps of 0.01 and 0.5 s."""
    print("3b. Tolerance study, DOP853: the side-by-side case, and the shipped file at output steps "
          + " and ".join(f"{dt:g}" for dt in STUDY_DT_OUT) + " s (worst of the two)")
    shipped = flexoc.load_robot(CONFIG)
    refs = {}
    for dt in STUDY_DT_OUT:
        ref = simulate(shipped, T_FINAL, torque=TORQUE, dt_out=dt, integrator="idas", rtol=REF_TOL[0], atol=REF_TOL[1])
        refs[dt] = (Errors(ref.q, tip_of(shipped)), ref)
    print(f"   {'rtol':>7s} {'atol':>7s} {'steps':>7s} {'wall [s]':>9s} {'tip [m]':>10s} {'angle [rad]':>11s}"
          f" {'shipped tip':>12s} {'angle':>9s}")
    rows = []
    for rtol, atol in DOP853_STUDY:
        tr, wall = run_flexoc(errors.robot, R, integrator="dop853", rtol=rtol, atol=atol)
        tip, ang = errors.of(tr.q)
        worst = [0.0, 0.0]
        for dt, (errs, _) in refs.items():
            other = simulate(shipped, T_FINAL, torque=TORQUE, dt_out=dt, integrator="dop853", rtol=rtol, atol=atol)
            worst = np.maximum(worst, errs.of(other.q))
        ok = max(tip, worst[0]) <= TIP_TARGET / MARGIN and max(ang, worst[1]) <= ANGLE_TARGET / MARGIN
        rows.append({"rtol": rtol, "atol": atol, "steps": tr.stats["steps"], "ok": ok})
        mark = "  ← default" if (rtol, atol) == (FlexocDOP853.default_rtol, FlexocDOP853.default_atol) else ""
        print(f"   {rtol:7.0e} {atol:7.0e} {tr.stats['steps']:7d} {wall:9.4f} {tip:10.2e} {ang:11.2e} {worst[0]:12.2e}"
              f" {worst[1]:9.2e}  {'meets the target' if ok else ''}{mark}")
    good = [r for r in rows if r["ok"]]
    best = min(good, key=lambda r: r["steps"]) if good else None
    print("   fewest steps within the target everywhere: "
          + (f"rtol {best['rtol']:g}, atol {best['atol']:g}" if best else "none") + "\n")


class _ScaledIDAS(Integrator):
    """IDAS with per-state atol: velocities' atol × max(1, ω_i), ω_i = √(K_ii/M_ii) of
    their coordinate at q0 (a velocity error e gives a position error e/ω)."""

    name = "idas-scaled"
    form = "dae"
    scale = None

    def __init__(self, system, grid, **kw):
        from flexoc.solvers.integrators import ALGEBRAIC_ATOL

        super().__init__(system, grid, **kw)
        s = system
        atol = list(self.atol * np.r_[np.ones(s.nx - len(self.scale)), self.scale]) + [ALGEBRAIC_ATOL] * s.nz
        opts = {"abstol": self.atol, "reltol": self.rtol, "max_num_steps": self.max_num_steps, "calc_ic": True,
                "suppress_algebraic": True, "abstolv": atol}
        self._F = ca.integrator("idas_scaled", "idas", {k: getattr(s, k) for k in ("t", "x", "z", "p", "ode", "alg")},
                                0.0, list(self.grid[1:]), opts)

    def _run(self, x0, z0, p):
        try:
            res = self._F(x0=x0, z0=z0, p=p)
        except RuntimeError as exc:
            raise IntegrationFailure(str(exc).strip().splitlines()[-1][:200]) from None
        return np.array(res["xf"]), {"steps": self._F.stats()["nsteps"]}


def section_scaling(robot, errors, R, table):
    print("4. Per-state atol scaling (velocity atol × ω of its coordinate), IDAS, against the plain rows of 3")
    q0 = robot.q0()
    K = np.array(robot.functions["stiffness"](q0, robot.p0)[0])
    om = np.sqrt(np.maximum(np.diag(K) / np.diag(robot.mass_matrix(q0)), 0.0))
    _ScaledIDAS.scale = np.maximum(om, 1.0)
    print(f"   ω_i = {np.array2string(om, precision=1)} rad/s")
    for rtol, atol in ((1e-7, 1e-9), (1e-8, 1e-9), (1e-8, 1e-10), (1e-9, 1e-11)):
        tr, wall = run_flexoc(robot, R, rtol=rtol, atol=atol, integrator=_ScaledIDAS)
        tip, ang = errors.of(tr.q)
        plain = min((r for r in table if r["tip"] <= tip and r["angle"] <= ang), key=lambda r: r["steps"], default=None)
        same = (f"plain IDAS with both errors as small: rtol {plain['rtol']:g}/atol {plain['atol']:g}, "
                f"{plain['steps']} steps" if plain else "no plain row as accurate")
        print(f"   scaled rtol {rtol:g} atol {atol:g}: {tr.stats['steps']} steps, {wall:.4f} s, tip {tip:.2e} m, "
              f"angle {ang:.2e} rad; {same}")
    print("   peer: n/a (DOP853's error norm is scipy's, one atol)\n")


def section_explicit(robot, peer, grid, errors, R, table, quick):
    print("5. Explicit high-order integrators (the problem is not stiff) against IDAS at equal accuracy")
    fd = kernel(robot, "accelerations", tuple(range(robot.nq)), derivatives=False, compiled=True)
    fd_us = per_eval_us(fd, [np.zeros((robot.nq, 1)), np.zeros((robot.nq, 1)), np.zeros((robot.nu, 1)),
                             np.zeros((len(robot.p0), 1))])
    print(f"   one evaluation of the compiled forward dynamics: {fd_us:.2f} µs (batched, no call overhead)")
    print("   " + HEADER)
    found = []
    cands = [("dop853", rt) for rt in (1e-5, 1e-6, 1e-7, 1e-8, 1e-9)] + [(CVODESAdams, rt) for rt in (1e-6, 1e-7)]
    if not quick:
        cands.append((CasadiDOP853, 1e-7))
    for cls, rtol in cands:
        name = cls if isinstance(cls, str) else cls.name
        tr, wall = run_flexoc(robot, 1 if cls is CasadiDOP853 else R, integrator=cls, rtol=rtol, atol=rtol * 1e-2)
        tip, ang = errors.of(tr.q)
        bdf = min((r for r in table if r["tip"] <= tip and r["angle"] <= ang), key=lambda r: r["wall"], default=None)
        note = f"evaluations alone {tr.stats['residual_evals'] * fd_us * 1e-6:.4f} s; "
        note += (f"IDAS as accurate: rtol {bdf['rtol']:g}/atol {bdf['atol']:g}, {bdf['wall']:.4f} s"
                 + (f" → {bdf['wall'] / wall:.1f}× faster" if wall < bdf["wall"] else "") if bdf
                 else "no IDAS row of section 3 as accurate")
        label = f"{name} rtol {rtol:g}" + (" (loop in Python)" if cls is CasadiDOP853 else "")
        print("   " + row(label, wall, tr.stats["steps"], tr.stats["residual_evals"], (tip, ang), note))
        found.append((name, rtol, wall, bdf, tip))
    for rtol in (1e-6, 1e-8):
        q_peer, nfev, pwall = peer_run(peer, grid, rtol, rtol * 1e-2)
        print("   " + row(f"peer: numpy + DOP853 rtol {rtol:g}", pwall, "-", nfev, errors.of(q_peer)))
    wins = [f for f in found if f[3] is None or f[2] < f[3]["wall"]]
    for name in dict.fromkeys(f[0] for f in found):
        mine = [f for f in found if f[0] == name]
        won = [f for f in mine if f in wins]
        print(f"   → {name}: " + (f"faster than IDAS at equal accuracy in {len(won)} of {len(mine)} settings"
                                  if won else "never faster than IDAS at equal accuracy"))
    print("   (a setting no IDAS row matches is counted a win: IDAS does not reach that accuracy in the study)\n")
    return wins


def per_eval_us(fn, args, K=2000):
    """µs per evaluation of ``fn`` mapped over K copies of random arguments shaped like ``args``."""
    rng = np.random.default_rng(0)
    big = [rng.normal(scale=0.1, size=(a.shape[0], K)) for a in args]
    fm = fn.map(K)
    fm(*big)
    return min(_timed(lambda: fm(*big)) for _ in range(5)) / K * 1e6


def section_fixed_costs(robot, peer_factory, errors, R):
    print("6. Fixed costs")
    fns = {"inverse_dynamics + Jacobian": (robot.functions["inverse_dynamics"], "jacobian"),
           "forward_dynamics": (robot.functions["forward_dynamics"], None)}
    vm = {k: per_eval_us(f, [np.zeros((f.size1_in(i), 1)) for i in range(f.n_in())]) for k, (f, _) in fns.items()}
    print("   compilation per optimisation level (fresh folder; µs per evaluation of the function, batched):")
    with tempfile.TemporaryDirectory() as tmp:
        for opt in ("-O0", "-O1", "-O2"):
            parts = []
            for k, (f, deriv) in fns.items():
                before = codegen.STATS["compile_time"]
                g = codegen.compile_function(f, Path(tmp) / opt, (opt, *codegen.BASE_FLAGS), derivatives=deriv,
                                             quiet=True)
                us = per_eval_us(g, [np.zeros((f.size1_in(i), 1)) for i in range(f.n_in())])
                parts.append(f"{k}: gcc {codegen.STATS['compile_time'] - before:.2f} s, {us:.2f} µs (VM {vm[k]:.1f})")
            print(f"     {opt}: " + "; ".join(parts))
        f = robot.functions["inverse_dynamics"]
        t_key = min(_timed(lambda: hashlib.sha256(f.serialize().encode()).hexdigest()) for _ in range(5))

        def generate():
            cg = ca.CodeGenerator("keytest.c", {"with_header": False})
            cg.add(f)
            cg.add(f.jacobian())
            cg.generate(tmp + os.sep)
        t_gen = min(_timed(generate) for _ in range(3))
    print(f"     chosen: {codegen.optimisation_flags(5000)[0]} up to {codegen.O1_LIMIT} instructions, else -O0 "
          "(see flexoc.model.codegen)")
    print(f"   cache key: serialize + SHA-256 {t_key * 1e3:.1f} ms; generating the C code (the former key) "
          f"{t_gen * 1e3:.1f} ms")
    fresh = flexoc.load_robot(CONFIG, overrides=OVERRIDES)
    a = simulate(fresh, T_FINAL, torque=TORQUE, dt_out=DT_OUT)
    t0 = time.perf_counter()
    b = simulate(fresh, T_FINAL, torque=TORQUE, dt_out=DT_OUT)
    call2 = time.perf_counter() - t0
    sa, sb = a.stats, b.stats
    print(f"   first call on a new Robot (libraries on disk): graphs and kernels {sa['setup_time']:.3f} s, integrator "
          f"{sa['build_time'] * 1e3:.1f} ms; second call: {sb['setup_time'] * 1e3:.2f} ms and "
          f"{sb['build_time'] * 1e3:.2f} ms (whole call {call2:.4f} s)")
    t_peer = _timed(peer_factory)
    print(f"   peer: building the numpy model (modal integrals) {t_peer:.3f} s, once; nothing to compile")
    one, w1 = run_flexoc(robot, R)
    saved = integration.PROGRESS_MIN_WALL
    integration.PROGRESS_MIN_WALL = 0.0
    try:
        with contextlib.redirect_stderr(io.StringIO()):
            chunked, w20 = run_flexoc(robot, R, progress=True)
    finally:
        integration.PROGRESS_MIN_WALL = saved
    print(f"   restarts: one integrator call {one.stats['steps']} steps, {w1:.4f} s; in {chunked.stats['runs']} "
          f"pieces (a progress bar) {chunked.stats['steps']} steps, {w20:.4f} s, errors {errors.of(one.q)[0]:.1e} / "
          f"{errors.of(chunked.q)[0]:.1e} m → pieces only with progress=True for runs over "
          f"{integration.PROGRESS_MIN_WALL:g} s, and to date a failure")
    vmrun, _ = run_flexoc(robot, 1, integrator="idas", compiled=False)
    print(f"   output sampling of {len(one.t)} points: compiled {one.stats['output_time'] * 1e3:.2f} ms, "
          f"CasADi VM {vmrun.stats['output_time'] * 1e3:.2f} ms; peer: t_eval inside solve_ivp\n")


SIX = r"""
import json, sys, time
t0 = time.perf_counter()
import flexoc
from flexoc.model import codegen
from flexoc.model.examples import spatial_chain
t_import = time.perf_counter() - t0
robot = flexoc.load_robot(spatial_chain(6, bending_modes=2, flexible_joints=True, seed=3))
t_load = time.perf_counter() - t0 - t_import
tr = flexoc.simulate(robot, 0.5, dt_out=0.01)
s = tr.stats
print(json.dumps({"import": t_import, "load": t_load, "setup": s["setup_time"], "build": s["build_time"],
                  "wall": s["wall_time"], "steps": s["steps"], "compile": codegen.STATS["compile_time"],
                  "compiled": codegen.STATS["compiled"], "total": time.perf_counter() - t0, "ok": tr.success}))
"""


def section_six_links():
    import json

    print("7. 6-link robot, 2 bending modes per plane and link, flexible joints (nq = 36): 0.5 s under gravity")
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "FLEXOC_CACHE_DIR": tmp, "PYTHONPATH": str(ROOT)}
        res = []
        for _ in range(2):
            out = subprocess.run([sys.executable, "-c", SIX], env=env, capture_output=True, text=True)
            if out.returncode != 0:
                print(f"   failed: {out.stderr[-500:]}")
                return None
            res.append(json.loads(out.stdout))
    for name, r in zip(("first process (nothing cached)", "second process"), res):
        first_step = r["load"] + r["setup"] + r["build"]
        print(f"   {name}: import {r['import']:.2f} s, robot {r['load']:.2f} s, graphs and kernels {r['setup']:.2f} s "
              f"(gcc {r['compile']:.1f} s, {r['compiled']} libraries), integrator {r['build']:.2f} s → first step "
              f"{first_step:.2f} s after import; integration {r['wall']:.2f} s ({r['steps']} steps); process "
              f"{r['total']:.2f} s")
    print("   peer: none written for 6 links\n")
    return res


def section_cli():
    print("8. flexoc run problems/paper_single_link_stiffness.yaml, twice, each in a new process (fresh cache)")
    walls = []
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "FLEXOC_CACHE_DIR": str(Path(tmp) / "cache"), "PYTHONPATH": str(ROOT)}
        for k in (1, 2):
            t0 = time.perf_counter()
            out = subprocess.run([sys.executable, "-m", "flexoc.cli", "run", str(ROOT / "problems" /
                                  "paper_single_link_stiffness.yaml"), "--out", str(Path(tmp) / f"o{k}"), "--quiet"],
                                 env=env, capture_output=True, text=True)
            walls.append((time.perf_counter() - t0, out.stderr.count("flexoc: compiling"), out.returncode))
    for k, (w, n, rc) in enumerate(walls, start=1):
        print(f"   run {k}: {w:.2f} s, {n} libraries compiled, exit {rc}")
    print("   peer: n/a (no problem files)\n")
    return walls


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="repeats of each timed run (best is reported)")
    ap.add_argument("--quick", action="store_true", help="fewer study rows and candidates")
    ap.add_argument("--exudyn", action="store_true", help="add the Exudyn (ANCF) comparison (minutes)")
    args = ap.parse_args(argv)
    T_start = time.perf_counter()
    R = args.repeats
    robot = flexoc.load_robot(CONFIG, overrides=OVERRIDES)
    peer = peer_model(robot)
    grid = integration.time_grid(T_FINAL, dt_out=DT_OUT)
    print(f"flexoc {flexoc.__version__}, CasADi {ca.__version__}, Python {sys.version.split()[0]}, "
          f"compiler {codegen.find_c_compiler()}; {load()}")
    print(f"robot: {robot}; natural frequencies (Hz): " + ", ".join(f"{f:.3g}" for f in robot.natural_frequencies()))
    print(f"case: {T_FINAL:g} s, τ = sin(πt) N·m for t ≤ {T_OFF:g} s then 0, output every {DT_OUT} s; best of {R}\n")
    errors = section_reference(robot, peer, grid)
    wall, pwall, _ = section_default(robot, peer, grid, errors, R)
    exact_wall = section_exact(R)
    table = section_study(robot, peer, grid, errors, R, args.quick)
    section_study_dop853(errors, R)
    section_scaling(robot, errors, R, table)
    section_explicit(robot, peer, grid, errors, R, table, args.quick)
    section_fixed_costs(robot, lambda: peer_model(robot), errors, R)
    six = section_six_links()
    cli = section_cli()
    if args.exudyn:
        section_exudyn(robot, errors, table, R)
    print(f"9. Targets ({load()}):")
    tr = run_flexoc(robot)[0]
    tip, ang = errors.of(tr.q)
    checks = [(T_FINAL / exact_wall >= TARGET_REALTIME, f"default simulate of the shipped single link (exact "
               f"geometry) ≥ {TARGET_REALTIME:g}× real time: {T_FINAL / exact_wall:.0f}× ({exact_wall:.4f} s)"),
              (T_FINAL / wall >= TARGET_REALTIME, f"the side-by-side case (second-order field, 4 modes) ≥ "
               f"{TARGET_REALTIME:g}× real time: {T_FINAL / wall:.0f}× ({wall:.4f} s for {T_FINAL:g} s; tip error "
               f"{tip:.1e} m, angle {ang:.1e} rad)"),
              (pwall / wall >= TARGET_PEER, f"≥ {TARGET_PEER:g}× faster than the same model in numpy + DOP853 (rtol "
               f"1e-8): {pwall / wall:.1f}× ({pwall:.3f} s)"),
              (tip <= TIP_TARGET / MARGIN and ang <= ANGLE_TARGET / MARGIN, f"defaults ({tr.stats['integrator']} rtol "
               f"{tr.stats['rtol']:g}/atol {tr.stats['atol']:g}) within the accuracy target ({TIP_TARGET:g} m, "
               f"{ANGLE_TARGET:g} rad, margin {MARGIN:g}): tip {tip:.1e} m, angle {ang:.1e} rad")]
    if six:
        first = six[0]["load"] + six[0]["setup"] + six[0]["build"]
        second = six[1]["load"] + six[1]["setup"] + six[1]["build"]
        checks += [(first <= TARGET_FIRST_CALL_6, f"6-link first compiled call ≤ {TARGET_FIRST_CALL_6:g} s to the "
                    f"first step: {first:.1f} s (whole process {six[0]['total']:.1f} s)"),
                   (second <= TARGET_SECOND_6, f"6-link second process ≤ {TARGET_SECOND_6:g} s to the first step: "
                    f"{second:.2f} s after import (import {six[1]['import']:.2f} s, process {six[1]['total']:.2f} s)")]
    checks.append((cli[1][1] == 0 and cli[1][2] == 0, f"flexoc run a second time pays no compilation: "
                   f"{cli[1][1]} libraries compiled ({cli[0][1]} the first time)"))
    for ok, text in checks:
        print(f"   [{'met' if ok else 'NOT met'}] {text}")
    print(f"\ntotal benchmark time: {time.perf_counter() - T_start:.0f} s")


# ============================================================================ Exudyn (--exudyn)
N_ELEMENTS = 16
EXU_NEWTON_ATOL = 1e-6
EXU_STEPS = (0.04, 0.02, 0.01, 0.005, 0.0025, 0.00125, 0.000625)
LINEAR_CHECK_STEP = 0.001
EA_REDUCED = 0.01           # axial stiffness factor of Exudyn's cheaper variant
USED = {}                   # what the Exudyn model ended up using, for the report
CONVERGED = 0.01            # step halving stops when the change is below 1 % of the peak


def import_exudyn():
    sys.exudynFast = True          # Exudyn's build without range checks (falls back if no AVX2)
    with contextlib.redirect_stdout(io.StringIO()), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import exudyn as exu
    return exu


def exudyn_model(exu, robot, h, amplitude=1.0, ea_factor=1.0, newton_atol=EXU_NEWTON_ATOL):
    """The robot in Exudyn; returns (mbs, settings, sensors, keep-alive list)."""
    import exudyn.itemInterface as ei

    joint, link = robot.spec.joints[0], robot.spec.links[0]
    if joint.mass or link.tip_mass:
        raise RuntimeError("the Exudyn model has no joint or tip mass")
    L, mu, EI, EA = float(link.length), float(link.mass_per_length), float(link.EIz), float(link.EA) * ea_factor
    Jm = float(joint.gear_ratio) ** 2 * float(joint.rotor_inertia)
    keep = []
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    keep.append(SC)
    nG = mbs.AddNode(ei.NodePointGround(referenceCoordinates=[0, 0, 0]))
    mG = mbs.AddMarker(ei.MarkerNodeCoordinate(nodeNumber=nG, coordinate=0))
    # motor rotor: one rotation coordinate with the reflected inertia n² J_r, driven by τ(t)
    nR = mbs.AddNode(ei.NodeGenericODE2(referenceCoordinates=[0], initialCoordinates=[0], initialCoordinates_t=[0],
                                        numberOfODE2Coordinates=1))
    mbs.AddObject(ei.ObjectRotationalMass1D(inertia=Jm, nodeNumber=nR))
    mR = mbs.AddMarker(ei.MarkerNodeCoordinate(nodeNumber=nR, coordinate=0))
    try:        # symbolic (C++) user function; the Python one is the fallback
        from exudyn.advancedUtilities import CreateSymbolicUserFunction
        esym = exu.symbolic

        def tq_sym(mbs, t, load):
            return esym.IfThenElse(t <= T_OFF, amplitude * esym.sin(math.pi * t), esym.Real(0.0))

        uf = CreateSymbolicUserFunction(mbs, tq_sym, "loadUserFunction", itemTypeName="LoadCoordinate")
        keep.append(uf)
        USED["torque"] = "symbolic (C++) user function"
    except Exception:     # noqa: BLE001 - any failure of the experimental symbolic path
        def uf(mbs, t, load):
            return amplitude * torque_np(t)
        USED["torque"] = "Python user function (symbolic one failed)"
    mbs.AddLoad(ei.LoadCoordinate(markerNumber=mR, load=0.0, loadUserFunction=uf))
    # hub: no inertia, pinned at the origin (so its mass does not enter), its angle tied to
    # the rotor by the joint spring
    nH = mbs.AddNode(ei.NodeRigidBody2D(referenceCoordinates=[0, 0, 0]))
    oH = mbs.AddObject(ei.ObjectRigidBody2D(mass=1.0, inertia=0.0, nodeNumber=nH))
    for c in (0, 1):
        m = mbs.AddMarker(ei.MarkerNodeCoordinate(nodeNumber=nH, coordinate=c))
        mbs.AddObject(ei.ObjectConnectorCoordinate(markerNumbers=[mG, m]))
    mHphi = mbs.AddMarker(ei.MarkerNodeCoordinate(nodeNumber=nH, coordinate=2))
    mbs.AddObject(ei.ObjectConnectorCoordinateSpringDamper(markerNumbers=[mR, mHphi], stiffness=float(joint.stiffness),
                                                           damping=float(joint.damping)))
    # the link: ANCF cable along x, clamped to the hub (position and rotation about z)
    nodes = [mbs.AddNode(ei.NodePoint2DSlope1(referenceCoordinates=[L * i / N_ELEMENTS, 0, 1, 0]))
             for i in range(N_ELEMENTS + 1)]
    els = [mbs.AddObject(ei.ObjectANCFCable2D(length=L / N_ELEMENTS, massPerLength=mu, bendingStiffness=EI,
                                              axialStiffness=EA, nodeNumbers=[nodes[i], nodes[i + 1]]))
           for i in range(N_ELEMENTS)]
    mHr = mbs.AddMarker(ei.MarkerBodyRigid(bodyNumber=oH, localPosition=[0, 0, 0]))
    mCr = mbs.AddMarker(ei.MarkerBodyRigid(bodyNumber=els[0], localPosition=[0, 0, 0]))
    mbs.AddObject(ei.ObjectJointGeneric(markerNumbers=[mHr, mCr], constrainedAxes=[1, 1, 0, 0, 0, 1]))
    Pos, Coord = exu.OutputVariableType.Position, exu.OutputVariableType.Coordinates
    sensors = {"tip": mbs.AddSensor(ei.SensorNode(nodeNumber=nodes[-1], storeInternal=True, outputVariableType=Pos)),
               "root": mbs.AddSensor(ei.SensorNode(nodeNumber=nodes[0], storeInternal=True, outputVariableType=Pos)),
               "slope": mbs.AddSensor(ei.SensorNode(nodeNumber=nodes[0], storeInternal=True, outputVariableType=Coord))}
    mbs.Assemble()
    ss = exu.SimulationSettings()
    ti = ss.timeIntegration
    ti.endTime = T_FINAL
    ti.numberOfSteps = int(round(T_FINAL / h))
    ti.adaptiveStep = False
    ti.verboseMode = 0
    ti.newton.absoluteTolerance = newton_atol
    USED["rho"] = ti.generalizedAlpha.spectralRadius
    ss.solution.file.write = False
    ss.solution.sensors.writePeriod = DT_OUT
    return mbs, ss, sensors, keep


def run_exudyn(exu, robot, h, **kw):
    mbs, ss, sensors, keep = exudyn_model(exu, robot, h, **kw)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t0 = time.perf_counter()
        mbs.SolveDynamic(ss, solverType=exu.DynamicSolverType.GeneralizedAlpha, storeSolver=True)
        wall = time.perf_counter() - t0
    it = mbs.sys["dynamicSolver"].it
    P = mbs.GetSensorStoredData(sensors["tip"])
    R = mbs.GetSensorStoredData(sensors["root"])
    S = mbs.GetSensorStoredData(sensors["slope"])
    phi = np.arctan2(S[:, 4], 1.0 + S[:, 3])        # root slope r' = [1 + Δr'_x, Δr'_y]
    dx, dy = P[:, 1] - R[:, 1], P[:, 2] - R[:, 2]
    y = -np.sin(phi) * dx + np.cos(phi) * dy        # tip, transverse, in the rotating root frame
    idx = np.round(P[:, 0] / DT_OUT).astype(int)    # indices on the 0.01-s output grid
    del keep
    return {"h": h, "idx": idx, "y": y, "steps": int(round(T_FINAL / h)), "newton": int(it.newtonStepsCount),
            "jac": int(it.newtonJacobiCount)}, wall


def on_common(a, b):
    """Values of two Exudyn runs at their common output times."""
    common, ia, ib = np.intersect1d(a["idx"], b["idx"], return_indices=True)
    return common, a["y"][ia], b["y"][ib]



def exudyn_study(exu, robot, repeats, y_ref):
    """Step halving until converged, best-of timing of the converged step, linearity check."""
    sweep = []
    converged = None
    for h in EXU_STEPS:
        out, wall = run_exudyn(exu, robot, h)
        out["wall"] = wall
        if sweep:
            prev = sweep[-1]
            _, a, b = on_common(prev, out)
            prev["change"] = float(np.max(np.abs(a - b)))
            if prev["change"] < CONVERGED * float(np.max(np.abs(out["y"]))):
                sweep.append(out)
                converged = prev
                break
        sweep.append(out)
    if converged is None:
        raise RuntimeError(f"no step in {EXU_STEPS} changed the tip by < 1 % on halving")
    walls = [converged["wall"]] + [run_exudyn(exu, robot, converged["h"])[1] for _ in range(max(0, repeats - 1))]
    finest = sweep[-1]
    info = {"sweep": sweep, "converged": converged, "wall": min(walls), "self_err": converged["change"],
            "finest": finest, "finest_wall": finest["wall"]}
    # the same at the converged step with a softer axis (E·A × EA_REDUCED): Exudyn's cheaper option
    try:
        h = converged["h"]
        red, w0 = run_exudyn(exu, robot, h, ea_factor=EA_REDUCED)
        w_red = min([w0] + [run_exudyn(exu, robot, h, ea_factor=EA_REDUCED)[1] for _ in range(max(0, repeats - 1))])
        half, _ = run_exudyn(exu, robot, h / 2, ea_factor=EA_REDUCED)
        _, a, b = on_common(red, half)
        _, c, d = on_common(red, converged)
        info["reduced"] = {"out": red, "wall": w_red, "self_err": float(np.max(np.abs(a - b))),
                           "vs_full": float(np.max(np.abs(c - d)))}
    except Exception as exc:      # noqa: BLE001
        info["reduced_error"] = f"{type(exc).__name__}: {str(exc).strip()[:150]}"
    # model difference at a fine step (E·A × 0.1: Newton then converges to tolerances
    # scaled with the load), at full torque and at 1/10 of it (the linear regime)
    amp, ea, h = 0.1, 0.1, LINEAR_CHECK_STEP
    try:
        full, _ = run_exudyn(exu, robot, h, ea_factor=ea)
        info["model_diff"] = float(np.max(np.abs(full["y"] - y_ref[full["idx"]])))
        lo, _ = run_exudyn(exu, robot, h, amplitude=amp, ea_factor=ea, newton_atol=EXU_NEWTON_ATOL * amp)
        tr = simulate(robot, T_FINAL, torque=[{"expression": f"{amp}*sin(pi*t)", "from": 0, "to": T_OFF}],
                      dt_out=DT_OUT, integrator="idas", rtol=REF_TOL[0], atol=REF_TOL[1] * amp)
        yl = np.asarray(tr.column("tip1_y"))
        info["linear"] = {"amp": amp, "ea": ea, "h": h, "peak": float(np.max(np.abs(yl))),
                          "diff": float(np.max(np.abs(lo["y"] - yl[lo["idx"]])))}
    except Exception as exc:      # noqa: BLE001
        info["linear_error"] = f"{type(exc).__name__}: {str(exc).strip()[:150]}"
    return info


def section_exudyn(robot, errors, table, R):
    """Exudyn's ANCF cable model of the same robot (generalized-α, fixed step halved until
    the tip changes by < 1 % of its peak) against flexoc at the same accuracy."""
    print("10. Exudyn: 16 ANCFCable2D elements, generalized-α, fixed step (see the module docstring of issue 4)")
    try:
        exu = import_exudyn()
        info = exudyn_study(exu, robot, R, errors.y_ref)
    except Exception as exc:      # noqa: BLE001 - not installed, or a broken install
        print(f"   n/a: {type(exc).__name__}: {str(exc).strip()[:200]}\n")
        return
    y_ref = errors.y_ref
    print(f"   {'h [s]':>9s} {'wall [s]':>9s} {'Newton':>7s} {'change vs h/2 [m]':>18s} {'Δ vs flexoc [m]':>16s}")
    for r in info["sweep"]:
        ch = f"{r['change']:18.2e}" if r.get("change") is not None else f"{'':18s}"
        dev = np.max(np.abs(r["y"] - y_ref[r["idx"]]))
        print(f"   {r['h']:9.4g} {r['wall']:9.3f} {r['newton']:7d} {ch} {dev:16.2e}")
    peers = [(f"Exudyn h = {info['converged']['h']:g} s, full E·A", info["wall"], info["self_err"])]
    if info.get("reduced"):
        peers.append((f"Exudyn h = {info['converged']['h']:g} s, E·A × {EA_REDUCED:g}", info["reduced"]["wall"],
                      info["reduced"]["self_err"]))
    for name, wall, err in peers:
        same = min((r for r in table if r["tip"] <= err), key=lambda r: r["wall"], default=None)
        if same is None:
            print(f"   {name}: {wall:.3f} s, step error {err:.1e} m; no flexoc row as coarse")
            continue
        print(f"   {name}: {wall:.3f} s (step error {err:.1e} m); flexoc at that accuracy (rtol {same['rtol']:g}, "
              f"atol {same['atol']:g}, tip error {same['tip']:.1e} m): {same['wall']:.4f} s → flexoc "
              f"{wall / same['wall']:.1f}× as fast")
    lin = info.get("linear")
    if lin:
        print(f"   model difference at h = {lin['h']:g} s, E·A × {lin['ea']:g}: full τ {info['model_diff']:.2e} m; "
              f"τ × {lin['amp']:g}: {lin['diff']:.2e} m of its peak {lin['peak']:.2e} m (geometric nonlinearity)")
    print()


if __name__ == "__main__":
    main()
