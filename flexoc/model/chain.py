"""The chain: coordinates, symbolic parameters and the two formulations of the dynamics.

Generalised coordinates (paper eq. 23), joint by joint: ``q{i}_motor, q{i}_link`` for a
flexible joint (Spong's model: motor angle q_i1 after the gearbox, link angle q_i2, spring
k_i and damper c_i between them, reflected rotor inertia n_i² J_ri on the motor side) or
``q{i}`` for a rigid one, followed by the modal coordinates ``d{i}_{j}`` of link i.

Two independent routes to M(q) q̈ + h(q, q̇) = S τ:

* :func:`lagrange_terms` — the reference: the Lagrangian L = K − V of the whole chain
  (eq. 24) written from the homogeneous transforms W_i (eq. 3), differentiated by CasADi
  AD. Gravity comes from the potential (eq. 21), springs from V, dampers from a
  Rayleigh function. Its graph grows about as n³.
* :func:`recursive_inverse_dynamics` — a Newton–Euler recursion over the chain with
  modal coordinates (a recursive Lagrangian in the spirit of Book's): twists and their
  rates outward, body inertia forces by the Euler–Poincaré equations of each link,
  wrenches inward, projected on joint axes and on the distal-frame Jacobians of the
  modal coordinates. Gravity enters as a base acceleration −g. Linear in n.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .bodies import LinkBody
from .linalg import cholesky_solve
from .modes import modal_data
from .spatial import axis_rotation, compose, rpy_matrix, twist_map

GRAVITY_NAMES = ("gravity.x", "gravity.y", "gravity.z")


@dataclass
class Layout:
    """Where each joint's and link's coordinates sit in q."""

    names: list = field(default_factory=list)
    motor: list = field(default_factory=list)    # index of the actuated coordinate of joint i
    link: list = field(default_factory=list)     # index of the link angle of joint i
    flexible: list = field(default_factory=list)
    deltas: list = field(default_factory=list)   # slice of link i's modal coordinates

    @property
    def nq(self) -> int:
        return len(self.names)


def make_layout(spec, modals) -> Layout:
    lay = Layout()
    for i, (joint, md) in enumerate(zip(spec.joints, modals), start=1):
        if joint.flexible:
            lay.motor.append(lay.nq)
            lay.names.append(f"q{i}_motor")
            lay.link.append(lay.nq)
            lay.names.append(f"q{i}_link")
        else:
            lay.motor.append(lay.nq)
            lay.link.append(lay.nq)
            lay.names.append(f"q{i}")
        lay.flexible.append(bool(joint.flexible))
        n = 0 if md is None else md.n
        lay.deltas.append(slice(lay.nq, lay.nq + n))
        lay.names.extend(f"d{i}_{j}" for j in range(1, n + 1))
    return lay


class Parameters:
    """Values of the chain that may be symbolic (see RobotSpec.parameters).

    ``value(path)`` returns the SX entry of p for a declared parameter, else the float.
    """

    def __init__(self, spec):
        self.spec = spec
        names = []
        for path in spec.parameters:
            names.extend(GRAVITY_NAMES if path == "gravity" else [path])
        self.names = names
        self.p = ca.SX.sym("p", len(names))
        self.default = np.array([self._numeric(n) for n in names], dtype=float)

    def _numeric(self, name):
        if name in GRAVITY_NAMES:
            return float(self.spec.gravity[GRAVITY_NAMES.index(name)])
        kind, idx, key = name.split(".")
        item = (self.spec.joints if kind == "joints" else self.spec.links)[int(idx) - 1]
        return float(getattr(item, key))

    def value(self, name):
        if name in self.names:
            return self.p[self.names.index(name)]
        return self._numeric(name)

    def gravity(self):
        return ca.vertcat(*[self.value(n) for n in GRAVITY_NAMES]) if "gravity" in self.spec.parameters \
            else ca.DM(np.asarray(self.spec.gravity, dtype=float))

    def joint(self, i, key):
        return self.value(f"joints.{i}.{key}")


class Chain:
    """Symbolic chain built once from a RobotSpec: layout, bodies, parameters."""

    def __init__(self, spec):
        self.spec = spec
        self.modals = [None if lk.rigid else modal_data(lk, spec.foreshortening) for lk in spec.links]
        self.layout = make_layout(spec, self.modals)
        self.params = Parameters(spec)
        self.bodies = []
        for i, (lk, md) in enumerate(zip(spec.links, self.modals), start=1):
            self.bodies.append(LinkBody(lk, md, self.params.joint(i, "mass"),
                                        self.params.value(f"links.{i}.tip_mass"), spec.foreshortening))
        self.origins = [(ca.DM(rpy_matrix(j.rpy)), ca.DM(np.asarray(j.xyz, dtype=float))) for j in spec.joints]
        n = self.layout.nq
        self.q = ca.SX.sym("q", n)
        self.v = ca.SX.sym("v", n)
        self.a = ca.SX.sym("a", n)
        self.tau = ca.SX.sym("tau", len(spec.joints))

    # --------------------------------------------------------------- kinematics
    def joint_transform(self, i, q_link):
        """(R, p) of link i's frame in the previous link's distal frame (0-based i)."""
        R0, p0 = self.origins[i]
        return R0 @ axis_rotation(self.spec.joints[i].axis, q_link), p0

    def frames(self, q):
        """List of (name, (R, p)) of every link's proximal and distal frame, base frame."""
        lay = self.layout
        out = []
        T = (ca.DM.eye(3), ca.DM.zeros(3, 1))
        for i, body in enumerate(self.bodies):
            T = compose(T, self.joint_transform(i, q[lay.link[i]]))
            out.append((f"link{i + 1}", T))
            T = compose(T, body.distal(q[lay.deltas[i]]))
            out.append((f"link{i + 1}_distal", T))
        return out

    # --------------------------------------------------------------- Lagrangian
    def energies(self, q, v):
        """(kinetic, elastic, gravity) energies (J) written from the transforms (eqs. 10–21)."""
        lay = self.layout
        g = self.params.gravity()
        T = 0
        Vg = 0
        Ve = 0
        frames = dict(self.frames(q))
        for i, body in enumerate(self.bodies):
            R, p = frames[f"link{i + 1}"]
            Rd_, pd_ = frames[f"link{i + 1}_distal"]
            dR = ca.jtimes(R, q, v)
            dp = ca.jtimes(p, q, v)
            W = R.T @ dR
            V = ca.vertcat(R.T @ dp, 0.5 * ca.vertcat(W[2, 1] - W[1, 2], W[0, 2] - W[2, 0], W[1, 0] - W[0, 1]))
            delta = q[lay.deltas[i]]
            T = T + body.kinetic(delta, ca.vertcat(V, v[lay.deltas[i]]))
            m, s = body.mass_and_first_moment(delta)
            Vg = Vg - ca.dot(g, m * p + R @ s) - body.tip_mass * ca.dot(g, pd_)
            Ve = Ve + body.elastic(delta)
            j = i + 1
            T = T + 0.5 * self._rotor(j) * v[lay.motor[i]] ** 2
            if lay.flexible[i]:
                Ve = Ve + 0.5 * self.params.joint(j, "stiffness") * (q[lay.link[i]] - q[lay.motor[i]]) ** 2
        return T, Ve, Vg

    def _rotor(self, j):
        """Reflected rotor inertia n_j² J_rj (kg·m²) of joint j (1-based)."""
        return self.spec.joints[j - 1].gear_ratio ** 2 * self.params.joint(j, "rotor_inertia")

    def dissipation(self, v):
        """Rayleigh function ½ Σ c_i (q̇_i1 − q̇_i2)² of the joint dampers (W)."""
        lay = self.layout
        D = 0
        for i in range(len(self.bodies)):
            if lay.flexible[i]:
                D = D + 0.5 * self.params.joint(i + 1, "damping") * (v[lay.link[i]] - v[lay.motor[i]]) ** 2
        return D

    def input_matrix(self):
        S = np.zeros((self.layout.nq, len(self.bodies)))
        for i, m in enumerate(self.layout.motor):
            S[m, i] = 1.0
        return S

    # --------------------------------------------------------------- recursion
    def elastic_and_damping_forces(self, q, v):
        """∂V_e/∂q + ∂D/∂q̇, written out (springs of the joints, strain of the links)."""
        lay = self.layout
        Q = ca.SX.zeros(lay.nq, 1)
        for i, body in enumerate(self.bodies):
            if body.n:
                Q[lay.deltas[i]] = body.stiffness_force(q[lay.deltas[i]])
            if lay.flexible[i]:
                k = self.params.joint(i + 1, "stiffness")
                c = self.params.joint(i + 1, "damping")
                m, lk = lay.motor[i], lay.link[i]
                f = k * (q[m] - q[lk]) + c * (v[m] - v[lk])
                Q[m] = Q[m] + f
                Q[lk] = Q[lk] - f
        return Q


