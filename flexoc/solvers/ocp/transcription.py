"""Direct collocation of an optimal-control problem, solved by IPOPT.

The dynamics enter in their implicit form M(q) q̈ + h(q, q̇) = S τ at every collocation
point (no inverse of M anywhere); the torque is piecewise linear between the N + 1 grid
nodes (or a collocation polynomial per interval), so that re-simulating it with IDAS
reproduces exactly the input the optimiser saw. A robust problem carries one copy of the
states and the dynamics per plant, all driven by the same torque.

(Multiple shooting was offered and removed: on the flexible slew, with each interval's
CVODES integration and its forward sensitivities and only a limited-memory Hessian for
IPOPT, 50 intervals had not converged after 10 minutes, against seconds for collocation;
and IDAS cannot be used — on the implicit DAE it fails in
IDACalcIC, IDA_LINESEARCH_FAIL, even from exactly consistent accelerations, and CasADi
cannot start it without IDACalcIC from initial derivatives that depend on the NLP variables.)

Units: s, rad, m, N·m; costs are in the units of their integrands times s.
"""

from __future__ import annotations

import math
import time

import casadi as ca
import numpy as np

from ..._common import check_interrupt
from ...errors import ModelError
from ...model import codegen
from ...results.trajectory import Trajectory
from . import limits as limits_mod
from .collocation import collocation, lagrange_at, state, state_index
from .problem import OCP, OCPStats, grid_fractions, grid_nodes
from .torques import sample_guess
from .verify import verify


def _stabilised_path(robot, tasks, lam, x0):
    """The path y(q) = ρ(t) in its index-reduced, stabilised form (as flexoc.solvers.inverse):
    Σ_k C(r,k) λ^(k−r) (y⁽ᵏ⁾ − ρ⁽ᵏ⁾) = 0 per constraint, y⁽ᵏ⁾ the Lie derivatives along the
    dynamics, r the relative degree (the first derivative to involve the torques), divided by
    λ^r so that it is in the units of y. Returns Function (x, τ, t) -> residuals; checks that
    the initial state is consistent (y⁽ᵏ⁾(0) = ρ⁽ᵏ⁾(0), k < r), without which the path
    would only be approached at rate λ."""

    if not lam > 0:
        raise ModelError(f"`path_stabilization` must be > 0 (1/s), got {lam!r}")
    nq, nu = robot.nq, robot.nu
    q, v, tau, t = ca.SX.sym("q", nq), ca.SX.sym("v", nq), ca.SX.sym("tau", nu), ca.SX.sym("t")
    x = ca.vertcat(q, v)
    f = ca.vertcat(v, robot.functions["forward_dynamics"](q, v, tau, robot.p0))
    res, init = [], []
    for task in tasks:
        y, rho = task.output(robot, q), task.reference(t)
        for i in range(y.numel()):
            h, ref, e = y[i], rho[i], []
            for _ in range(2 * nq + 1):
                e.append(h - ref)
                if ca.depends_on(h, tau):
                    break
                h, ref = ca.jtimes(h, x, f), ca.jacobian(ref, t)
            else:
                raise ModelError(f"path {task.describe()}: constraint {i + 1} never depends on the torques")
            r = len(e) - 1
            res.append(sum(math.comb(r, k) * lam ** (k - r) * e[k] for k in range(r + 1)))
            init += e[:r]
    fun = ca.Function("stab_path", [x, tau, t], [ca.vertcat(*res)])
    e0 = np.array(ca.Function("init", [x, t], [ca.vertcat(*init)])(x0, 0.0)).ravel()
    if np.max(np.abs(e0), initial=0.0) > 1e-8:
        raise ModelError(f"`path_stabilization`: the initial state is not consistent with the path (its "
                         f"derivatives at t = 0 miss by up to {np.max(np.abs(e0)):.3g}); start from the initial "
                         "state of the inverse-dynamics solution of the same path (flexoc.inverse_dynamics)")
    return fun


def _torque_scale(pb, torque_bounds):
    """The problem's torque scale (N·m): given, else the largest finite torque bound (the
    problem's or the robot file's), else 1."""
    if pb.torque_scale is not None:
        return float(pb.torque_scale)
    if torque_bounds is not None:
        b = np.abs(np.concatenate([np.ravel(x) for x in torque_bounds]))
        b = b[np.isfinite(b) & (b > 0)]
        if b.size:
            return float(b.max())
    return 1.0


