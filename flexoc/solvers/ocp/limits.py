"""The physical limits of an optimal-control problem, resolved once: the problem's own, else
the robot file's (URDF ``<limit>``); as variable bounds, as point constraints g(q, v) on the
grid and the collocation points, and as the measure of a solution's use of each.

Units: N·m, N·m/s, rad/s, rad, m."""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .collocation import bounds, state_index
from .problem import LimitUse, per_item


@dataclass
class ResolvedLimits:
    """The limits of one problem, each with where it came from ("problem" or "URDF").

    ``torque`` / ``torque_rate``: (lo, hi) arrays per joint or None; ``state``: {state index:
    (lo, hi)} (link angle ranges, motor and link speeds); ``points``: the point constraints,
    list of (name, unit, Function(q, v) -> values, limit per value) with −limit ≤ value ≤ limit
    (the tip deflection's value is its square, limit²)."""

    torque: tuple | None = None
    torque_rate: tuple | None = None
    margin: float = 0.0
    state: dict = field(default_factory=dict)
    state_names: dict = field(default_factory=dict)
    points: list = field(default_factory=list)
    source: dict = field(default_factory=dict)


def resolve(pb, robot=None) -> ResolvedLimits:
    """The limits of problem ``pb`` (an :class:`~flexoc.solvers.ocp.OCP`) on ``robot`` (its
    robot, or one of its plants: the tip deflection follows each one's own kinematics)."""
    robot = pb.robot if robot is None else robot
    nu, nq = robot.nu, robot.nq
    out = ResolvedLimits(margin=float(pb.limit_margin))
    urdf = getattr(robot.spec, "urdf", None) if pb.robot_limits else None
    lim = urdf.limits if urdf is not None else None

    if pb.torque_bounds is not None:
        out.torque, out.source["torque"] = bounds(pb.torque_bounds, nu, "torque_bounds"), "problem"
    elif lim is not None and np.any(np.isfinite(lim.effort)):
        e = np.asarray(lim.effort, dtype=float)
        out.torque, out.source["torque"] = (-e, e), "URDF"
    if pb.torque_rate_bounds is not None:
        out.torque_rate = bounds(pb.torque_rate_bounds, nu, "torque_rate_bounds")
        out.source["torque_rate"] = "problem"

    for name, (a, b) in pb.state_bounds.items():
        k = state_index(robot, name, "state_bounds")
        out.state[k], out.state_names[k] = (float(a), float(b)), name
    speed = per_item(pb.motor_speed_limit, nu, "motor_speed_limit", "rad/s")
    speed_src = "problem"
    if speed is None and lim is not None and np.any(np.isfinite(lim.velocity)):
        speed, speed_src = np.asarray(lim.velocity, dtype=float), "URDF"
    for i in range(nu):
        if lim is not None:
            k = robot.link_indices[i]
            lo, hi = float(lim.lower[i]), float(lim.upper[i])
            if k not in out.state and (np.isfinite(lo) or np.isfinite(hi)):
                out.state[k], out.state_names[k] = (lo, hi), robot.coordinates[k]
                out.source[robot.coordinates[k]] = "URDF"
        if speed is not None and np.isfinite(speed[i]):
            cols = {robot.motor_indices[i]} | ({robot.link_indices[i]} if speed_src == "URDF" else set())
            for k in cols:
                if nq + k not in out.state:
                    out.state[nq + k] = (-float(speed[i]), float(speed[i]))
                    out.state_names[nq + k] = "v_" + robot.coordinates[k]
                    out.source["v_" + robot.coordinates[k]] = speed_src

    q, v = ca.SX.sym("q", nq), ca.SX.sym("v", nq)
    wind = per_item(pb.deflection_limit, nu, "deflection_limit", "rad")
    if wind is not None:
        for i, joint in enumerate(robot.spec.joints):
            if joint.flexible and np.isfinite(wind[i]):
                f = ca.Function(f"deflection{i + 1}", [q, v], [q[robot.motor_indices[i]] - q[robot.link_indices[i]]])
                out.points.append((f"spring deflection {i + 1}", "rad", f, float(wind[i]), False))
    tip = per_item(pb.tip_deflection_limit, len(robot.spec.links), "tip_deflection_limit", "m")
    if tip is not None:
        for j, link in enumerate(robot.spec.links, start=1):
            if link.rigid or not np.isfinite(tip[j - 1]):
                continue
            rel = robot.tip_deflection_expr(q, j)
            f = ca.Function(f"tip{j}", [q, v], [rel[1] ** 2 + rel[2] ** 2])
            out.points.append((f"tip deflection {j}", "m", f, float(tip[j - 1]), True))
    return out


