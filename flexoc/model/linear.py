"""Linearisation of the equations of motion about any state, and what follows from it:
state-space models, natural frequencies about rest or about a steady spin, Campbell
diagrams.

About a state (q, q̇, τ) with accelerations a = q̈(q, q̇, τ), a perturbation (Δq, Δq̇, Δτ)
obeys

    M Δq̈ + G Δq̇ + K Δq = S Δτ,
    M = M(q),  G = ∂(M a + h)/∂q̇  (joint damping + gyroscopic/Coriolis),
    K = ∂(M a + h)/∂q  (elastic, gravity, centrifugal and the ∂M/∂q·a terms),

exact first-order terms by AD of the recursive inverse dynamics. Coordinates held by the
drive (a locked motor, or a joint spinning at a prescribed rate) leave the system.

Units: M in kg, kg·m, kg·m² per coordinate pair; G in N·s/m ... (force per velocity);
K in N/m, N·m/rad ...; frequencies in Hz, spin rates in rad/s.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.linalg

from ..errors import ModelError, SolverError


@dataclass(frozen=True)
class LinearModel:
    """A linearisation about (q, v, τ) (see the module docstring); fields in SI units.

    Attributes
    ----------
    q, v, tau, p : the state, torques and parameters linearised about
    coordinates : names of the coordinates kept (the order of M, G, K)
    M, G, K : (n, n) mass, velocity (damping + gyroscopic) and stiffness matrices
    S : (n, nu) input matrix of the kept coordinates
    A, B, C, D : state space ẋ = A x + B u, y = C x + D u with x = (Δq, Δq̇) of the kept
        coordinates, u = Δτ
    state_names, input_names, output_names : names of x, u and y
    """

    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    p: np.ndarray
    coordinates: tuple
    M: np.ndarray
    G: np.ndarray
    K: np.ndarray
    S: np.ndarray
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    state_names: tuple
    input_names: tuple
    output_names: tuple

    def eigenvalues(self) -> np.ndarray:
        """Eigenvalues of A (1/s), i.e. of the quadratic problem (s² M + s G + K) x = 0."""
        return np.linalg.eigvals(self.A)

    def frequencies(self) -> np.ndarray:
        """Natural frequencies (Hz, ascending) of the oscillatory modes: |s|/2π of the
        eigenvalues with Im s > 0 (undamped: the frequencies; damped: the undamped
        natural frequency of each pair), and 0.0 for each rigid-body mode (s = 0)."""
        return self.modes()[0]

    def modes(self) -> tuple[np.ndarray, np.ndarray]:
        """(f, shapes): the frequencies of :meth:`frequencies` and, column by column, the
        coordinate part of each mode's eigenvector (unit norm, largest entry real and
        positive; a rigid-body mode's column is its null vector of K)."""
        s, X = np.linalg.eig(self.A)
        n = len(self.coordinates)
        scale = max(1.0, float(np.max(np.abs(s)))) if s.size else 1.0
        rigid = np.abs(s) < 1e-6 * scale
        osc = np.nonzero((s.imag > 1e-9 * scale) & ~rigid)[0]
        shapes = [X[:n, k] for k in osc]
        freqs = list(np.abs(s[osc]) / (2 * np.pi))
        n_rigid = int(np.sum(rigid)) // 2
        if n_rigid:
            null = scipy.linalg.null_space(self.K, rcond=1e-9)[:, :n_rigid]
            shapes += [null[:, k] for k in range(null.shape[1])]
            freqs += [0.0] * null.shape[1]
        order = np.argsort(freqs, kind="stable")
        out = np.zeros((n, len(order)))
        for c, k in enumerate(order):
            x = np.asarray(shapes[k])
            x = x * np.exp(-1j * np.angle(x[np.argmax(np.abs(x))]))
            out[:, c] = x.real / max(np.linalg.norm(x.real), 1e-300)
        return np.asarray(freqs)[order], out

    def mode_names(self, robot) -> list[str]:
        """For each mode of :meth:`modes`, the coordinate with the largest share of its
        shape, as in ``robot.coordinate_info()`` (e.g. ``"link 1 bending_z mode 1"``)."""
        meaning = {name: text for name, text, _ in robot.coordinate_info()}
        _, shapes = self.modes()
        names = []
        for c in range(shapes.shape[1]):
            k = int(np.argmax(np.abs(shapes[:, c])))
            names.append(meaning[self.coordinates[k]].split(" (")[0])
        return names


def _jacobian_functions(robot):
    """(ID, ∂ID/∂q, ∂ID/∂v) as one casadi.Function of (q, v, a, p), cached on the robot's
    function table."""
    return robot.functions["inverse_dynamics_jacobians"]