def vibration_energy(robot, q, v):
    """Kinetic energy plus elastic energy (J) — zero at rest and undeformed."""
    K, Ve, _ = robot.functions["energy"](q, v, robot.p0)
    return K + Ve


def end_conditions(robot, pb) -> tuple[dict, list]:
    """The states fixed at T ({state index: value}) and the flexible joints whose deflection
    q_i1 − q_i2 vanishes at T (rest to rest)."""
    nq, nu = robot.nq, robot.nu
    fixed = {}
    if pb.rest_to_rest:
        fixed.update({k: 0.0 for k in range(nq, 2 * nq)})
        for i in range(1, nu + 1):
            fixed.update({k: 0.0 for k in robot.modal_indices(i)})
    for name, val in pb.final.items():
        fixed[state_index(robot, name, "final")] = float(val)
    deflection = [i for i in range(nu) if pb.rest_to_rest and robot.spec.joints[i].flexible]
    return fixed, deflection


def elastic_rest(plant, pb) -> tuple[dict, list]:
    """The end conditions of a plant of a robust problem: at rest *elastically* — modal
    coordinates and their rates zero, and (rest to rest) every flexible joint's deflection and
    its rate. Not the angles and speeds themselves: the rigid-body motion a torque gives
    depends on the inertia only, so for a plant that differs in stiffness or damping those
    conditions repeat the nominal robot's (IPOPT then creeps on the linearly dependent
    constraints), and for one that differs in inertia no feedforward could meet them."""
    if not pb.rest_to_rest:
        return {}, []
    nq = plant.nq
    fixed = {}
    for i in range(1, plant.nu + 1):
        for k in plant.modal_indices(i):
            fixed[k] = fixed[nq + k] = 0.0
    return fixed, [i for i in range(plant.nu) if plant.spec.joints[i].flexible]


def _interval(plant, pb, colloc, tscale, with_cost):
    """One collocation interval of ``plant``: (x_k, X_c, U_c, h, t0) -> (defects, x at the
    interval's end, its cost). The nominal robot carries the running cost, the plants none."""
    tau_c, C, D, B = colloc
    nq, nu, d = plant.nq, plant.nu, pb.degree
    S = ca.DM(plant.input_matrix())
    ID = plant.functions["inverse_dynamics"]
    Xk, Xc, Uc = ca.SX.sym("Xk", 2 * nq), ca.SX.sym("Xc", 2 * nq, d), ca.SX.sym("Uc", nu, d)
    h, t0 = ca.SX.sym("h"), ca.SX.sym("t0")
    Xall = ca.horzcat(Xk, Xc)
    defects, cost = [], 0
    for j in range(1, d + 1):
        xdot = sum(C[r, j] * Xall[:, r] for r in range(d + 1)) / h
        q, v = Xc[:nq, j - 1], Xc[nq:, j - 1]
        uj = Uc[:, j - 1]
        defects.append(xdot[:nq] - v)
        defects.append((ID(q, v, xdot[nq:], plant.p0) - S @ uj) / tscale)
        if with_cost:
            w = B[j] * h
            if pb.effort:
                cost += pb.effort * w * ca.sumsqr(uj)
            for task, weight in pb.tracking:
                cost += weight * w * ca.sumsqr(task.output(plant, q) - task.reference(t0 + tau_c[j] * h))
    x_end = sum(D[r] * Xall[:, r] for r in range(d + 1))
    return ca.Function("interval", [Xk, Xc, Uc, h, t0], [ca.vertcat(*defects), x_end, cost])


class _Constraints:
    """The NLP's constraints g with their bounds, gathered block by block."""

    def __init__(self):
        self.g, self.lo, self.hi = [], [], []

    def add(self, expr, lo, hi=None):
        expr = ca.vec(expr)
        n = expr.numel()
        if not n:
            return
        self.g.append(expr)
        self.lo.append(np.broadcast_to(np.asarray(lo, dtype=float), (n,)).ravel())
        self.hi.append(np.broadcast_to(np.asarray(lo if hi is None else hi, dtype=float), (n,)).ravel())

    def bounds(self):
        return np.concatenate(self.lo), np.concatenate(self.hi)


