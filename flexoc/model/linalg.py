"""Dense linear algebra written into the expression graph."""

from __future__ import annotations

import casadi as ca


def cholesky_solve(M, b):
    """Solve M X = B for a symmetric positive definite M by an unpivoted LLᵀ, unrolled in SX.

    Cholesky is backward stable for SPD matrices, unlike the graph's generic symbolic
    QR/LU, and the mass matrix of a mechanical system is SPD: this keeps the digits on
    long chains. The factor is built once for all columns of B; n³/6 multiplications and
    n square roots.
    """
    n = M.shape[0]
    L = [[None] * n for _ in range(n)]
    inv = [None] * n
    for j in range(n):
        s = M[j, j]
        for k in range(j):
            s = s - L[j][k] * L[j][k]
        L[j][j] = ca.sqrt(s)
        inv[j] = 1.0 / L[j][j]
        for i in range(j + 1, n):
            t = M[i, j]
            for k in range(j):
                t = t - L[i][k] * L[j][k]
            L[i][j] = t * inv[j]
    cols = []
    for c in range(b.shape[1]):
        y = [None] * n
        for i in range(n):
            t = b[i, c]
            for k in range(i):
                t = t - L[i][k] * y[k]
            y[i] = t * inv[i]
        x = [None] * n
        for i in reversed(range(n)):
            t = y[i]
            for k in range(i + 1, n):
                t = t - L[k][i] * x[k]
            x[i] = t * inv[i]
        cols.append(ca.vertcat(*x))
    return ca.horzcat(*cols)
