"""Collocation on a grid: the Lagrange collocation matrices and the state-name helpers the
transcription shares."""

from __future__ import annotations

import casadi as ca
import numpy as np

from ...errors import ModelError


def collocation(d, scheme):
    tau = np.r_[0.0, ca.collocation_points(d, scheme)]
    C = np.zeros((d + 1, d + 1))
    D = np.zeros(d + 1)
    B = np.zeros(d + 1)
    for j in range(d + 1):
        p = np.poly1d([1.0])
        for r in range(d + 1):
            if r != j:
                p *= np.poly1d([1.0, -tau[r]]) / (tau[j] - tau[r])
        D[j] = p(1.0)
        dp = np.polyder(p)
        for r in range(d + 1):
            C[j, r] = dp(tau[r])
        B[j] = np.polyint(p)(1.0)
    return tau, C, D, B


def bounds(spec, n, what):
    lo, hi = spec
    lo = np.broadcast_to(np.asarray(lo, dtype=float), (n,)).copy()
    hi = np.broadcast_to(np.asarray(hi, dtype=float), (n,)).copy()
    if np.any(lo > hi):
        raise ModelError(f"`{what}`: lower bound above upper bound: {lo.tolist()} > {hi.tolist()}")
    return lo, hi


def state_index(robot, name, what):
    nq = robot.nq
    if name.startswith("v_") and name[2:] in robot.coordinates:
        return nq + robot.coordinates.index(name[2:])
    if name in robot.coordinates:
        return robot.coordinates.index(name)
    raise ModelError(f"`{what}`: unknown state {name!r}; states are the coordinates "
                     f"({', '.join(robot.coordinates)}) and their velocities v_<coordinate>")


def state(robot, values, base, what):
    x = base.copy()
    for name, val in values.items():
        x[state_index(robot, name, what)] = float(val)
    return x


def lagrange_at(nodes, s):
    """Values at s of the Lagrange basis polynomials through ``nodes``."""
    nodes = np.asarray(nodes, dtype=float)
    return np.array([np.prod([(s - nodes[r]) / (nodes[j] - nodes[r]) for r in range(len(nodes)) if r != j])
                     for j in range(len(nodes))])