def _plant_block(plant, pb, k, colloc, tscale, U, UC, T, x_start, lims, cons, nominal):
    """The states of one plant (nodes X, collocation states XC), its dynamics and — for the
    nominal robot, and for every plant of a robust problem in "constraints" mode — its path,
    end conditions and limits. Returns (X, XC, running cost, the plant's penalty term)."""
    nq, N, d = plant.nq, pb.intervals, pb.degree
    nx = 2 * nq
    X = ca.MX.sym(f"X{k}", nx, N + 1)
    XC = ca.MX.sym(f"XC{k}", nx, N * d)
    frac = grid_fractions(pb)
    hk = T * ca.DM(frac).T                                   # (1, N): each interval's step
    tk = T * ca.DM(grid_nodes(pb)[:-1]).T                     # the intervals' start times
    interval = _interval(plant, pb, colloc, tscale, with_cost=nominal)
    defect, xend, costs = interval.map(N)(X[:, :N], XC, UC, hk, tk)
    cons.add(defect, 0.0)
    cons.add(xend - X[:, 1:], 0.0)
    constrained = nominal or pb.robust == "constraints"
    penalty = 0
    if constrained:
        if pb.path:
            if pb.path_stabilization is not None:
                # the index-reduced form at every collocation point: it involves the torques
                # there algebraically (well conditioned); with the initial state consistent,
                # the path holds
                start = grid_nodes(pb)[:-1]
                tc = T[0] * ca.DM((start[:, None] + frac[:, None] * colloc[0][None, 1:]).ravel()).T
                stab = _stabilised_path(plant, pb.path, pb.path_stabilization, x_start)
                cons.add(stab.map(N * d)(XC, UC, tc), 0.0)
            else:
                # at the grid nodes 1..N (node 0 is the given initial state): at every
                # collocation point they would outnumber the torques that can satisfy them
                qs, ts = ca.SX.sym("q", nq), ca.SX.sym("t")
                node_path = ca.Function("path", [qs, ts], [ca.vertcat(*[task.output(plant, qs) - task.reference(ts)
                                                                        for task in pb.path])])
                cons.add(node_path.map(N)(X[:nq, 1:], tk + hk), 0.0)
        if nominal:
            fixed, deflection = end_conditions(plant, pb)
        else:
            fixed, deflection = elastic_rest(plant, pb)
        if fixed:
            idx = sorted(fixed)
            cons.add(X[idx, N], [fixed[i] for i in idx])
        for i in deflection:
            cons.add(X[plant.motor_indices[i], N] - X[plant.link_indices[i], N], 0.0)
            cons.add(X[nq + plant.motor_indices[i], N] - X[nq + plant.link_indices[i], N], 0.0)
        pts = limits_mod.point_bounds(lims)
        if pts is not None:
            f, lo, hi = pts
            allx = ca.horzcat(X[:, 1:], XC)
            vals = f.map(allx.shape[1])(allx[:nq, :], allx[nq:, :])
            cons.add(vals, np.tile(lo, allx.shape[1]), np.tile(hi, allx.shape[1]))
    else:
        penalty = pb.robust_weight * vibration_energy(plant, X[:nq, N], X[nq:, N])
    if pb.vibration and nominal:
        penalty = penalty + pb.vibration * vibration_energy(plant, X[:nq, N], X[nq:, N])
    return X, XC, ca.sum2(costs), penalty, constrained


def _torques(pb, nu, colloc, tscale):
    """The NLP's torque variables (scaled by the torque scale) and the torques at the
    collocation points: linear between the nodes, or collocation polynomials."""
    N, d = pb.intervals, pb.degree
    tau_c = colloc[0]
    Us = ca.MX.sym("U", nu, N + 1)
    U = tscale * Us
    if pb.torque_form == "collocation":
        # one polynomial of degree d − 1 per interval through the d collocation torques (the
        # variables; as an algebraic variable of a collocated DAE)
        UCs = ca.MX.sym("UC", nu, N * d)
        return Us, UCs, U, tscale * UCs
    A0, A1 = np.zeros((N, N * d)), np.zeros((N, N * d))
    for k in range(N):
        A0[k, k * d:(k + 1) * d] = 1 - tau_c[1:]
        A1[k, k * d:(k + 1) * d] = tau_c[1:]
    # sparse matrices: dense ones would make every torque depend on every other one
    UC = U[:, :N] @ ca.sparsify(ca.DM(A0)) + U[:, 1:] @ ca.sparsify(ca.DM(A1))
    return Us, None, U, UC


