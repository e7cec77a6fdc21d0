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


# ------------------------------------------------------------------ structured operators
# The functions below apply twist_map(R, p) (or its transpose) to twists, wrenches and
# inertias block by block instead of forming the 6×6 matrix: two rotations and a cross
# product for a vector, three rotated 3×3 blocks and a translation for an inertia. R and p
# may be numeric (DM) or symbolic (SX); CasADi folds the products by exact zeros and ones
# of a numeric or elementary (single-axis) R and p, so a rotation about a coordinate axis
# or a translation along one costs only its nonzero entries.

def rot_z(c, s):
    """Rotation about z from its cosine c and sine s: [[c, −s, 0], [s, c, 0], [0, 0, 1]]."""
    return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))


def motion_to_child(R, p, V):
    """twist_map(R, p) @ V: twist V (6 × k, columns) of the parent seen in the child frame
    at (R, p), i.e. (Rᵀ (v + ω × p), Rᵀ ω)."""
    Rt = R.T
    return ca.vertcat(Rt @ (V[0:3, :] - skew(p) @ V[3:6, :]), Rt @ V[3:6, :])


def force_to_parent(R, p, F):
    """twist_map(R, p).T @ F: wrench F (6 × k, columns) on the child frame at (R, p)
    expressed about the parent frame, i.e. (R f, R n + p × R f)."""
    f = R @ F[0:3, :]
    return ca.vertcat(f, R @ F[3:6, :] + skew(p) @ f)


def symmetric_lower(A):
    """The symmetric matrix whose lower triangle is that of the square matrix A (the upper
    entries of A are never used, so the graph does not compute them)."""
    n = A.shape[0]
    S = type(A).zeros(n, n)
    for i in range(n):
        for j in range(i + 1):
            S[i, j] = A[i, j]
            S[j, i] = A[i, j]
    return S


def inertia_to_parent(R, p, I):
    """twist_map(R, p).T @ I @ twist_map(R, p) for a symmetric 6×6 inertia I (twist order
    (v, ω)) of the child frame at (R, p): the same inertia about the parent frame.

    With I = [[M, H], [Hᵀ, N]]: rotate the blocks (R M Rᵀ, R H Rᵀ, R N Rᵀ), then
    :func:`translate_inertia`. Only the 21 unique entries are formed.
    """
    M = symmetric_lower(R @ I[0:3, 0:3] @ R.T)
    H = R @ I[0:3, 3:6] @ R.T
    N = symmetric_lower(R @ I[3:6, 3:6] @ R.T)
    return translate_inertia(p, ca.vertcat(ca.horzcat(M, H), ca.horzcat(H.T, N)))


def translate_inertia(p, I):
    """inertia_to_parent(1, p, I): a symmetric inertia of a frame at p (parent axes) about
    the parent's origin. With P = [p]×: H' = H − M P, N' = N + P H' + (P H)ᵀ."""
    M, H, N = I[0:3, 0:3], I[0:3, 3:6], I[3:6, 3:6]
    P = skew(p)
    H2 = H - M @ P
    N2 = symmetric_lower(N + P @ H2 + (P @ H).T)
    return ca.vertcat(ca.horzcat(M, H2), ca.horzcat(H2.T, N2))


def rotate_inertia_about(axis, c, s, I):
    """inertia_to_parent(R, 0, I) for R the rotation about the coordinate axis ``axis``
    (0, 1, 2 for x, y, z) of cosine c and sine s, by the double-angle form: in the plane
    (i, j) of the rotation a 2×2 block B becomes B + [[−t, r], [r, t]] with
    t = s² (B_ii − B_jj) + cs (B_ij + B_ji), r = cs (B_ii − B_jj) − s² (B_ij + B_ji),
    the rows and columns of the axis turn by (c, s), and the axis entry is unchanged.
    """
    i, j = (axis + 1) % 3, (axis + 2) % 3
    ss, cs = s * s, c * s

    def block(B, sym):
        out = ca.SX(B)
        delta = B[i, i] - B[j, j]
        sigma = 2 * B[i, j] if sym else B[i, j] + B[j, i]
        t = ss * delta + cs * sigma
        r = cs * delta - ss * sigma
        out[i, i] = B[i, i] - t
        out[j, j] = B[j, j] + t
        out[i, j] = B[i, j] + r
        out[j, i] = B[j, i] + r
        out[i, axis] = c * B[i, axis] - s * B[j, axis]
        out[j, axis] = s * B[i, axis] + c * B[j, axis]
        out[axis, i] = c * B[axis, i] - s * B[axis, j]
        out[axis, j] = s * B[axis, i] + c * B[axis, j]
        return symmetric_lower(out) if sym else out

    M = block(I[0:3, 0:3], True)
    H = block(I[0:3, 3:6], False)
    N = block(I[3:6, 3:6], True)
    return ca.vertcat(ca.horzcat(M, H), ca.horzcat(H.T, N))


def force_cross(V, F):
    """V ×* F = (ω × f, v × f + ω × n): rate of a wrench F carried by a frame of twist V."""
    v, w, f, n = V[0:3], V[3:6], F[0:3], F[3:6]
    return ca.vertcat(skew(w) @ f, skew(v) @ f + skew(w) @ n)
