"""Rotations, homogeneous transforms and twist maps, written for CasADi SX and numpy.

Conventions: a twist is the 6-vector V = (v, ω) of a frame, both expressed in that frame
(body coordinates); a wrench F = (f, n) is its power conjugate (Fᵀ V is a power, W).
A homogeneous transform is represented by the pair (R, p): x_parent = R x_child + p.
"""

from __future__ import annotations

import casadi as ca
import numpy as np


def skew(w):
    """[w]× such that [w]× x = w × x."""
    return ca.vertcat(ca.horzcat(0, -w[2], w[1]),
                      ca.horzcat(w[2], 0, -w[0]),
                      ca.horzcat(-w[1], w[0], 0))


def vee(S):
    """Inverse of :func:`skew` (uses the antisymmetric part)."""
    return 0.5 * ca.vertcat(S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1])


def rpy_matrix(rpy) -> np.ndarray:
    """URDF roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll) (numpy)."""
    r, p, y = (float(a) for a in rpy)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def axis_rotation(axis, q):
    """Rotation by angle q about the unit vector axis (Rodrigues), SX-friendly."""
    a = np.asarray(axis, dtype=float)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return ca.DM(np.eye(3)) + ca.sin(q) * ca.DM(K) + (1 - ca.cos(q)) * ca.DM(K @ K)


def cayley(theta):
    """Orthonormal rotation for a small rotation vector θ (Cayley map).

    R = I + 4/(4 + |θ|²) ([θ]× + [θ]×²/2): exact rotation, equal to exp([θ]×) to second
    order, smooth (rational) everywhere, so AD has no branch at θ = 0.
    """
    S = skew(theta)
    return ca.DM.eye(3) + (4.0 / (4.0 + ca.dot(theta, theta))) * (S + 0.5 * (S @ S))


def twist_map(R, p):
    """6×6 matrix taking a twist of the parent frame to the same motion seen in the child
    frame, for a child at (R, p) in the parent: [[Rᵀ, −Rᵀ[p]×], [0, Rᵀ]]."""
    Rt = R.T
    top = ca.horzcat(Rt, -Rt @ skew(p))
    bot = ca.horzcat(ca.SX.zeros(3, 3) if isinstance(R, ca.SX) else ca.DM.zeros(3, 3), Rt)
    return ca.vertcat(top, bot)


def homogeneous(R, p):
    """4×4 homogeneous matrix of (R, p)."""
    return ca.vertcat(ca.horzcat(R, p), ca.horzcat(ca.DM.zeros(1, 3), ca.DM.ones(1, 1)))


def compose(a, b):
    """(R_a, p_a)·(R_b, p_b)."""
    return a[0] @ b[0], a[0] @ b[1] + a[1]


def spatial_inertia(mass, com, inertia_com):
    """6×6 inertia about the frame origin, twist order (v, ω).

    T = ½ Vᵀ M V for a rigid body of ``mass`` (kg) with centre of mass ``com`` (m) and
    inertia tensor ``inertia_com`` about the centre of mass (kg·m²), frame axes.
    """
    c = ca.DM(np.asarray(com, dtype=float).reshape(3, 1)) if not isinstance(com, (ca.SX, ca.DM)) else com
    C = skew(c)
    Ic = inertia_com if isinstance(inertia_com, (ca.SX, ca.DM)) else ca.DM(np.asarray(inertia_com, dtype=float))
    top = ca.horzcat(mass * ca.DM.eye(3), -mass * C)
    bot = ca.horzcat(mass * C, Ic - mass * (C @ C))
    return ca.vertcat(top, bot)