def _state_guess(robot, pb, guess, x_start, grid, tcol):
    """States at the nodes and the collocation points: the guess's, or a straight line from
    the initial to the final state."""
    if guess is not None:
        return sample_guess(robot, guess, grid), sample_guess(robot, guess, tcol)
    fixed, deflection = end_conditions(robot, pb)
    x_end = x_start.copy()
    for k, val in fixed.items():
        x_end[k] = val
    for i in deflection:
        x_end[robot.motor_indices[i]] = x_end[robot.link_indices[i]]
    T0 = pb.horizon
    line = lambda s: x_start[:, None] + (x_end - x_start)[:, None] * s[None, :]   # noqa: E731
    return line(grid / T0), line(tcol / T0)


def _ipopt_options(pb, verbose):
    opts = {"ipopt.print_level": 5 if verbose else 0, "print_time": False, "ipopt.sb": "yes",
            "ipopt.max_iter": 1000, "ipopt.tol": 1e-9, "ipopt.constr_viol_tol": 1e-9}
    # CasADi's own nlpsol options pass as they are, everything else goes to IPOPT
    casadi_keys = {"expand", "jit", "compiler", "jit_options", "print_time", "verbose_init", "calc_lam_p"}
    opts.update({k if k.startswith("ipopt.") or k in casadi_keys else f"ipopt.{k}": v
                 for k, v in pb.solver_options.items()})
    return opts


def _variables(pb, blocks, lims, x_start, Us, UCs, Tfree, tscale):
    """The NLP's variables and their bounds: every plant's states (the state limits on the
    plants that carry them, the initial state fixed), the scaled torques, T."""
    nx, N, d, nu = 2 * pb.robot.nq, pb.intervals, pb.degree, pb.robot.nu
    xlo, xhi = np.full(nx, -np.inf), np.full(nx, np.inf)
    for k, (a, b) in limits_mod.imposed_state_bounds(lims).items():
        xlo[k], xhi[k] = a, b
    free = (np.full(nx, -np.inf), np.full(nx, np.inf))
    w, lbw, ubw = [], [], []
    for X, XC, constrained in blocks:
        lo, hi = (xlo, xhi) if constrained else free
        Xlo, Xhi = np.tile(lo[:, None], (1, N + 1)), np.tile(hi[:, None], (1, N + 1))
        Xlo[:, 0] = Xhi[:, 0] = x_start
        w += [ca.vec(X), ca.vec(XC)]
        lbw += [Xlo.ravel(order="F"), np.tile(lo, N * d)]
        ubw += [Xhi.ravel(order="F"), np.tile(hi, N * d)]
    ulo, uhi = lims.torque if lims.torque is not None else (np.full(nu, -np.inf), np.full(nu, np.inf))
    ulo, uhi = (1 - lims.margin) * ulo, (1 - lims.margin) * uhi
    nUC = N * d if UCs is not None else 0
    w += [ca.vec(Us)] + ([ca.vec(UCs)] if nUC else []) + ([Tfree] if pb.free_time else [])
    lbw += [np.tile(ulo / tscale, N + 1 + nUC)] + ([[pb.time_bounds[0]]] if pb.free_time else [])
    ubw += [np.tile(uhi / tscale, N + 1 + nUC)] + ([[pb.time_bounds[1]]] if pb.free_time else [])
    return w, np.concatenate(lbw), np.concatenate(ubw)


def _initial_point(pb, guess, x_start, nblocks, tau_c, tscale):
    """The NLP's starting point: the guess's states and torques sampled at the nodes and the
    collocation points (or straight lines and zero torques), the same for every plant."""
    robot, N, d, nu = pb.robot, pb.intervals, pb.degree, pb.robot.nu
    T0 = pb.horizon
    grid = T0 * grid_nodes(pb)
    tcol = (grid[:N, None] + tau_c[None, 1:] * (T0 * grid_fractions(pb))[:, None]).ravel()
    Xg, XCg = _state_guess(robot, pb, guess, x_start, grid, tcol)
    w0 = [np.r_[Xg.ravel(order="F"), XCg.ravel(order="F")]] * nblocks
    if guess is not None:
        Ug = np.array([np.interp(grid, guess.t, guess.tau[:, i]) for i in range(nu)])
        UCg = np.array([np.interp(tcol, guess.t, guess.tau[:, i]) for i in range(nu)])
    else:
        Ug, UCg = np.zeros((nu, N + 1)), np.zeros((nu, N * d))
    w0 += [(Ug / tscale).ravel(order="F")] + ([(UCg / tscale).ravel(order="F")] if pb.torque_form == "collocation"
                                              else []) + ([[T0]] if pb.free_time else [])
    return np.concatenate(w0)