def lagrange_terms(chain: Chain):
    """(M, h) by AD of the Lagrangian, as SX expressions of (chain.q, chain.v, p)."""
    q, v = chain.q, chain.v
    T, Ve, Vg = chain.energies(q, v)
    dT = ca.gradient(T, v)
    M = ca.jacobian(dT, v)
    h = ca.jtimes(dT, q, v) - ca.gradient(T, q) + ca.gradient(Ve + Vg, q) + ca.gradient(chain.dissipation(v), v)
    return M, h


def recursive_inverse_dynamics(chain: Chain, q, v, a):
    """Generalised forces M(q) a + h(q, v) by the recursion (see module docstring)."""
    lay = chain.layout
    nb = len(chain.bodies)
    g = chain.params.gravity()
    Q = ca.SX.zeros(lay.nq, 1)
    # outward pass: twist V and its rate of every link frame
    Vp = ca.SX.zeros(6, 1)                   # twist of the parent's distal frame
    Vdp = ca.vertcat(-g, ca.DM.zeros(3, 1))  # its rate; base accelerates at −g (gravity)
    xis, xidots, maps = [], [], []
    for i, body in enumerate(chain.bodies):
        il = lay.link[i]
        R, p = chain.joint_transform(i, q[il])
        B = twist_map(R, p)
        axis = ca.DM(np.asarray(chain.spec.joints[i].axis, dtype=float))
        s = ca.vertcat(ca.DM.zeros(3, 1), axis)
        V = B @ Vp + s * v[il]
        # d/dt (B(q) Vp) = B V̇p + (∂B/∂q q̇) Vp, the derivative of B by AD
        Vd = B @ Vdp + _dmap(B, q[il], v[il]) @ Vp + s * a[il]
        d = q[lay.deltas[i]]
        dd = v[lay.deltas[i]]
        ddd = a[lay.deltas[i]]
        xi = ca.vertcat(V, dd)
        xid = ca.vertcat(Vd, ddd)
        xis.append(xi)
        xidots.append(xid)
        A, J = body.distal_maps(d)
        maps.append((B, s, A, J))
        Vp = A @ V + (J @ dd if body.n else 0)
        Vdp = A @ Vd + (J @ ddd if body.n else 0) + (_dmap_vec(A, d, dd) @ V + _dmap_vec(J, d, dd) @ dd
                                                    if body.n else 0)
    # inward pass
    Fchild = ca.SX.zeros(6, 1)               # wrench of the child link, on the distal frame
    for i in reversed(range(nb)):
        body = chain.bodies[i]
        B, s, A, J = maps[i]
        d = q[lay.deltas[i]]
        F = body.inertia_force(d, xis[i], xidots[i])
        wrench = F[0:6] + A.T @ Fchild
        if body.n:
            Q[lay.deltas[i]] = F[6:] + J.T @ Fchild
        Q[lay.link[i]] = ca.dot(s, wrench)
        Fchild = B.T @ wrench
    for i in range(nb):
        m = lay.motor[i]
        Q[m] = Q[m] + chain._rotor(i + 1) * a[m]
    return Q + chain.elastic_and_damping_forces(q, v)


