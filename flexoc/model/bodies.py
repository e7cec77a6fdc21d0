"""One link as a body: its kinetic energy, distal frame and generalised inertia forces.

A link i carries a body frame (X_b Y_b Z_b)_i at its proximal end, x along the undeformed
neutral axis, moving with twist V = (v, ω) (body coordinates), and N_i modal coordinates
δ. Everything the chain needs from a link is a function of (δ, ξ) with ξ = (V, δ̇):

* kinetic energy T(δ, ξ) — exact for the full deformed field (foreshortening included,
  no truncation in δ), plus the lumped joint mass at η = 0 and the rigid tip body;
* the distal frame E(δ) = (R_E, p_E) of the deformed tip, R_E by the Cayley map of the
  tip rotation vector (the paper's E_i is its first-order form);
* the linear map ξ → V_distal (twist of the distal frame);
* the generalised inertia force F(δ, ξ, ξ̇) = (wrench on the frame, modal forces), from
  the Euler–Poincaré/Hamel equations of the body, by AD of T.

Rigid links are the case N = 0 with a constant 6×6 spatial inertia.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .modes import ModalData
from .spatial import cayley, skew, spatial_inertia, twist_map


class LinkBody:
    """Symbolic model of one link (see module docstring).

    Parameters
    ----------
    link : LinkSpec
    modal : ModalData or None (rigid link)
    joint_mass, tip_mass : float or casadi.SX — lumped masses (kg), possibly symbolic
    foreshortening : bool — keep the second-order axial term x_jk (eq. 8–9)
    """

    def __init__(self, link, modal: ModalData | None, joint_mass, tip_mass, foreshortening: bool):
        self.spec = link
        self.modal = modal
        self.n = 0 if modal is None else modal.n
        self.joint_mass = joint_mass
        self.tip_mass = tip_mass
        self.foreshortening = foreshortening and modal is not None and len(modal.pairs) > 0
        self.length = float(link.length)

    # ---------------------------------------------------------------- geometry
    def distal(self, delta):
        """(R_E, p_E): pose of the deformed distal frame in the link frame."""
        L = self.length
        if self.n == 0:
            return ca.DM.eye(3), ca.DM([L, 0.0, 0.0])
        md = self.modal
        p = ca.SX.zeros(3, 1)
        p[0] = L
        for i in md.trans:
            d = md.modes[i].direction
            p[d] = p[d] + delta[i]
        if self.foreshortening:
            p[0] = p[0] - self._pair_sum(delta, delta, md.tip_pairs)
        theta = ca.DM(md.tip_rot) @ delta
        return cayley(theta), p

    def _pair_sum(self, a, b, weights):
        """½ Σ_jk a_j b_k x_jk over all ordered (j, k), given the j ≤ k table ``weights``."""
        s = 0
        for (j, k), w in zip(self.modal.pairs, weights):
            s = s + (0.5 * w * a[j] * b[k] if j == k else 0.5 * w * (a[j] * b[k] + a[k] * b[j]))
        return s

    def distal_maps(self, delta):
        """(A, J): V_distal = A V + J δ̇ (6×6 and 6×N)."""
        R, p = self.distal(delta)
        A = twist_map(R, p) if self.n else twist_map(ca.DM.eye(3), p)
        if self.n == 0:
            return A, ca.SX.zeros(6, 0)
        dp = ca.jacobian(p, delta)
        Rt = R.T
        cols_w = []
        for k in range(self.n):
            dR = ca.jacobian(ca.vec(R), delta[k]).reshape((3, 3))
            W = Rt @ dR
            cols_w.append(0.5 * ca.vertcat(W[2, 1] - W[1, 2], W[0, 2] - W[2, 0], W[1, 0] - W[0, 1]))
        J = ca.vertcat(Rt @ dp, ca.horzcat(*cols_w))
        return A, J

    # ---------------------------------------------------------------- energies
    def coefficient(self, delta):
        """C(δ) (3 × B−1): p(η) = C(δ) ψ(η)[1:] with ψ = [1, η, Φ_trans..., x_jk...]."""
        md = self.modal
        nb = 1 + len(md.trans) + (len(md.pairs) if self.foreshortening else 0)
        C = ca.SX.zeros(3, nb)
        C[0, 0] = 1.0
        for c, i in enumerate(md.trans):
            C[md.modes[i].direction, 1 + c] = delta[i]
        if self.foreshortening:
            off = 1 + len(md.trans)
            for c, (j, k) in enumerate(md.pairs):
                C[0, off + c] = -0.5 * delta[j] * delta[k] if j == k else -delta[j] * delta[k]
        return C

    def gram(self):
        """Gram matrix of the basis including the lumped joint mass at η = 0."""
        md = self.modal
        nb = 2 + len(md.trans) + (len(md.pairs) if self.foreshortening else 0)
        G = ca.SX(ca.DM(md.gram[:nb, :nb]))
        G[0, 0] = G[0, 0] + self.joint_mass
        return G

    def tip_inertia(self):
        return spatial_inertia(self.tip_mass, np.zeros(3), np.asarray(self.spec.tip_inertia, dtype=float))

    def rigid_inertia(self):
        """6×6 inertia about the link frame of a rigid link, joint mass included."""
        s = self.spec
        M = spatial_inertia(float(s.mass), np.asarray(s.com, dtype=float), np.asarray(s.inertia, dtype=float))
        return M + spatial_inertia(self.joint_mass, np.zeros(3), np.zeros((3, 3)))

    def kinetic(self, delta, xi):
        """Kinetic energy (J) of the link, its joint mass and its tip body."""
        v, w, ddot = xi[0:3], xi[3:6], xi[6:]
        if self.n == 0:
            V = xi[0:6]
            T = 0.5 * ca.dot(V, self.rigid_inertia() @ V)
        else:
            md = self.modal
            C = self.coefficient(delta)
            Cdot = ca.jtimes(C, delta, ddot)
            D = ca.horzcat(v, skew(w) @ C + Cdot)
            T = 0.5 * ca.trace(D @ self.gram() @ D.T)
            tw = ca.vertcat(w[0], *[ddot[i] for i in md.torsion])
            T = T + 0.5 * ca.dot(tw, ca.DM(md.torsion_gram) @ tw)
        A, J = self.distal_maps(delta)
        Vd = A @ xi[0:6] + (J @ ddot if self.n else 0)
        return T + 0.5 * ca.dot(Vd, self.tip_inertia() @ Vd)

    def mass_and_first_moment(self, delta):
        """(m, s): total mass (kg, beam + joint mass, tip excluded) and ∫ p dm (kg·m) in
        the link frame."""
        if self.n == 0:
            s = self.spec
            return float(s.mass) + self.joint_mass, float(s.mass) * ca.DM(np.asarray(s.com, dtype=float))
        G = self.gram()
        return G[0, 0], self.coefficient(delta) @ G[1:, 0]

    def elastic(self, delta):
        """Strain energy ½ δᵀ K δ (J) of the link (eqs. 15–19)."""
        if self.n == 0:
            return 0
        return 0.5 * ca.dot(delta, ca.DM(self.modal.stiffness) @ delta)

    def stiffness_force(self, delta):
        if self.n == 0:
            return ca.SX.zeros(0, 1)
        return ca.DM(self.modal.stiffness) @ delta

    # ---------------------------------------------------------------- dynamics
    def inertia_terms(self, delta, xi):
        """(M_b(δ), b(δ, ξ)) with inertia force = M_b ξ̇ + b (see :meth:`inertia_force`).

        T is quadratic in ξ, so M_b = ∂²T/∂ξ² (a smaller graph than ∂F/∂ξ̇) and b is the
        inertia force at ξ̇ = 0.
        """
        d = ca.SX.sym("d", self.n)
        x = ca.SX.sym("x", 6 + self.n)
        Mb = ca.hessian(self.kinetic(d, x), x)[0]
        Mb = ca.substitute([Mb], [d, x], [ca.vec(delta), ca.vec(xi)])[0]
        return Mb, self.inertia_force(delta, xi, ca.DM.zeros(6 + self.n))

    def inertia_force(self, delta, xi, xidot):
        """Generalised inertia force (6 + N): wrench (f, n) on the link frame and modal
        forces, from the reduced Euler–Lagrange equations of T(δ, V, δ̇):

            f = d/dt ∂T/∂v + ω × ∂T/∂v
            n = d/dt ∂T/∂ω + ω × ∂T/∂ω + v × ∂T/∂v
            Q = d/dt ∂T/∂δ̇ − ∂T/∂δ
        """
        d = ca.SX.sym("d", self.n)
        x = ca.SX.sym("x", 6 + self.n)
        xd = ca.SX.sym("xd", 6 + self.n)
        T = self.kinetic(d, x)
        px = ca.gradient(T, x)
        dpx = ca.jtimes(px, ca.vertcat(d, x), ca.vertcat(x[6:], xd))
        v, w = x[0:3], x[3:6]
        pv, pw = px[0:3], px[3:6]
        f = dpx[0:3] + ca.cross(w, pv)
        n = dpx[3:6] + ca.cross(w, pw) + ca.cross(v, pv)
        parts = [f, n]
        if self.n:
            parts.append(dpx[6:] - ca.gradient(T, d))
        F = ca.vertcat(*parts)
        return ca.substitute([F], [d, x, xd], [ca.vec(delta), ca.vec(xi), ca.vec(xidot)])[0]