def _solutions(pb, wopt, nblocks, tau_c, tscale, Topt, ok, status):
    """The robot's and every plant's trajectory from the NLP's solution vector."""
    robot, N, d, nu = pb.robot, pb.intervals, pb.degree, pb.robot.nu
    nx = 2 * robot.nq
    nUC = N * d if pb.torque_form == "collocation" else 0
    nblock = nx * (N + 1) + nx * N * d
    off = nblock * nblocks
    Uopt = tscale * wopt[off:off + nu * (N + 1)].reshape(nu, N + 1, order="F")
    UCopt = tscale * wopt[off + nu * (N + 1):off + nu * (N + 1 + nUC)].reshape(nu, nUC, order="F")
    return [_trajectory(plant, wopt[k * nblock:k * nblock + nx * (N + 1)].reshape(nx, N + 1, order="F"), Uopt,
                        UCopt, tau_c, Topt * grid_nodes(pb), ok, status)
            for k, plant in enumerate([robot, *pb.plants])]


def solve_ocp(problem: OCP, *, guess: Trajectory | None = None, verify_tol: float = 1e-4,
              verbose: bool = False) -> tuple[Trajectory, OCPStats]:
    """Transcribe and solve the problem; re-simulate the optimal torques with IDAS (on every
    plant of a robust problem) and report the use of every limit.

    Parameters
    ----------
    guess : an initial guess: a Trajectory (from an inverse solve, a simulation or a
        previous solution — warm start); otherwise states are interpolated linearly from
        the initial to the final state and torques start at zero.
    verify_tol : the largest difference of the joint angles (rad) and of the end effector (m)
        between the optimiser's trajectory and its IDAS re-simulation for the solution to
        count as verified.

    Returns
    -------
    (Trajectory on the grid nodes, with ``success`` true only if IPOPT converged and the
    re-simulation agrees and violates no limit; OCPStats, whose ``plant_solutions`` holds
    the plants' trajectories). A failed solve returns the last iterate with the reason.
    """
    pb = problem
    robot = pb.robot
    nq, nu, N, d = robot.nq, robot.nu, pb.intervals, pb.degree
    colloc = collocation(d, pb.scheme)
    tau_c = colloc[0]
    lims = limits_mod.resolve(pb)
    model_lims = [lims] + [limits_mod.resolve(pb, plant) for plant in pb.plants]
    tscale = _torque_scale(pb, lims.torque)
    x_start = state(robot, pb.initial, np.r_[robot.q0(), np.zeros(nq)], "initial")

    Us, UCs, U, UC = _torques(pb, nu, colloc, tscale)
    cons = _Constraints()
    Tfree = ca.MX.sym("T") if pb.free_time else None
    T = ca.repmat(Tfree if pb.free_time else ca.MX(pb.horizon), 1, N)     # (1, N): T seen by each interval
    blocks = []
    J = 0
    for k, plant in enumerate([robot, *pb.plants]):
        X, XC, running, penalty, constrained = _plant_block(plant, pb, k, colloc, tscale, U, UC, T, x_start,
                                                            model_lims[k],
                                                            cons, nominal=k == 0)
        blocks.append((X, XC, constrained))
        J = J + running + penalty
    if UCs is not None:
        # the node torques (reported, and used at t = 0) are the polynomials' values: U_0 at
        # the start of interval 0, U_k+1 at the end of interval k
        L0, L1 = lagrange_at(tau_c[1:], 0.0), lagrange_at(tau_c[1:], 1.0)
        u_start = sum(L0[j] * UCs[:, j:j + 1] for j in range(d))
        u_end = sum(L1[j] * UCs[:, j::d] for j in range(d))
        cons.add(ca.horzcat(u_start - Us[:, 0], u_end - Us[:, 1:]), 0.0)
    if lims.torque_rate is not None:
        lo, hi = (1 - lims.margin) * lims.torque_rate[0], (1 - lims.margin) * lims.torque_rate[1]
        frac = grid_fractions(pb)
        cons.add((U[:, 1:] - U[:, :N]) / ca.repmat(T[0] * ca.DM(frac).T, nu, 1), np.tile(lo, N), np.tile(hi, N))
    if pb.time_weight:
        J = J + pb.time_weight * T[0]

    w, lbw, ubw = _variables(pb, blocks, lims, x_start, Us, UCs, Tfree, tscale)

    w0 = np.clip(_initial_point(pb, guess, x_start, len(blocks), tau_c, tscale), lbw, ubw)

    glo, ghi = cons.bounds()
    solver = _solver(pb, {"x": ca.vertcat(*w), "f": J, "g": ca.vertcat(*cons.g)}, verbose, tscale)
    wall = time.perf_counter()
    sol = solver(x0=w0, lbx=lbw, ubx=ubw, lbg=glo, ubg=ghi)
    check_interrupt()      # Ctrl-C inside IPOPT comes back as the status NonIpopt_Exception_Thrown
    wall = time.perf_counter() - wall
    st = solver.stats()
    wopt = np.array(sol["x"]).ravel()
    gval = np.array(sol["g"]).ravel()
    viol = float(np.max(np.maximum(glo - gval, gval - ghi), initial=0.0))
    ok = bool(st.get("success", False))
    status = str(st.get("return_status", ""))
    Topt = float(wopt[-1]) if pb.free_time else pb.horizon
    stats = OCPStats(ok, status, int(st.get("iter_count", -1)), wall, float(sol["f"]), viol, Topt)
    trajs = _solutions(pb, wopt, len(blocks), tau_c, tscale, Topt, ok, status)
    traj = trajs[0]
    stats.plant_solutions = trajs[1:]
    if not ok:
        stats.message = (f"IPOPT did not converge ({status}) after {stats.iterations} iterations, constraint "
                         f"violation {viol:.2e}. Try: a longer horizon or looser limits (the problem may be "
                         "infeasible), more intervals, an initial guess from inverse_dynamics, or "
                         "solver_options={'max_iter': 3000}.")
        traj.message = stats.message
        stats.limits = limits_mod.use(lims, robot, traj)
        return traj, stats
    verify(traj, stats, verify_tol, [(t, b[2], m) for t, b, m in zip(trajs, blocks, model_lims)])
    return traj, stats