def articulated_forward_dynamics(chain: Chain, q, v, tau):
    """q̈ from (q, q̇, τ) by an articulated-body recursion generalised to flexible links.

    Each link's velocity is ξ_i = (V_i, δ̇_i). Inward, the articulated inertia of the
    subtree in ξ_i-space is condensed on the modal rows (no external modal force) to a
    6×6 inertia of the link frame, then on the joint axis (joint torque known); outward,
    the accelerations follow. For a flexible joint (Spong) the rotor decouples: its
    acceleration is (τ − k(q1 − q2) − c(q̇1 − q̇2)) / (n² J_r) and the link side is driven
    by the spring and damper torque. Linear in the number of links.
    """
    lay = chain.layout
    nb = len(chain.bodies)
    g = chain.params.gravity()
    acc = [None] * lay.nq
    joint_torque, armature = [], []
    for i in range(nb):
        m, lk = lay.motor[i], lay.link[i]
        B = chain._rotor(i + 1)
        if lay.flexible[i]:
            k = chain.params.joint(i + 1, "stiffness")
            c = chain.params.joint(i + 1, "damping")
            spring = k * (q[m] - q[lk]) + c * (v[m] - v[lk])
            acc[m] = (tau[i] - spring) / B
            joint_torque.append(spring)
            armature.append(0)
        else:
            joint_torque.append(tau[i])
            armature.append(B)
    # outward: velocities and velocity-product accelerations
    Vp = ca.SX.zeros(6, 1)
    Xs, cs, ss, terms, xis = [], [], [], [], []
    parent_map = None        # [A, J] of the parent, maps ξ_parent -> distal twist
    parent_xi = None
    for i, body in enumerate(chain.bodies):
        il = lay.link[i]
        R, p = chain.joint_transform(i, q[il])
        Bm = twist_map(R, p)
        axis = ca.DM(np.asarray(chain.spec.joints[i].axis, dtype=float))
        s = ca.vertcat(ca.DM.zeros(3, 1), axis)
        if parent_map is None:
            X = Bm
            c = ca.SX.zeros(6, 1)
        else:
            X = Bm @ parent_map
            c = _dmap(Bm, q[il], v[il]) @ Vp + Bm @ parent_rate
        V = (X @ parent_xi if parent_xi is not None else ca.SX.zeros(6, 1)) + s * v[il]
        d = q[lay.deltas[i]]
        dd = v[lay.deltas[i]]
        xi = ca.vertcat(V, dd)
        Mb, b = body.inertia_terms(d, xi)
        if body.n:
            b[6:] = b[6:] + body.stiffness_force(d)
        A, J = body.distal_maps(d)
        parent_map = ca.horzcat(A, J) if body.n else A
        Vp = A @ V + (J @ dd if body.n else 0)
        parent_rate = (_dmap_vec(A, d, dd) @ V + _dmap_vec(J, d, dd) @ dd) if body.n else ca.SX.zeros(6, 1)
        parent_xi = xi
        Xs.append(X)
        cs.append(c)
        ss.append(s)
        terms.append([Mb, b])
        xis.append(xi)
    # inward: articulated inertias
    cond = [None] * nb
    for i in reversed(range(nb)):
        body = chain.bodies[i]
        IA, pA = terms[i]
        n = body.n
        if n:
            Ivv, Ivd, Idv, Idd = IA[0:6, 0:6], IA[0:6, 6:], IA[6:, 0:6], IA[6:, 6:]
            Kd = cholesky_solve(Idd, ca.horzcat(Idv, pA[6:]))      # I_δδ⁻¹ [I_δV, p_δ]
            Ibar = Ivv - Ivd @ Kd[:, 0:6]
            pbar = pA[0:6] - Ivd @ Kd[:, 6]
        else:
            Kd = None
            Ibar, pbar = IA, pA
        Ibar = 0.5 * (Ibar + Ibar.T)
        s, c, X = ss[i], cs[i], Xs[i]
        Is = Ibar @ s
        D = ca.dot(s, Is) + armature[i]
        u = joint_torque[i] - ca.dot(s, Ibar @ c + pbar)
        cond[i] = (Kd, Is, D, u)
        if i > 0:
            Ia = Ibar - (Is @ Is.T) / D
            pa = pbar + Ibar @ c + Is * (u / D)
            terms[i - 1][0] = terms[i - 1][0] + X.T @ Ia @ X
            terms[i - 1][1] = terms[i - 1][1] + X.T @ pa
    # outward: accelerations
    xid_parent = ca.vertcat(-g, ca.DM.zeros(3, 1))
    for i, body in enumerate(chain.bodies):
        Kd, Is, D, u = cond[i]
        X, s, c = Xs[i], ss[i], cs[i]
        Xa = X @ xid_parent
        qdd = (u - ca.dot(Is, Xa)) / D
        acc[lay.link[i]] = qdd
        Vd = Xa + c + s * qdd
        if body.n:
            dd = -(Kd[:, 0:6] @ Vd + Kd[:, 6])
            for k, idx in enumerate(range(lay.deltas[i].start, lay.deltas[i].stop)):
                acc[idx] = dd[k]
            xid_parent = ca.vertcat(Vd, dd)
        else:
            xid_parent = Vd
    return ca.vertcat(*acc)


def _dmap(Mx, x, xdot):
    """Time derivative of a matrix that depends on the scalar x."""
    return ca.jacobian(ca.vec(Mx), x).reshape(Mx.shape) * xdot


def _dmap_vec(Mx, x, xdot):
    """Time derivative of a matrix that depends on the vector x: Σ_k ∂M/∂x_k ẋ_k."""
    if Mx.numel() == 0:
        return Mx
    return ca.jtimes(ca.vec(Mx), x, xdot).reshape(Mx.shape)