def build_inverse_dynamics_jacobians(robot) -> ca.Function:
    """casadi.Function (q, v, a, p) -> (Q, dQ/dq, dQ/dv, dQ/da) of the recursive inverse
    dynamics Q = M a + h (registered as ``robot.functions["inverse_dynamics_jacobians"]``)."""
    q, v, a = (ca.SX.sym(n, robot.nq) for n in "qva")
    p = ca.SX.sym("p", len(robot.parameters))
    Q = robot.functions["inverse_dynamics"](q, v, a, p)
    return ca.Function("inverse_dynamics_jacobians", [q, v, a, p],
                       [Q, ca.jacobian(Q, q), ca.jacobian(Q, v), ca.jacobian(Q, a)],
                       ["q", "v", "a", "p"], ["Q", "dQ_dq", "dQ_dv", "M"])


def _held(robot, locked: Sequence[str]) -> list[int]:
    idx = []
    for name in locked:
        if name not in robot.coordinates:
            raise ModelError(f"`locked`: unknown coordinate {name!r}; coordinates are {', '.join(robot.coordinates)}")
        idx.append(robot.coordinates.index(name))
    return idx


def linearize(robot, q, v=None, tau=None, p=None, *, outputs: Sequence[str] | None = None,
              locked: Sequence[str] = ()) -> LinearModel:
    """Linearise the robot about (q, v, τ) (see the module docstring).

    Parameters
    ----------
    q, v : coordinates and velocities (v default 0)
    tau : joint torques (N·m); default: the torques that make a = 0 possible in the
        actuated rows, i.e. S τ = (M a + h) with a from the unactuated rows at rest — for
        an equilibrium pass the holding torque explicitly or leave None (then a = q̈ is
        computed from τ = S⁺ h(q, v), which is exact at any static or steady state).
    p : parameter values (default the robot's)
    outputs : names of the output series y (coordinates, ``v_<coordinate>``,
        ``tip<i>_x|y|z`` — tip deflection of link i in its proximal frame, m —, or
        ``ee_x|y|z`` — the end effector, base frame, m); default: the kept coordinates
    locked : coordinates held by the drives (removed from the system)
    """
    q = robot.check_vector(q, robot.nq, "q")
    v = np.zeros(robot.nq) if v is None else robot.check_vector(v, robot.nq, "v")
    p = robot.p0 if p is None else robot.check_vector(p, len(robot.parameters), "p")
    S_full = robot.input_matrix()
    if tau is None:
        h = robot.bias(q, v, p)
        tau = np.linalg.lstsq(S_full, h, rcond=None)[0]
    tau = robot.check_vector(tau, robot.nu, "tau")
    a = robot.forward_dynamics(q, v, tau, p)
    _, dq, dv, M = (np.array(x) for x in _jacobian_functions(robot)(q, v, a, p))
    held = set(_held(robot, locked))
    keep = [k for k in range(robot.nq) if k not in held]
    M, G, K = (X[np.ix_(keep, keep)] for X in (M, dv, dq))
    S = S_full[keep]
    n = len(keep)
    Minv_K, Minv_G, Minv_S = (np.linalg.solve(M, X) for X in (K, G, S))
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv_K, -Minv_G]])
    B = np.vstack([np.zeros((n, robot.nu)), Minv_S])
    names = tuple(robot.coordinates[k] for k in keep)
    state_names = names + tuple("v_" + c for c in names)
    out_names = tuple(outputs) if outputs is not None else names
    C = output_matrix(robot, q, keep, out_names)
    return LinearModel(q, v, tau, p, names, M, G, K, S, A, B, C, np.zeros((len(out_names), robot.nu)), state_names,
                       tuple(f"tau_{i + 1}" for i in range(robot.nu)), out_names)


def output_matrix(robot, q, keep, names) -> np.ndarray:
    """C of the outputs ``names`` at q, on the state (Δq, Δq̇) of the kept coordinates."""
    n = len(keep)
    qs = ca.SX.sym("q", robot.nq)
    frames = robot.functions["frames"](q=qs)
    rows = []
    for name in names:
        row = np.zeros(2 * n)
        if name in robot.coordinates:
            k = robot.coordinates.index(name)
            if k not in keep:
                raise ModelError(f"output {name!r} is a locked coordinate")
            row[keep.index(k)] = 1.0
        elif name.startswith("v_") and name[2:] in robot.coordinates:
            k = robot.coordinates.index(name[2:])
            if k not in keep:
                raise ModelError(f"output {name!r} is the rate of a locked coordinate")
            row[n + keep.index(k)] = 1.0
        else:
            y = _point_output(robot, qs, frames, name)
            J = np.array(ca.Function("J", [qs], [ca.jacobian(y, qs)])(q)).ravel()
            row[:n] = J[keep]
        rows.append(row)
    return np.array(rows).reshape(len(names), 2 * n)


def _point_output(robot, qs, frames, name):
    axes = {"x": 0, "y": 1, "z": 2}
    if name[-2:-1] == "_" and name[-1] in axes:
        base, ax = name[:-2], axes[name[-1]]
        if base == "ee":
            return frames[robot.frame_names[-1]][ax, 3]
        if base.startswith("tip") and base[3:].isdigit() and 1 <= int(base[3:]) <= robot.nu:
            return robot.tip_deflection_expr(qs, int(base[3:]))[ax]
    raise ModelError(f"unknown output {name!r}; outputs are coordinates, v_<coordinate>, tip<i>_x|y|z (i = 1.."
                     f"{robot.nu}) and ee_x|y|z")


