"""The user-facing robot: cached CasADi Functions and numpy wrappers around them."""

from __future__ import annotations

import os
import re
from collections.abc import Mapping
from pathlib import Path

import casadi as ca
import numpy as np
import scipy.linalg

from ..errors import ModelError
from .chain import Chain, articulated_forward_dynamics, lagrange_terms, recursive_inverse_dynamics
from .linalg import cholesky_solve
from .linear import LinearModel, build_inverse_dynamics_jacobians, campbell, linearize, spin_frequencies
from .modes import clamped_free_frequencies


class _LazyFunctions(Mapping):
    """Mapping name -> casadi.Function, each built on first access and then cached."""

    def __init__(self, builders):
        self._builders = builders
        self._cache = {}

    def __getitem__(self, name):
        if name not in self._cache:
            if name not in self._builders:
                raise KeyError(f"no function {name!r}; available: {', '.join(self._builders)}")
            self._cache[name] = self._builders[name]()
        return self._cache[name]

    def built(self) -> list[str]:
        """Names of the Functions built so far (the others are built on first access)."""
        return list(self._cache)

    def __iter__(self):
        return iter(self._builders)

    def __len__(self):
        return len(self._builders)


class Robot:
    """Equations of motion M(q) q̈ + h(q, q̇) = S τ of a chain with flexible joints and links.

    Build one with :func:`flexoc.load_robot`. Units are SI: angles in rad, modal
    coordinates in m (translational modes, tip-normalised) or rad (torsion), torques in
    N·m, energies in J.

    Every method takes numpy arrays and returns numpy arrays; ``p`` (the symbolic
    parameters, see :attr:`parameters`) defaults to the values in the robot file.
    The CasADi Functions behind them are in :attr:`functions` (inputs ``q, v, a, tau, p``),
    built once per robot and cached, and can be embedded in the user's own CasADi code.

    Examples
    --------
    >>> import flexoc
    >>> robot = flexoc.load_robot("configs/paper_single_link.yaml")   # doctest: +SKIP
    >>> robot.coordinates                                              # doctest: +SKIP
    ['q1_motor', 'q1_link', 'd1_1', 'd1_2']
    """

    def __init__(self, spec):
        self.spec = spec
        self._chain = Chain(spec)
        self._frame_names = [name for name, _ in self._chain.frames(self._chain.q)]
        self.functions = _LazyFunctions({
            "mass_matrix": self._build_mass_matrix,
            "bias": self._build_bias,
            "inverse_dynamics": self._build_inverse_dynamics,
            "forward_dynamics": self._build_forward_dynamics,
            "forward_dynamics_cholesky": self._build_forward_dynamics_cholesky,
            "energy": self._build_energy,
            "end_effector": self._build_end_effector,
            "frames": self._build_frames,
            "stiffness": self._build_stiffness,
            "inverse_dynamics_jacobians": lambda: build_inverse_dynamics_jacobians(self),
            "mass_matrix_lagrange": lambda: self._build_lagrange()[0],
            "bias_lagrange": lambda: self._build_lagrange()[1],
        })
        self._lagrange = None
        self._equilibrium_solver = None

    # ----------------------------------------------------------------- layout
    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def coordinates(self) -> list[str]:
        """Names of the generalised coordinates, in the order of q (paper eq. 23)."""
        return list(self._chain.layout.names)

    @property
    def nq(self) -> int:
        return self._chain.layout.nq

    @property
    def nu(self) -> int:
        """Number of joint torques (one per joint, acting on its motor-side coordinate)."""
        return len(self.spec.joints)

    @property
    def parameters(self) -> list[str]:
        """Names of the symbolic parameters, in the order of p."""
        return list(self._chain.params.names)

    @property
    def p0(self) -> np.ndarray:
        """Parameter values from the robot file."""
        return self._chain.params.default.copy()

    @property
    def frame_names(self) -> list[str]:
        """Frames accepted by :meth:`frame`: ``base``, ``link{i}`` and ``link{i}_distal``."""
        return ["base"] + self._frame_names

    def joint_models(self, p=None) -> list:
        """One :class:`~flexoc.model.joints.Joint` per joint with the parameter values p
        (default the robot's): its kind, constants (B = n² J_r, k, c), relative degree,
        the motor angle and torque for a joint torque, and its ``motor`` and ``link``
        indices in q."""
        return self._chain.joint_models(self._p(p))

    @property
    def motor_indices(self) -> list[int]:
        """Index in q of each joint's actuated coordinate (q{i}_motor or q{i})."""
        return list(self._chain.layout.motor)

    @property
    def link_indices(self) -> list[int]:
        """Index in q of each joint's link angle (q{i}_link or q{i})."""
        return list(self._chain.layout.link)

    def modal_indices(self, link: int) -> list[int]:
        """Indices in q of the modal coordinates of link ``link`` (1-based)."""
        s = self._chain.layout.deltas[link - 1]
        return list(range(s.start, s.stop))

    def coordinate_info(self) -> list[tuple[str, str, str]]:
        """(name, meaning, unit) of every coordinate, in the order of q."""
        lay = self._chain.layout
        info = [None] * self.nq
        for i in range(len(self.spec.joints)):
            j = i + 1
            if lay.flexible[i]:
                info[lay.motor[i]] = (lay.names[lay.motor[i]], f"joint {j} motor angle q_{j}1 (after the gearbox)",
                                      "rad")
                info[lay.link[i]] = (lay.names[lay.link[i]], f"joint {j} link angle q_{j}2", "rad")
            else:
                info[lay.motor[i]] = (lay.names[lay.motor[i]], f"joint {j} angle (rigid joint)", "rad")
            md = self._chain.modals[i]
            for k, idx in enumerate(range(lay.deltas[i].start, lay.deltas[i].stop)):
                mode = md.modes[k]
                what = "tip twist" if mode.family == "torsion" else "tip displacement"
                info[idx] = (lay.names[idx], f"link {j} {mode.family} mode {mode.k} ({what})",
                             "rad" if mode.family == "torsion" else "m")
        return info

    def q0(self) -> np.ndarray:
        """Initial configuration from the file: joint q0 on motor and link angles, δ = 0."""
        q = np.zeros(self.nq)
        for i, joint in enumerate(self.spec.joints):
            q[self._chain.layout.motor[i]] = joint.q0
            q[self._chain.layout.link[i]] = joint.q0
        return q

    # ----------------------------------------------------------------- builders
    def _sym(self):
        c = self._chain
        return c.q, c.v, c.a, c.tau, c.params.p

    def _build_inverse_dynamics(self):
        q, v, a, _, p = self._sym()
        Q = recursive_inverse_dynamics(self._chain, q, v, a)
        # common subexpressions merged: 21 % fewer instructions on the 6-link 2-mode robot
        # (146k -> 116k; its reverse derivative 414k -> 318k, which gcc compiles in 36 s, not 60)
        return ca.Function("inverse_dynamics", [q, v, a, p], [Q], ["q", "v", "a", "p"], ["Q"], {"cse": True})

    def _build_mass_matrix(self):
        q, v, a, _, p = self._sym()
        Q = recursive_inverse_dynamics(self._chain, q, ca.SX.zeros(self.nq), a)
        M = ca.jacobian(Q, a)
        M = 0.5 * (M + M.T)
        return ca.Function("mass_matrix", [q, p], [ca.densify(M)], ["q", "p"], ["M"])

    def _build_bias(self):
        q, v, _, _, p = self._sym()
        h = recursive_inverse_dynamics(self._chain, q, v, ca.SX.zeros(self.nq))
        return ca.Function("bias", [q, v, p], [h], ["q", "v", "p"], ["h"])

    def _build_forward_dynamics(self):
        q, v, _, tau, p = self._sym()
        a = articulated_forward_dynamics(self._chain, q, v, tau)
        return ca.Function("forward_dynamics", [q, v, tau, p], [a], ["q", "v", "tau", "p"], ["a"], {"cse": True})

    def _build_forward_dynamics_cholesky(self):
        q, v, _, tau, p = self._sym()
        M = self.functions["mass_matrix"](q, p)
        h = self.functions["bias"](q, v, p)
        a = cholesky_solve(M, ca.DM(self.input_matrix()) @ tau - h)
        return ca.Function("forward_dynamics_cholesky", [q, v, tau, p], [a], ["q", "v", "tau", "p"], ["a"],
                           {"cse": True})

    def _build_energy(self):
        q, v, _, _, p = self._sym()
        T, Ve, Vg = self._chain.energies(q, v)
        return ca.Function("energy", [q, v, p], [T, Ve, Vg], ["q", "v", "p"], ["kinetic", "elastic", "gravity"])

    def _build_end_effector(self):
        q = self._chain.q
        R, p = self._chain.frames(q)[-1][1]
        return ca.Function("end_effector", [q], [p], ["q"], ["p"])

    def _build_frames(self):
        q = self._chain.q
        outs = []
        from .spatial import homogeneous
        for _, (R, p) in self._chain.frames(q):
            outs.append(homogeneous(R, p))
        return ca.Function("frames", [q], outs, ["q"], self._frame_names)

    def _build_stiffness(self):
        q, _, _, _, p = self._sym()
        h = self.functions["bias"](q, ca.DM.zeros(self.nq), p)
        return ca.Function("stiffness", [q, p], [ca.jacobian(h, q), h], ["q", "p"], ["K", "h"])

    def _build_lagrange(self):
        if self._lagrange is None:
            q, v, _, _, p = self._sym()
            M, h = lagrange_terms(self._chain)
            self._lagrange = (ca.Function("mass_matrix_lagrange", [q, p], [ca.densify(M)], ["q", "p"], ["M"]),
                              ca.Function("bias_lagrange", [q, v, p], [h], ["q", "v", "p"], ["h"]))
        return self._lagrange

    # ----------------------------------------------------------------- numpy API
    def check_vector(self, x, n: int, what: str) -> np.ndarray:
        """``x`` as a finite float array of n entries, or a ModelError naming ``what``
        (``q``, ``v``, ``a``, ``tau``, ``p``, ...) and what it should hold."""
        arr = np.asarray(x, dtype=float)
        if arr.shape not in ((n,), (n, 1)):
            raise ModelError(f"`{what}` must have {n} entries ({self._describe(what)}), got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ModelError(f"`{what}` has non-finite entries: {arr.ravel().tolist()}")
        return arr.reshape(n)


    def _describe(self, what):
        if what == "tau":
            return "one torque per joint, N·m"
        if what == "p":
            return "parameters " + ", ".join(self.parameters) if self.parameters else "no parameters declared"
        return "coordinates " + ", ".join(self.coordinates)

    def _p(self, p):
        return self.p0 if p is None else self.check_vector(p, len(self.parameters), "p")

    #: smallest eigenvalue of M(q0), relative to the largest, below which M counts as singular
    SINGULAR = 1e-12

    def check_inertia(self, q=None, p=None, *, where: str | None = None, free=None) -> None:
        """Refuse (ConfigError) a robot whose mass matrix at q (default q0) is singular,
        naming the joint or link whose coordinate moves without inertia; ``where``
        prefixes the message (a problem file and case), None for the robot file alone;
        ``free`` limits the check to those coordinates (indices; the others prescribed)."""
        from ..errors import ConfigError

        keep = list(range(self.nq)) if free is None else list(free)
        if not keep:
            return
        M = self.mass_matrix(self.q0() if q is None else q, p)[np.ix_(keep, keep)]
        w, V = np.linalg.eigh(0.5 * (M + M.T))
        scale = max(float(np.max(np.abs(w))), np.finfo(float).tiny)
        if w[0] > self.SINGULAR * scale:
            return
        k = keep[int(np.argmax(np.abs(V[:, 0])))]
        name = self.coordinates[k]
        spec = self.spec
        head = f"invalid robot file {spec.source}:\n  " if where is None else f"{where}: robot file {spec.source}, "
        joints = [i + 1 for i in range(self.nu) if k in (self.motor_indices[i], self.link_indices[i])]
        if joints:
            joint = joints[0]
            js = spec.joints[joint - 1]
            axis = [float(f"{a:.6g}") for a in js.axis]
            side = "its link side" if js.flexible else "it"
            raise ConfigError(
                f"{head}joints.{joint}: nothing that {side} turns has inertia about its "
                f"axis {axis} at q0 (coordinate {name}), so the mass matrix is singular and no torque gives a "
                "defined acceleration; give the link mass off the axis or an inertia about it, a rotor_inertia "
                "(for a rigid joint), or another axis")
        raise ConfigError(f"{head}the mass matrix at q0 is singular in coordinate {name}: "
                          "a modal coordinate without mass (check the link's mass and tip mass)")

    def mass_matrix(self, q, p=None) -> np.ndarray:
        """Generalised mass matrix M(q) (nq × nq, SI units of each coordinate pair)."""
        return np.array(self.functions["mass_matrix"](self.check_vector(q, self.nq, "q"), self._p(p)))

    def bias(self, q, v, p=None) -> np.ndarray:
        """h(q, q̇): Coriolis/centrifugal, gravity, elastic and damping forces (N·m, N)."""
        return np.array(self.functions["bias"](self.check_vector(q, self.nq, "q"), self.check_vector(v, self.nq, "v"),
                                               self._p(p))).ravel()

    def input_matrix(self) -> np.ndarray:
        """S (nq × nu): joint torque i acts on joint i's motor-side coordinate."""
        return self._chain.input_matrix()

    def inverse_dynamics(self, q, v, a, p=None) -> np.ndarray:
        """Generalised forces M(q) a + h(q, v) (the torques S τ a motion needs)."""
        f = self.functions["inverse_dynamics"]
        return np.array(f(self.check_vector(q, self.nq, "q"), self.check_vector(v, self.nq, "v"),
                          self.check_vector(a, self.nq, "a"), self._p(p))).ravel()

    def forward_dynamics(self, q, v, tau, p=None) -> np.ndarray:
        """q̈ = M⁻¹ (S τ − h), through a Cholesky factorisation in the graph."""
        f = self.functions["forward_dynamics"]
        return np.array(f(self.check_vector(q, self.nq, "q"), self.check_vector(v, self.nq, "v"),
                          self.check_vector(tau, self.nu, "tau"), self._p(p))).ravel()

    def energy(self, q, v, p=None) -> dict:
        """Energies in J: ``kinetic`` (links, joint and tip masses, rotors), ``elastic``
        (links and joint springs) and ``gravity`` (potential, zero at the base origin)."""
        out = self.functions["energy"](q=self.check_vector(q, self.nq, "q"), v=self.check_vector(v, self.nq, "v"),
                                       p=self._p(p))
        return {k: float(out[k]) for k in ("kinetic", "elastic", "gravity")}

    def end_effector(self, q) -> np.ndarray:
        """Position (m, base frame) of the deformed tip of the last link."""
        return np.array(self.functions["end_effector"](self.check_vector(q, self.nq, "q"))).ravel()

    def tip_deflection_expr(self, q, link: int):
        """The deflection of link ``link`` (1-based) at its tip, in its own proximal frame, as a
        CasADi expression of the symbols ``q``: deformed tip position minus the undeformed one
        (L, 0, 0), m (3-vector)."""
        frames = self.functions["frames"](q=q)
        T0, T1 = frames[f"link{link}"], frames[f"link{link}_distal"]
        return T0[:3, :3].T @ (T1[:3, 3] - T0[:3, 3]) - ca.DM([self.spec.links[link - 1].length, 0, 0])

    def frame(self, q, name: str) -> np.ndarray:
        """4×4 homogeneous transform (base frame) of ``base``, ``link{i}`` (proximal frame
        of link i, x along its undeformed axis) or ``link{i}_distal`` (deformed tip frame)."""
        if name == "base":
            return np.eye(4)
        if name not in self._frame_names:
            raise ModelError(f"unknown frame {name!r}; frames are: {', '.join(self.frame_names)}")
        out = self.functions["frames"](q=self.check_vector(q, self.nq, "q"))
        return np.array(out[name])

    # ----------------------------------------------------------------- linear analysis
    def static_equilibrium(self, q=None, p=None, *, hold: str = "links", tau=None) -> np.ndarray:
        """Configuration at rest under gravity, the springs and the joint torques: with
        ``hold="links"`` (default) the link angles of q are kept and the motor angles and
        modal coordinates balance them; ``"motors"`` keeps the motor angles (the springs
        wind up); ``"torque"`` finds every coordinate for the given torques ``tau``.
        See :func:`flexoc.model.statics.static_equilibrium`."""
        from .statics import static_equilibrium

        return static_equilibrium(self, q, p, hold=hold, tau=tau)

    def holding_torque(self, q=None, p=None, *, hold: str = "links") -> np.ndarray:
        """Joint torques (N·m) that hold the robot at rest at the static equilibrium of q
        (``hold`` as in :meth:`static_equilibrium`). See :func:`flexoc.model.statics.holding_torque`."""
        from .statics import holding_torque

        return holding_torque(self, q, p, hold=hold)

    def linearize(self, q=None, v=None, tau=None, p=None, *, outputs=None, locked=()) -> LinearModel:
        """Linearisation about (q, v, τ): M, G (damping + gyroscopic), K (with the
        centrifugal terms) and a state space (A, B, C, D) with named states, inputs and
        outputs; see :func:`flexoc.model.linear.linearize`. ``q`` defaults to :meth:`q0`."""
        return linearize(self, self.q0() if q is None else q, v, tau, p, outputs=outputs, locked=locked)

    def campbell(self, joint: int, rates, p=None, *, motors: str = "free", count=None):
        """(rates, F, names): natural frequencies F[i] (Hz) about a steady spin of ``joint``
        at rates[i] (rad/s) and what each mode moves; see :func:`flexoc.model.linear.campbell`."""
        return campbell(self, joint, rates, p, motors=motors, count=count)

    def natural_frequencies(self, q=None, p=None, *, motors: str = "free", equilibrium: bool = True,
                            spin=None) -> np.ndarray:
        """Undamped natural frequencies (Hz, ascending) of the linearisation about a static
        equilibrium, or about a steady spin.

        Parameters
        ----------
        q : configuration to linearise about (default :meth:`q0`). With ``equilibrium``
            true its modal coordinates and motor angles are first replaced by the static
            equilibrium under gravity (see :meth:`static_equilibrium`).
        motors : ``"free"`` — the torques are held constant, so a chain without gravity
            has zero-frequency rigid-body modes (one per joint, reported as 0.0);
            ``"locked"`` — every actuated coordinate is clamped (rotor fixed), so a rigid
            joint clamps its link and a flexible joint leaves its spring.
        spin : {joint: rate (rad/s)} — linearise about the steady spin of those joints
            (held at their rate by the drive) instead: centrifugal stiffening and
            gyroscopic coupling included, frequencies of the damped pairs' |s|/2π (see
            :func:`flexoc.model.linear.spin_frequencies`).
        """
        if spin:
            return spin_frequencies(self, dict(spin), q, p, motors=motors)
        if motors not in ("free", "locked"):
            raise ModelError(f"`motors` must be 'free' or 'locked', got {motors!r}")
        p = self._p(p)
        if equilibrium:
            q = self.static_equilibrium(q, p)
        else:
            q = self.q0() if q is None else self.check_vector(q, self.nq, "q")
        K = np.array(self.functions["stiffness"](q, p)[0])
        M = self.mass_matrix(q, p)
        keep = list(range(self.nq))
        if motors == "locked":
            keep = [k for k in keep if k not in set(self._chain.layout.motor)]
        if not keep:
            return np.zeros(0)
        K = K[np.ix_(keep, keep)]
        M = M[np.ix_(keep, keep)]
        lam = scipy.linalg.eigh(0.5 * (K + K.T), M, eigvals_only=True)
        scale = max(1.0, float(np.max(np.abs(lam))))
        if lam.min() < -1e-9 * scale:
            raise ModelError(f"the configuration is not a stable equilibrium: the linearisation has "
                             f"{int(np.sum(lam < -1e-9 * scale))} negative eigenvalue(s) (min {lam.min():.4g} s⁻²); "
                             "linearise about a stable configuration or lock the motors")
        lam = np.where(np.abs(lam) < 1e-9 * scale, 0.0, lam)
        return np.sort(np.sqrt(lam) / (2 * np.pi))

    def link_frequencies(self) -> list[tuple[int, str, int, float]]:
        """Closed-form clamped-free frequencies (Hz) of each flexible link's modes alone:
        (link, family, k, f). A quick reference; :meth:`natural_frequencies` is the
        frequency of the assembled robot."""
        out = []
        for i, lk in enumerate(self.spec.links, start=1):
            if not lk.rigid:
                out += [(i, fam, k, f) for fam, k, f in clamped_free_frequencies(lk)]
        return out

    def masses(self) -> dict:
        """Mass (kg) of each link (beam or rigid body), joint and tip, and the total."""
        out = {}
        for i, (j, lk) in enumerate(zip(self.spec.joints, self.spec.links), start=1):
            out[f"link{i}"] = float(lk.mass)
            out[f"joint{i}"] = float(j.mass)
            out[f"tip{i}"] = float(lk.tip_mass)
        out["total"] = sum(out.values())
        return out

    # ----------------------------------------------------------------- code generation
    def export_c(self, directory, functions=("mass_matrix", "bias", "forward_dynamics",
                                             "inverse_dynamics", "energy", "end_effector"),
                 prefix: str | None = None) -> list[Path]:
        """Write the Functions as one C file and header (CasADi code generation).

        Returns the paths written: ``<name>.c`` and ``<name>.h`` in ``directory``, where
        <name> is the robot name made C-safe. Every exported symbol starts with ``prefix``
        (default ``<name>_``: ``paper_single_link_mass_matrix``, its ``_work``, ``_n_in``, ...,
        and CasADi's own helpers), so that the code of several robots links into one
        program; ``prefix=""`` gives the bare names. Each function follows CasADi's C API
        (``<prefix><fn>(const casadi_real** arg, casadi_real** res, casadi_int* iw,
        casadi_real* w, int mem)``).

        Raises
        ------
        ModelError
            If ``prefix`` is not the start of a C identifier.
        """
        directory = Path(directory)
        base = "".join(ch if ch.isalnum() else "_" for ch in self.name) or "robot"
        base = f"robot_{base}" if base[0].isdigit() else base
        prefix = f"{base}_" if prefix is None else prefix
        if not re.fullmatch(r"([A-Za-z_][A-Za-z0-9_]*)?", prefix):
            raise ModelError(f"export_c: prefix {prefix!r} is not the start of a C identifier (letters, digits and "
                             "_, not starting with a digit)")
        directory.mkdir(parents=True, exist_ok=True)
        cg = ca.CodeGenerator(f"{base}.c", {"with_header": True, **({"prefix": prefix} if prefix else {})})
        for fn in functions:
            f = self.functions[fn]
            args = f.sx_in() if f.is_a("SXFunction") else f.mx_in()
            cg.add(ca.Function(prefix + fn, args, f.call(args), f.name_in(), f.name_out()))
        tmp = directory / f".{base}.tmp{os.getpid()}"
        tmp.mkdir(exist_ok=True)
        cg.generate(str(tmp) + os.sep)
        written = []
        for ext in (".c", ".h"):
            target = directory / f"{base}{ext}"
            os.replace(tmp / f"{base}{ext}", target)
            written.append(target)
        tmp.rmdir()
        return written

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, nq={self.nq}, nu={self.nu}, coordinates={self.coordinates})"