def imposed_state_bounds(lims: ResolvedLimits) -> dict:
    """{state index: (lo, hi)} as imposed on the grid: each range shrunk by the margin (a
    fraction of its half width, or of the bound's size when the other side is open)."""
    out = {}
    for k, (lo, hi) in lims.state.items():
        if np.isfinite(lo) and np.isfinite(hi):
            d = lims.margin * (hi - lo) / 2
        else:
            d = lims.margin * (abs(hi) if np.isfinite(hi) else abs(lo))
        out[k] = (lo + d, hi - d)
    return out


def point_bounds(lims: ResolvedLimits):
    """(Function (q, v) -> stacked values, lower, upper) of the point constraints as imposed
    (within the margin), or None."""
    if not lims.points:
        return None
    q, v = ca.SX.sym("q", lims.points[0][2].size1_in(0)), ca.SX.sym("v", lims.points[0][2].size1_in(1))
    vals, lo, hi = [], [], []
    for _, _, f, limit, squared in lims.points:
        vals.append(f(q, v))
        limit = (1 - lims.margin) * limit
        lo.append(-np.inf if squared else -limit)
        hi.append(limit**2 if squared else limit)
    return ca.Function("limits", [q, v], [ca.vertcat(*vals)]), np.array(lo), np.array(hi)


def use(lims: ResolvedLimits, robot, traj, resim=None, tol: float = 1e-3) -> list[LimitUse]:
    """The use of every limit by the optimiser's trajectory ``traj`` and, if given, by its
    re-simulation ``resim`` (a denser sample of the motion). Active: the peak reaches the
    value imposed on the grid (the limit, or inside it by the margin) to 0.1 %; violated: the
    re-simulation exceeds the limit itself by more than ``tol`` (relative)."""
    out = []

    def add(name, unit, limit, peak_of, sense=1.0, imposed=None):
        """sense +1: an upper limit (peak = max); −1: a lower one (peak = min). Active: the
        peak reaches the value imposed on the grid (the limit, or inside it by the margin)."""
        scale = abs(limit) if limit else 1.0
        imposed = (1 - lims.margin) * limit if imposed is None else imposed
        peak = peak_of(traj)
        u = LimitUse(name, unit, float(limit), float(peak), sense=sense)
        if resim is not None:
            u.peak_resimulated = float(peak_of(resim))
        u.active = bool(sense * (peak - imposed) >= -1e-3 * scale)
        u.violated = bool(resim is not None and sense * (u.peak_resimulated - limit) > tol * scale)
        out.append(u)

    if lims.torque is not None:
        for i in range(robot.nu):
            lo, hi = lims.torque[0][i], lims.torque[1][i]
            if np.isfinite(lo) or np.isfinite(hi):
                m = max(abs(lo), abs(hi))
                add(f"torque {i + 1}", "N·m", m, lambda tr, i=i: np.max(np.abs(tr.tau[:, i])))
    if lims.torque_rate is not None:
        for i in range(robot.nu):
            m = max(abs(lims.torque_rate[0][i]), abs(lims.torque_rate[1][i]))
            if np.isfinite(m):
                add(f"torque rate {i + 1}", "N·m/s", m,
                    lambda tr, i=i: np.max(np.abs(np.diff(tr.tau[:, i]) / np.diff(tr.t)), initial=0.0))
    nq = robot.nq
    shrunk = imposed_state_bounds(lims)
    for k, (lo, hi) in sorted(lims.state.items()):
        name = lims.state_names[k]
        base = name[2:] if name.startswith("v_") else name
        unit = ("rad" if base.startswith("q") else "") + ("/s" if name.startswith("v_") else "")
        col = (lambda tr, k=k: tr.q[:, k]) if k < nq else (lambda tr, k=k: tr.v[:, k - nq])
        if np.isfinite(hi):
            add(f"{name} upper", unit, hi, lambda tr, c=col: np.max(c(tr)), imposed=shrunk[k][1])
        if np.isfinite(lo):
            add(f"{name} lower", unit, lo, lambda tr, c=col: np.min(c(tr)), sense=-1.0, imposed=shrunk[k][0])
    for name, unit, f, limit, squared in lims.points:
        def peak(tr, f=f, squared=squared):
            vals = np.array(f.map(len(tr.t))(tr.q.T, tr.v.T)).ravel()
            return np.sqrt(np.max(vals)) if squared else np.max(np.abs(vals))
        add(name, unit, limit, peak)
    return out