def _trajectory(plant, Xs, U, UC, tau_c, nodes, ok, status):
    nq, N = plant.nq, U.shape[1] - 1
    T = float(nodes[-1])
    q, v = Xs[:nq].T, Xs[nq:].T
    fd = plant.functions["forward_dynamics"].map(N + 1)
    a = np.array(fd(q.T, v.T, U, np.tile(plant.p0[:, None], (1, N + 1)))).T
    traj = Trajectory(nodes, q, v, a, U.T, plant.coordinates, robot=plant, success=ok,
                      status=0 if ok else -1, message=None if ok else f"IPOPT: {status}",
                      meta={"ocp": True, "T": T})
    if UC.size:
        # the torque between the nodes, for the re-simulation (see torque_input)
        traj.meta["torque_collocation"] = {"tau": tau_c.tolist(), "points": UC.tolist()}
    return traj


def _solver(pb, nlp, verbose, tscale):
    """One solver per problem definition, kept on the problem: a re-solve (warm start, new
    guess) skips the construction; with solver_options={"jit": True} the problem functions
    are compiled C from the disk cache (compiled by the first process that solves the
    problem, loaded by every later one)."""
    key = (verbose, id(pb.robot), tuple(id(p) for p in pb.plants), tscale,
           repr([(f, getattr(pb, f)) for f in pb.__dataclass_fields__ if f not in ("robot", "plants")]))
    cached = pb.__dict__.get("_solver")
    if cached is not None and cached[0] == key:
        return cached[1]
    opts = _ipopt_options(pb, verbose)
    if opts.pop("jit", False):
        # compiled once into the disk cache of flexoc.model.codegen (CasADi's own JIT keeps
        # nothing: every new process would compile again), then loaded by every later solve
        for k in ("compiler", "jit_options"):
            opts.pop(k, None)
        # at -O1 whatever its size: IPOPT on the single-link slew (200 × 3) takes 0.54 s per
        # solve against 1.10 s at -O0, for 86 s of gcc instead of 27, once
        solver = codegen.compiled_nlpsol("ocp", "ipopt", nlp, opts, flags=("-O1", *codegen.BASE_FLAGS))
    else:
        solver = ca.nlpsol("ocp", "ipopt", nlp, opts)
    pb.__dict__["_solver"] = (key, solver)
    return solver