# ---------------------------------------------------------------------- steady spin
def spinning_state(robot, spin: Mapping[int, float], q=None, p=None, *, tol: float = 1e-12,
                   max_iter: int = 50) -> tuple[np.ndarray, np.ndarray]:
    """(q, v) of the relative equilibrium where each joint j of ``spin`` turns at the
    constant rate spin[j] (rad/s, held by its drive) and everything else is at rest
    relative to it: the link angles of flexible joints and the modal coordinates balance
    the centrifugal, gravity and elastic forces, h(q, v) = 0 in those rows (Newton's
    method from q, default the robot's q0; joints not spinning hold their angle).

    Such a state exists when gravity does not turn with the spinning links (gravity
    along the spin axis, or none)."""
    q = robot.q0() if q is None else robot.check_vector(q, robot.nq, "q").copy()
    p = robot.p0 if p is None else robot.check_vector(p, len(robot.parameters), "p")
    v = np.zeros(robot.nq)
    for j, rate in spin.items():
        if not (isinstance(j, (int, np.integer)) and 1 <= j <= robot.nu):
            raise ModelError(f"`spin`: joint {j!r} does not exist; joints are 1..{robot.nu}")
        v[robot.motor_indices[j - 1]] = float(rate)
        v[robot.link_indices[j - 1]] = float(rate)
    flexible = [i for i, joint in enumerate(robot.spec.joints) if joint.flexible]
    free = [robot.link_indices[i] for i in flexible] + [k for j in range(1, robot.nu + 1)
                                                        for k in robot.modal_indices(j)]
    free = sorted(set(free) - {robot.motor_indices[j - 1] for j in spin})
    if not free:
        return q, v
    fn = _jacobian_functions(robot)
    zero = np.zeros(robot.nq)
    for _ in range(max_iter):
        Q, dq = (np.array(x) for x in fn(q, v, zero, p)[:2])
        r = Q.ravel()[free]
        if np.max(np.abs(r)) <= tol * max(1.0, np.max(np.abs(Q))):
            return q, v
        q[free] -= np.linalg.solve(dq[np.ix_(free, free)], r)
    raise SolverError(f"no steady state found for the spin {dict(spin)} rad/s (residual {np.max(np.abs(r)):.3g} after "
                      f"{max_iter} Newton steps): gravity may turn with the spinning links, or the spin may exceed a "
                      "critical speed")


def spin_frequencies(robot, spin: Mapping[int, float], q=None, p=None, *, motors: str = "free") -> np.ndarray:
    """Natural frequencies (Hz) about the steady spin ``spin`` ({joint: rate, rad/s}):
    the spinning joints are held at their rate by their drives (their actuated
    coordinate, and for a flexible joint the spring's motor side, leave the system);
    ``motors="locked"`` holds the other motors too."""
    return spin_model(robot, spin, q, p, motors=motors).frequencies()


def spin_model(robot, spin: Mapping[int, float], q=None, p=None, *, motors: str = "free") -> LinearModel:
    """The :class:`LinearModel` about the steady spin ``spin`` (see :func:`spin_frequencies`)."""
    q, v = spinning_state(robot, spin, q, p)
    locked = [robot.coordinates[robot.motor_indices[j - 1]] for j in spin]
    if motors == "locked":
        locked = [robot.coordinates[k] for k in robot.motor_indices]
    elif motors != "free":
        raise ModelError(f"`motors` must be 'free' or 'locked', got {motors!r}")
    return linearize(robot, q, v, None, p, locked=sorted(set(locked)))


def campbell(robot, joint: int, rates: Sequence[float], p=None, *, motors: str = "free",
             count: int | None = None) -> tuple[np.ndarray, np.ndarray, list]:
    """Campbell diagram: (rates, F, names) with F[i] the natural frequencies (Hz,
    ascending) at the steady spin ``rates[i]`` (rad/s) of ``joint`` (see
    :func:`spin_frequencies`) and names[i] what each mode mostly moves
    (:meth:`LinearModel.mode_names`); ``count`` keeps the lowest ones. Each steady
    state starts Newton from the previous one."""
    rates = np.asarray(rates, dtype=float).ravel()
    rows, names, q = [], [], None
    for rate in rates:
        q, _ = spinning_state(robot, {joint: rate}, q, p)
        lin = spin_model(robot, {joint: rate}, q, p, motors=motors)
        rows.append(lin.frequencies())
        names.append(lin.mode_names(robot))
    width = min(len(r) for r in rows) if count is None else count
    return rates, np.array([r[:width] for r in rows]), [n[:width] for n in names]


def southwell_coefficient(f0: float, f: float, rate: float) -> float:
    """K in ω² = ω₀² + K Ω² from the frequencies f0 at rest and f at spin rate Ω (Hz, Hz,
    rad/s)."""
    return ((2 * np.pi * f) ** 2 - (2 * np.pi * f0) ** 2) / rate**2
