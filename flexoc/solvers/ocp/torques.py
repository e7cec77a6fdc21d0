"""The torques of an optimal-control solution as inputs (exactly as the optimiser used them),
their effort, and initial guesses from other solutions. Units: s, rad, N·m."""

from __future__ import annotations

import numpy as np

from ...errors import ModelError
from ...model.robot import Robot
from ...results.trajectory import Trajectory


def sample_guess(robot, traj, times):
    out = np.zeros((2 * robot.nq, len(times)))
    for j, name in enumerate(robot.coordinates):
        for k, col in enumerate((name, "v_" + name)):
            try:
                series = traj.column(col)
            except KeyError:
                continue
            out[j + k * robot.nq] = np.interp(times, traj.t, series)
    return out


def guess_from_rigid(robot: Robot, rigid: Trajectory) -> Trajectory:
    """An initial guess for ``robot`` from a solution of its rigid model (flexoc.model.variants.
    rigid_model): the links move as the rigid links did, each motor leads its link by the
    spring deflection σ_i / k_i that carries the rigid joint's torque minus the rotor's share
    (σ_i = τ_i − n_i² J_ri q̈_i; Spong's model, damping ignored), modal coordinates are zero,
    and the torques are the rigid model's. Differences in the motor velocities by finite
    differences — a guess, which IPOPT then makes feasible."""
    K = len(rigid.t)
    q, v = np.zeros((K, robot.nq)), np.zeros((K, robot.nq))
    if len(rigid.coordinates) != robot.nu:
        raise ModelError(f"guess_from_rigid: the rigid trajectory has coordinates {rigid.coordinates}; expected "
                         f"one per joint ({robot.nu}), as flexoc.model.variants.rigid_model gives")
    for i, joint in enumerate(robot.spec.joints):
        name = rigid.coordinates[i]
        ql, vl, al = rigid.column(name), rigid.column("v_" + name), rigid.column("a_" + name)
        q[:, robot.link_indices[i]], v[:, robot.link_indices[i]] = ql, vl
        if joint.flexible:
            rotor = joint.gear_ratio ** 2 * float(joint.rotor_inertia)
            sigma = rigid.tau[:, i] - rotor * al
            q[:, robot.motor_indices[i]] = ql + sigma / float(joint.stiffness)
            v[:, robot.motor_indices[i]] = vl + np.gradient(sigma, rigid.t) / float(joint.stiffness)
    return Trajectory(rigid.t, q, v, np.zeros_like(q), rigid.tau, robot.coordinates, robot=robot,
                      meta={"guess_from": "rigid model"})


def effort(traj: Trajectory) -> float:
    """∫|τ|² dt (N²·m²·s) of an optimal-control solution's torques exactly as applied
    (flexoc.solvers.ocp.torque_input): Gauss–Legendre quadrature on each interval, exact for its
    polynomials — independent of the quadrature in the optimiser's cost."""
    col = traj.meta.get("torque_collocation")
    d = len(col["tau"]) - 1 if col else 1
    xg, wg = np.polynomial.legendre.leggauss(d + 1)
    t = traj.t
    h = np.diff(t)
    tg = (t[:-1, None] + 0.5 * (xg[None, :] + 1) * h[:, None]).ravel()
    wt = (0.5 * wg[None, :] * h[:, None]).ravel()
    if col:
        fs = torque_input(traj)
        vals = np.array([[f(tt) for tt in tg] for f in fs])
    else:
        vals = np.array([np.interp(tg, t, traj.tau[:, i]) for i in range(traj.tau.shape[1])])
    return float(np.sum(wt * np.sum(vals**2, axis=0)))



def torque_input(traj: Trajectory, until: float | None = None) -> list:
    """Torque inputs (one per joint, for flexoc.simulate) that reproduce exactly the torques
    an optimal-control solution was computed with: linear between the nodes, or the
    polynomials of ``torque_form="collocation"``. With ``until`` (s) beyond its end, the
    torque that holds its final configuration at rest follows (the motors stop pushing
    once the move is over)."""
    robot = traj.robot
    T = float(traj.t[-1])
    hold = None
    if until is not None and until > T:
        hold = robot.inverse_dynamics(traj.q[-1], np.zeros(robot.nq), np.zeros(robot.nq))[robot.motor_indices]
    col = traj.meta.get("torque_collocation")
    if col is None:
        times, values = traj.t.tolist(), traj.tau.T.tolist()
        if hold is not None:
            times += [T * (1 + 1e-9), float(until)]
            values = [v + [float(hv), float(hv)] for v, hv in zip(values, hold)]
        return [{"times": times, "values": v} for v in values]
    nodes = np.asarray(col["tau"], dtype=float)[1:]          # the collocation points in [0, 1]
    d = len(nodes)
    pts = np.asarray(col["points"], dtype=float)
    N = len(traj.t) - 1
    # Lagrange basis through the collocation points, as the optimiser used (monomial
    # coefficients, highest power first)
    coef = np.zeros((d, d))
    for j in range(d):
        others = np.delete(nodes, j)
        c = np.poly(others) / np.prod(nodes[j] - others) if d > 1 else np.ones(1)
        coef[j, d - len(c):] = c

    def make(i):
        mono = pts[i].reshape(N, d) @ coef                      # per interval, highest power first
        t_nodes = traj.t

        def f(t):
            if t >= T:
                return float(hold[i]) if hold is not None and t > T else float(traj.tau[-1, i])
            k = min(max(int(np.searchsorted(t_nodes, t, side="right")) - 1, 0), N - 1)
            s = (t - t_nodes[k]) / (t_nodes[k + 1] - t_nodes[k])
            return float(np.polyval(mono[k], s))
        return f

    return [make(i) for i in range(robot.nu)]
