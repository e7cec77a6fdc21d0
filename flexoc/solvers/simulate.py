"""Forward simulation: the robot's equations, its inputs and an integrator back-end.

The default back-end, IDAS, integrates the semi-explicit index-1 DAE

    q̇ = v,   v̇ = a,   0 = M(q) a + h(q, v) − S τ(t)          (a: algebraic unknowns)

so no inverse of M is ever formed; CVODES integrates the ODE with the articulated-body
forward dynamics (see :data:`~flexoc.solvers.integrators.INTEGRATORS`). A prescribed
joint (its actuated coordinate given as θ(t)) leaves the unknowns; its equation yields the
torque that produces the motion.

What is built once, and kept
----------------------------
* per robot, the *kernels* — its inverse dynamics (with derivatives) and free
  accelerations — compiled to C by default (:mod:`flexoc.model.codegen`: cached on disk, so
  a second process compiles nothing) or, without a C compiler, CasADi's virtual machine;
* per robot and set-up (inputs, prescribed joints, feedback, compiled or not), the graphs
  around the kernels: the DAE, its consistent accelerations, the output function, and the
  integrator back-ends for each output grid.

Both live in caches keyed weakly by the robot (:data:`_KERNELS`, :data:`_SETUPS`): they go
when the robot goes. A set-up whose torque is a Trajectory or a Python callable is rebuilt
on every call (it is not keyed).
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import os
import time
import weakref
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from pathlib import Path

import casadi as ca
import numpy as np

from .._common import notice_once
from ..errors import ModelError, SolverError
from ..model import codegen
from ..model.linalg import cholesky_solve
from ..results.trajectory import STATUS, Trajectory
from .inputs import keep_alive, time_function
from .integration import integrate, time_grid
from .integrators import AUTO, DOP853, IDAS, INTEGRATORS, AutoDOP853, DynamicSystem, StiffProblem, integrator_class
from .simulator_options import SimulatorOptions

# --------------------------------------------------------------------------- inputs


def _joint_index(key, nu, what):
    if isinstance(key, str) and key.startswith("tau_"):
        key = key[4:]
    try:
        j = int(key)
    except (TypeError, ValueError):
        raise ModelError(f"`{what}`: key {key!r} is not a joint number (1..{nu})") from None
    if not 1 <= j <= nu:
        raise ModelError(f"`{what}`: joint {j} does not exist; joints are 1..{nu}")
    return j


def _trajectory_interpolant(name, tt, values, t):
    """A sampled series as a function of t: a cubic B-spline through the samples (linear
    for fewer than 4), held constant beyond the ends. Linear interpolation of a smooth
    feedforward errs by dt²/8 |τ''|, enough to show as path error on a long undamped arm."""
    method = "bspline" if len(tt) >= 4 else "linear"
    interp = ca.interpolant(name, method, [np.asarray(tt, dtype=float).tolist()],
                            np.asarray(values, dtype=float).tolist())
    return interp(ca.fmin(ca.fmax(t, tt[0]), tt[-1]))


def _torque_exprs(robot, torque, t, base_dir):
    """List of nu CasADi expressions of t from the user's torque argument."""
    nu = robot.nu
    if torque is None:
        return [ca.SX(0) + 0 * t] * nu
    if isinstance(torque, Trajectory):
        if torque.tau.shape[1] != nu:
            raise ModelError(f"`torque` trajectory has {torque.tau.shape[1]} torques; the robot has {nu}")
        return [_trajectory_interpolant(f"tau_{i + 1}", torque.t, torque.tau[:, i], t) for i in range(nu)]
    if isinstance(torque, Mapping):
        specs = [0.0] * nu
        for key, spec in torque.items():
            j = _joint_index(key, nu, "torque")
            specs[j - 1] = spec
        return [time_function(s, t, where=f"torque.{i + 1}", base_dir=base_dir) for i, s in enumerate(specs)]
    if callable(torque):
        cb = keep_alive(_VectorCallback(torque, nu))     # CasADi callbacks must outlive the graphs calling them
        out = cb(t)
        return [out[i] for i in range(nu)]
    if isinstance(torque, (str, int, float)) and nu == 1:
        return [time_function(torque, t, where="torque", base_dir=base_dir)]
    if isinstance(torque, Sequence) and not isinstance(torque, str):
        if len(torque) != nu:
            raise ModelError(f"`torque` has {len(torque)} entries; the robot has {nu} joint(s)")
        return [time_function(s, t, where=f"torque.{i + 1}", base_dir=base_dir) for i, s in enumerate(torque)]
    raise ModelError(f"`torque`: found {type(torque).__name__}; expected None, a list of {nu} inputs, "
                     "a mapping joint -> input, a callable f(t) -> array, or a Trajectory")


class _VectorCallback(ca.Callback):
    def __init__(self, fn, nu):
        ca.Callback.__init__(self)
        self._fn, self._nu = fn, nu
        self.construct("torque_callable", {"enable_fd": True})

    def get_n_in(self):
        return 1

    def get_n_out(self):
        return 1

    def get_sparsity_out(self, i):
        return ca.Sparsity.dense(self._nu, 1)

    def eval(self, arg):
        out = np.asarray(self._fn(float(arg[0])), dtype=float).reshape(-1)
        if out.size != self._nu:
            raise ModelError(f"the torque callable returned {out.size} values; expected {self._nu}")
        return [out]


def _feedback_function(robot, feedback):
    """SX Function (t, q, v, xi) -> (PID torques, ẋi) and the number of integral states."""
    allowed = {"reference", "kp", "kd", "ki", "angles"}
    unknown = set(feedback) - allowed
    if unknown:
        raise ModelError(f"`feedback`: unknown key(s) {sorted(unknown)}; expected {sorted(allowed)}")
    ref = feedback.get("reference")
    if not isinstance(ref, Trajectory):
        raise ModelError("`feedback` needs 'reference': a Trajectory (e.g. from flexoc.inverse_dynamics)")
    on = feedback.get("angles", "motor")
    if on not in ("motor", "link"):
        raise ModelError(f"`feedback.angles` must be 'motor' or 'link', got {on!r}")
    nu, nq = robot.nu, robot.nq

    def gains(key):
        g = np.broadcast_to(np.asarray(feedback.get(key, 0.0), dtype=float), (nu,))
        if np.any(g < 0) or not np.all(np.isfinite(g)):
            raise ModelError(f"`feedback.{key}` must be finite and >= 0, got {g.tolist()}")
        return g

    kp, kd, ki = gains("kp"), gains("kd"), gains("ki")
    idx = robot.motor_indices if on == "motor" else robot.link_indices
    t, q, v = ca.SX.sym("t"), ca.SX.sym("q", nq), ca.SX.sym("v", nq)
    e, ed = [], []
    for i in range(nu):
        name = f"q{i + 1}_{on}"
        e.append(_trajectory_interpolant(f"qref{i}", ref.t, ref.column(name), t) - q[idx[i]])
        ed.append(_trajectory_interpolant(f"vref{i}", ref.t, ref.column("v_" + name), t) - v[idx[i]])
    e, ed = ca.vertcat(*e), ca.vertcat(*ed)
    use_i = bool(np.any(ki > 0))
    xi = ca.SX.sym("xi", nu if use_i else 0)
    fb = ca.DM(kp) * e + ca.DM(kd) * ed + (ca.DM(ki) * xi if use_i else 0)
    return ca.Function("feedback", [t, q, v, xi], [fb, e if use_i else ca.SX(0, 1)]), xi.numel()


# --------------------------------------------------------------------------- kernels

#: robot -> {(kernel, free coordinates, derivatives, compiled): casadi.Function}
_KERNELS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()

#: kernels whose inverse dynamics has more instructions than this carry a reverse-mode
#: derivative instead of the full Jacobian (compiled 20× smaller; see flexoc.model.codegen)
JACOBIAN_LIMIT = 10_000


def _kernel_graph(robot, kind, free):
    """The SX Function of a kernel: ``residual`` (q, v, a, p) -> M a + h, the inverse
    dynamics; ``accelerations``, the free accelerations solving the equations of the free
    coordinates: the forward dynamics (q, v, tau, p) -> a when every coordinate is free,
    else (q, v, a, tau, p) -> a_free with ``a`` giving the prescribed accelerations."""
    f = robot.functions
    if kind == "residual":
        return f["inverse_dynamics"]
    if len(free) == robot.nq:
        return f["forward_dynamics"]
    q, v, a, tau = (ca.SX.sym(n, robot.nq if n != "tau" else robot.nu) for n in ("q", "v", "a", "tau"))
    p = ca.SX.sym("p", len(robot.parameters))
    rhs = ca.DM(robot.input_matrix()) @ tau - f["inverse_dynamics"](q, v, a, p)
    acc = cholesky_solve(f["mass_matrix"](q, p)[free, free], rhs[free])
    return ca.Function(f"{robot.name}_accelerations", [q, v, a, tau, p], [acc], ["q", "v", "a", "tau", "p"],
                       ["a_free"], {"cse": True})


def _free_accelerations(fn, q, v, a_fixed, tau, p):
    """Call an ``accelerations`` kernel (either signature, see :func:`_kernel_graph`)."""
    return fn(q, v, tau, p) if fn.n_in() == 4 else fn(q, v, a_fixed, tau, p)


def kernel(robot, kind: str, free: tuple, *, derivatives: bool, compiled: bool) -> ca.Function:
    """A robot kernel (see :func:`_kernel_graph`), compiled to C when ``compiled`` and a C
    compiler exists (else CasADi's virtual machine, with a one-line notice), with
    derivatives for the integrators' Jacobians when ``derivatives``; built once per robot."""
    return start_kernel(robot, kind, free, derivatives=derivatives, compiled=compiled)()


def start_kernel(robot, kind: str, free: tuple, *, derivatives: bool, compiled: bool):
    """:func:`kernel` in two halves: the compiler starts now (when the kernel is neither
    in memory nor on disk), and the returned call waits for it and gives the kernel; two
    kernels started before either is waited for compile side by side."""
    key = (kind, tuple(free) if kind != "residual" else (), derivatives, compiled)
    store = _KERNELS.setdefault(robot, {})
    if key in store:
        return _ready(store[key])
    if compiled and codegen.find_c_compiler() is None:
        notice_once("no C compiler found (set $CC or install gcc): simulating on CasADi's virtual machine, "
                    "several times slower")
        compiled = False
    described = _description_key(robot, key) if compiled else None
    found = codegen.index_lookup(described) if described else None
    if found is not None:           # a robot described as before: its library, without building the graph
        store[key] = found
        return _ready(found)
    fn = _kernel_graph(robot, kind, list(free))
    if not compiled:
        store[key] = fn
        return _ready(fn)
    deriv = None
    if derivatives:
        deriv = "jacobian" if robot.functions["inverse_dynamics"].n_instructions() <= JACOBIAN_LIMIT else "reverse"
    failed = lambda exc: notice_once(  # noqa: E731
        f"compiling the model failed, simulating on CasADi's virtual machine: {str(exc)[:300]}")
    try:
        pending = codegen.start_function(fn, derivatives=deriv)
    except ModelError as exc:
        failed(exc)
        store[key] = fn
        return _ready(fn)

    def finish():
        if key not in store:
            try:
                store[key] = pending()
                codegen.index_store(described, store[key])
            except ModelError as exc:
                failed(exc)
                store[key] = fn
        return store[key]
    finish.cancel = pending.cancel
    return finish


def _ready(fn):
    """A kernel already built, in the form :func:`start_kernel` returns."""
    finish = lambda: fn  # noqa: E731
    finish.cancel = lambda: None
    return finish


def _description_key(robot, key) -> str:
    """What determines a kernel's graph exactly, without building it: the robot's description
    as validated (its raw data, after overrides), its symbolic parameters, the kernel (kind,
    free coordinates, derivatives), the source of the code that builds the graph and the
    versions of the libraries whose numbers enter it (CasADi, numpy, scipy)."""
    import scipy

    raw = json.dumps(robot.spec._raw, sort_keys=True, default=repr)
    return "\0".join(["kernel", _code_hash(), ca.__version__, np.__version__, scipy.__version__, raw,
                       robot.spec.source if not robot.spec._raw else "", repr(robot.parameters), repr(key)])


@functools.lru_cache(maxsize=1)
def _code_hash() -> str:
    """Hash of the sources that turn a robot description into its kernels' graphs."""
    root = Path(__file__).resolve().parents[1]
    files = sorted((root / "model").glob("*.py")) + [root / "config" / "robot.py", root / "config" / "urdf.py",
                                                     root / "config" / "flex_file.py", Path(__file__).resolve()]
    digest = hashlib.sha256()
    for f in files:
        if f.exists():
            digest.update(f.read_bytes())
    return digest.hexdigest()


# --------------------------------------------------------------------------- set-up


def _selector(n, rows):
    """Sparse n × len(rows) matrix placing a vector of len(rows) at ``rows`` of an n-vector."""
    m = ca.DM(n, len(rows))
    for c, r in enumerate(rows):
        m[r, c] = 1.0
    return ca.sparsify(m)


class _Setup:
    """The graphs of one simulation set-up, built once: the inputs, the DAE (and its
    explicit form) around the robot kernels, the consistent accelerations, and the kernels
    the output sampling maps over the output grid.

    ``pres`` maps coordinate index -> (joint number, θ(t) spec). Holds no reference to the
    robot (the caches are keyed weakly by it)."""

    def __init__(self, robot, torque, pres, feedback, base_dir, compiled, explicit, own_code=False):
        nq = robot.nq
        self.free = tuple(k for k in range(nq) if k not in pres)
        self.pres, self.nq, self.nu = pres, nq, robot.nu
        self.S = np.asarray(robot.input_matrix(), dtype=float)
        self.inputs = self._inputs(robot, torque, pres, base_dir)
        self.feedback, self.nxi = _feedback_function(robot, feedback) if feedback is not None else (None, 0)
        if own_code:
            # the back-end compiles the whole system itself and the output sampling uses its
            # library: the kernels are CasADi graphs, and only a prescribed joint's reaction
            # (the residual at the outputs) needs compiled code of its own
            self.residual = kernel(robot, "residual", self.free, derivatives=False, compiled=compiled and bool(pres))
            self.acc = kernel(robot, "accelerations", self.free, derivatives=False, compiled=False) \
                if self.free else None
        else:               # both kernels compile side by side
            residual = start_kernel(robot, "residual", self.free, derivatives=True, compiled=compiled)
            acc = start_kernel(robot, "accelerations", self.free, derivatives=False, compiled=compiled) \
                if self.free else None
            try:
                self.residual = residual()
            except BaseException:
                if acc:
                    acc.cancel()        # no compilation left running, holding its lock
                raise
            self.acc = acc() if acc else None
        self.acc_ode = kernel(robot, "accelerations", self.free, derivatives=not own_code,
                              compiled=compiled and not own_code) if explicit and self.free else None
        self.system = self._system(len(robot.parameters))
        self.backends: dict = {}
        self._maps: dict = {}
        self._ode = None
        #: when DOP853 found this set-up's model stiff (s), else None ("auto" then runs IDAS)
        self.stiff_at = None
        #: whether the kernels run as compiled code (False: asked so, or no compiler)
        self.compiled = self.residual.class_name() == "External"

    @staticmethod
    def _inputs(robot, torque, pres, base_dir):
        """SX Function of the absolute time: torques, and θ, θ̇, θ̈ of the prescribed joints."""
        ts = ca.SX.sym("t")
        taus = _torque_exprs(robot, torque, ts, base_dir)
        th = [time_function(spec, ts, where=f"prescribed.{j}", base_dir=base_dir) for _, (j, spec) in pres.items()]
        thd = [ca.jacobian(e, ts) for e in th]
        thdd = [ca.jacobian(e, ts) for e in thd]
        col = lambda es: ca.vertcat(*es) if es else ca.SX(0, 1)  # noqa: E731
        return ca.Function("inputs", [ts], [col(taus), col(th), col(thd), col(thdd)])

    def _system(self, n_par):
        """The DAE (and its explicit form) in MX around the kernels."""
        free, pres, nq = self.free, self.pres, self.nq
        t, t0, ps = ca.MX.sym("t"), ca.MX.sym("t0"), ca.MX.sym("p", n_par)
        xq, xv, xi = ca.MX.sym("xq", len(free)), ca.MX.sym("xv", len(free)), ca.MX.sym("xi", self.nxi)
        za = ca.MX.sym("za", len(free))
        tau, th, thd, thdd = self.inputs(t + t0)
        Pf, Pp = _selector(nq, free), _selector(nq, list(pres))
        q, v, a_fixed = Pf @ xq + Pp @ th, Pf @ xv + Pp @ thd, Pp @ thdd
        integral = ca.MX(0, 1)
        if self.feedback is not None:
            fb, integral = self.feedback(t + t0, q, v, xi)
            tau = tau + fb
        x, p = ca.vertcat(xq, xv, xi), ca.vertcat(ps, t0)
        resid = self.residual(q, v, a_fixed + Pf @ za, ps) - ca.DM(self.S) @ tau
        a_free = _free_accelerations(self.acc, q, v, a_fixed, tau, ps) if free else ca.MX(0, 1)
        explicit = None
        if self.acc_ode is not None:
            explicit = ca.vertcat(xv, _free_accelerations(self.acc_ode, q, v, a_fixed, tau, ps), integral)
        zfun = ca.Function("z0", [x, t, p], [a_free])
        return DynamicSystem(t=t, x=x, z=za, p=p, ode=ca.vertcat(xv, za, integral), alg=resid[list(free)],
                             explicit=explicit,
                             consistent_z=lambda xk, tk, pk: np.array(zfun(xk, 0.0, np.r_[pk, tk])).ravel())

    def initial_prescribed(self, t0):
        """θ and θ̇ of the prescribed coordinates at the absolute time t0."""
        _, th, thd, _ = self.inputs(t0)
        return np.array(th).ravel(), np.array(thd).ravel()

    def _map(self, name, fn, K):
        """``fn.map(K)``, built once per grid length."""
        if (name, K) not in self._maps:
            self._maps[name, K] = fn.map(K)
        return self._maps[name, K]

    def sample(self, T, X, p, from_library: bool = False):
        """q, v, a, tau (K × ...) at the times T (s) from the states X (nx × K): every
        kernel mapped once over the grid (compiled code when the kernels are). The
        accelerations are solved from the states (IDAS's interpolated ones are not under
        its error test), by the DOP853 library's own right-hand side when ``from_library``;
        a prescribed joint's torque includes the reaction it needs."""
        K, nf, nq = len(T), len(self.free), self.nq
        free, pres = list(self.free), list(self.pres)
        tau, th, thd, thdd = (np.array(o).reshape(-1, K) for o in self._map("inputs", self.inputs, K)(np.asarray(T)))
        Q, V, A = np.zeros((nq, K)), np.zeros((nq, K)), np.zeros((nq, K))
        Q[free], V[free] = X[:nf], X[nf:2 * nf]
        Q[pres], V[pres], A[pres] = th, thd, thdd
        P = np.tile(np.asarray(p, dtype=float).reshape(-1, 1), (1, K))
        if self.feedback is not None:
            fb = self._map("feedback", self.feedback, K)(np.asarray(T), Q, V, X[2 * nf:])[0]
            tau = tau + np.array(fb).reshape(-1, K)
        if free and from_library:      # DOP853's compiled right-hand side: (t, x, [p, t0]) -> ẋ
            from .dop853_c import compiled_ode

            if self._ode is None:
                self._ode = compiled_ode(self.system)
            xdot = self._map("ode", self._ode, K)(np.asarray(T), X, np.r_[np.asarray(p, dtype=float).ravel(), 0.0])
            A[free] = np.array(xdot)[nf:2 * nf]
        elif free:
            args = (Q, V, tau, P) if self.acc.n_in() == 4 else (Q, V, A, tau, P)
            A[free] = np.array(self._map("acc", self.acc, K)(*args)).reshape(nf, K)
        tau_out = tau.copy()
        if pres:
            reaction = np.array(self._map("residual", self.residual, K)(Q, V, A, P)).reshape(nq, K) - self.S @ tau
            for k, (j, _) in self.pres.items():
                tau_out[j - 1] += reaction[k]
        return Q.T, V.T, A.T, tau_out.T


#: robot -> OrderedDict {set-up key: _Setup}, the last SETUPS_PER_ROBOT used
_SETUPS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
SETUPS_PER_ROBOT = 16


def _setup_key(torque, prescribed, feedback, base_dir, compiled, explicit, own_code):
    """A hashable key of a set-up, or None when an input cannot be keyed by value (a
    Trajectory, a callable, an object without a plain form): such set-ups are built anew
    on every call. Tables are keyed by their files' size and modification time too."""
    if feedback is not None or isinstance(torque, Trajectory) or callable(torque) and not isinstance(torque, Mapping):
        return None
    stamps = []

    def plain(obj):
        if isinstance(obj, np.ndarray):
            return obj.tolist()
        if isinstance(obj, np.generic):
            return obj.item()
        if isinstance(obj, os.PathLike):
            return os.fspath(obj)
        raise TypeError(type(obj).__name__)

    def tables(spec):
        if isinstance(spec, Mapping):
            if "table" in spec:
                path = Path(spec["table"])
                path = path if path.is_absolute() or base_dir is None else Path(base_dir) / path
                st = path.stat() if path.exists() else None
                stamps.append((str(path), st and st.st_mtime_ns, st and st.st_size))
            for v in spec.values():
                tables(v)
        elif isinstance(spec, (list, tuple)):
            for v in spec:
                tables(v)

    try:
        text = json.dumps([torque, prescribed], sort_keys=True, default=plain)
    except (TypeError, ValueError):
        return None
    tables(torque)
    tables(prescribed)
    return (text, tuple(stamps), str(base_dir), compiled, explicit, own_code)


def _setup(robot, torque, pres, feedback, base_dir, compiled, explicit, own_code) -> _Setup:
    key = _setup_key(torque, {str(k): v for k, v in pres.items()}, feedback, base_dir, compiled, explicit, own_code)
    if key is None:
        return _Setup(robot, torque, pres, feedback, base_dir, compiled, explicit, own_code)
    store = _SETUPS.setdefault(robot, OrderedDict())
    if key in store:
        store.move_to_end(key)
        return store[key]
    setup = _Setup(robot, torque, pres, feedback, base_dir, compiled, explicit, own_code)
    store[key] = setup
    while len(store) > SETUPS_PER_ROBOT:
        store.popitem(last=False)
    return setup


def cache_info(robot=None) -> dict:
    """What the simulator keeps for ``robot`` (for every robot alive if None): the number
    of robots, set-ups, integrator back-ends and kernels held in its caches."""
    robots = [robot] if robot is not None else list(set(_SETUPS.keys()) | set(_KERNELS.keys()))
    setups = [s for r in robots for s in _SETUPS.get(r, {}).values()]
    return {"robots": len(robots), "setups": len(setups), "backends": sum(len(s.backends) for s in setups),
            "kernels": sum(len(_KERNELS.get(r, {})) for r in robots)}


# --------------------------------------------------------------------------- the back-end

#: ``integrator="auto"`` runs DOP853 on robots with at most this many coordinates, IDAS on
#: larger ones. Measured (``benchmarks/bench_simulation.py``): on the paper's single link
#: (5–6 coordinates) DOP853 is 1.5–3× faster than IDAS at equal accuracy; on the 6-link robot
#: with 2 modes per link (36 coordinates) it is 1.8× slower, its forward dynamics (M⁻¹ by a
#: Cholesky factorisation written out) costing more per evaluation than IDAS's residual.
AUTO_EXPLICIT_MAX_NQ = 12


def _auto_choice(robot, opts, torque, feedback) -> tuple[type, str]:
    """The back-end ``integrator="auto"`` starts with, and why (for ``stats``)."""
    if not opts.compiled or codegen.find_c_compiler() is None:
        return IDAS, "IDAS: no compiled code"
    if robot.nq > AUTO_EXPLICIT_MAX_NQ:
        return IDAS, f"IDAS: {robot.nq} coordinates (DOP853 is chosen up to {AUTO_EXPLICIT_MAX_NQ})"
    if feedback is not None or _sampled_or_python(torque):
        # samples (a trajectory, inline arrays, a reference) would compile a new library for
        # every call, and a Python callable has no C code
        return IDAS, "IDAS: a sampled or Python torque (DOP853 compiles the inputs with the model)"
    return AutoDOP853, "DOP853"


def _sampled_or_python(spec) -> bool:
    """Whether an input spec holds a Trajectory, inline samples {times, values} or a Python
    callable anywhere (formulas, windows, piecewise and CSV tables do not)."""
    if isinstance(spec, Trajectory) or callable(spec) and not isinstance(spec, Mapping):
        return True
    if isinstance(spec, Mapping):
        return "times" in spec or any(_sampled_or_python(v) for v in spec.values())
    if isinstance(spec, (list, tuple)):
        return any(_sampled_or_python(v) for v in spec)
    return False


def _integrate(setup_for, setup, cls, choice, x0, grid, p, opts, **run):
    """Integrate the set-up's system with the back-end ``cls``. For "auto" (``AutoDOP853``)
    the run goes to IDAS, from its start, when DOP853 finds the model stiff (now, or in an
    earlier call on the same set-up) or its library cannot be built. Returns (result,
    back-end, choice, set-up, seconds of a discarded DOP853 attempt)."""
    def run_with(back_end, on):
        return integrate(on.system, back_end, x0, grid, p, **opts.tolerances(back_end), cache=on.backends, **run)

    if cls is not AutoDOP853:
        return run_with(cls, setup), cls, choice, setup, 0.0
    discarded = 0.0
    if setup.stiff_at is not None:
        reason = f"DOP853 found the model stiff at t = {setup.stiff_at:.4g} s (an earlier call)"
    else:
        t0 = time.perf_counter()
        try:
            return run_with(cls, setup), cls, choice, setup, 0.0
        except StiffProblem as exc:        # only "auto" stops on stiffness
            setup.stiff_at = exc.t
            reason = f"DOP853 found the model stiff at t = {exc.t:.4g} s"
        except ModelError as exc:          # DOP853's library could not be built
            reason = f"DOP853 could not be built: {str(exc)[:200]}"
        discarded = time.perf_counter() - t0
    idas = setup_for(IDAS)
    return run_with(IDAS, idas), IDAS, f"IDAS: {reason}", idas, discarded


# --------------------------------------------------------------------------- simulate


def _vector(robot, x, n, what):
    arr = np.asarray(x, dtype=float)
    if arr.shape not in ((n,), (n, 1)):
        names = ", ".join(robot.parameters) if what == "p" else ", ".join(robot.coordinates)
        raise ModelError(f"`{what}` must have {n} entries ({names}), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ModelError(f"`{what}` has non-finite entries: {arr.ravel().tolist()}")
    return arr.reshape(n).copy()


def state_at(robot, traj: Trajectory, k: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """The state (q, v) of ``robot`` at sample ``k`` of ``traj`` (rad, m, rad/s, m/s),
    matched by coordinate name, so that a trajectory of another model of the same arm
    fits: a rigid joint's angle ``q1`` feeds both the motor and the link angle of a
    flexible joint (its spring unloaded), a flexible joint's link angle ``q1_link`` feeds
    a rigid joint's ``q1``, and coordinates the trajectory lacks (modal coordinates, say)
    start at 0.

    >>> import flexoc
    >>> arm = flexoc.load_robot("configs/paper_three_link.yaml")
    >>> q0, v0 = state_at(arm, flexoc.Trajectory.at_rest(arm, 2), 1)
    """
    return _state_at(robot, traj, k)[:2]


def _state_at(robot, traj, k):
    """(q, v, names of the coordinates not found in ``traj``)."""
    q, v, missing = np.zeros(robot.nq), np.zeros(robot.nq), []
    for j, name in enumerate(robot.coordinates):
        base = name.replace("_motor", "").replace("_link", "")
        for cand in (name, base, f"{name}_link"):
            if cand in traj.coordinates:
                q[j], v[j] = traj.column(cand)[k], traj.column("v_" + cand)[k]
                break
        else:
            missing.append(name)
    return q, v, missing


def _initial_state(robot, setup, torque, q0, v0, t0):
    """(x0, note, q): the integrator's initial states, for a replay a note of where they
    came from (q0, v0 given, else the torque trajectory's first state, else the robot
    file's q0 at rest; prescribed coordinates follow their θ(t0), θ̇(t0)), and the robot's
    initial coordinates."""
    nq = robot.nq
    q_init = robot.q0() if q0 is None else _vector(robot, q0, nq, "q0")
    v_init = np.zeros(nq) if v0 is None else _vector(robot, v0, nq, "v0")
    start = None
    if isinstance(torque, Trajectory) and (q0 is None or v0 is None) and len(torque.t):
        # a replay starts where the trajectory starts: the robot file's q0 would not fit its torques
        q_traj, v_traj, missing = _state_at(robot, torque, 0)
        q_init = q_traj if q0 is None else q_init
        v_init = v_traj if v0 is None else v_init
        given = " and ".join(n for n, g in (("q0", q0 is None), ("v0", v0 is None)) if g)
        start = (f"{given} from the torque trajectory at t = {torque.t[0]:g} s (pass q0/v0 to start elsewhere)"
                 + (f"; not in it, started at 0: {', '.join(missing)}" if missing else ""))
    th0, thd0 = setup.initial_prescribed(t0)
    for n, k in enumerate(setup.pres):
        q_init[k], v_init[k] = th0[n], thd0[n]
    free = list(setup.free)
    return np.r_[q_init[free], v_init[free], np.zeros(setup.system.nx - 2 * len(free))], start, q_init


def _prescriptions(robot, prescribed):
    """{coordinate index: (joint number, θ(t) spec)} of the prescribed joints."""
    pres = {}
    for key, spec in dict(prescribed or {}).items():
        j = _joint_index(key, robot.nu, "prescribed")
        if isinstance(spec, Mapping) and "table" in spec or callable(spec):
            raise ModelError(f"`prescribed` joint {j}: tables and callables cannot be differentiated; "
                             "give a closed-form formula (or a piecewise of formulas)")
        pres[robot.motor_indices[j - 1]] = (j, spec)
    return pres


def simulate(robot, t_final: float, *, torque=None, q0=None, v0=None, prescribed: Mapping | None = None,
             p=None, t_eval=None, dt_out: float = 0.01, feedback: Mapping | None = None, progress: bool = False,
             raise_on_failure: bool = False, meta: Mapping | None = None, base_dir=None,
             options: SimulatorOptions | Mapping | None = None, **solver_options) -> Trajectory:
    """Simulate the robot from (q0, v0) over [0, t_final] (s).

    Parameters
    ----------
    torque : joint torques (N·m): None (zero), a list of one input per joint, a mapping
        {joint number (1-based): input}, a callable f(t) -> array of nu, or a
        :class:`Trajectory` whose ``tau`` is interpolated by a cubic B-spline through its
        samples (linear for fewer than 4 samples), held at its end values outside its
        time span. An input is a number, a formula of t, {expression, from, to},
        {piecewise: ...} or {table: ...} (see :mod:`flexoc.solvers.inputs`).
    q0, v0 : initial coordinates and velocities (default: the file's q0, at rest; when
        ``torque`` is a Trajectory, the trajectory's own first state, see :func:`state_at` —
        the result's ``message`` and ``meta["initial_state"]`` then say so).
    prescribed : {joint number: θ(t)} — the joint's actuated coordinate (its motor angle,
        or the angle of a rigid joint) follows θ(t), a formula (differentiated exactly);
        ``tau`` then reports the torque that produces it.
    p : symbolic parameter values (default: the file's).
    t_eval : output times (increasing, starting at 0), else a grid of step ``dt_out``.
    feedback : closed loop around a reference: ``{"reference": Trajectory, "kp": ..., "kd": ...,
        "ki": ..., "angles": "motor" | "link"}`` adds kp e + kd ė + ki ∫e to the torques, with
        e = (reference angle − angle) of each joint's motor or link side (gains N·m/rad,
        N·m·s/rad, N·m/(rad·s); scalars or one per joint). The feedforward is ``torque``
        (typically the reference's own torques).
    progress : show a progress bar on stderr (for runs longer than about a second).
    raise_on_failure : raise :class:`SolverError` instead of returning ``success=False``.
    options, **solver_options : the numerical settings, :class:`SimulatorOptions` — an
        instance or a mapping in ``options``, single fields as keywords (``integrator``,
        ``rtol``, ``atol``, ``max_step``, ``max_num_steps``, ``compiled``), keywords
        winning; unknown names are rejected.

    Returns
    -------
    Trajectory, with ``success``/``status``/``message`` as scipy's ``solve_ivp``; on failure
    the trajectory up to the last time the integrator reached. ``stats``: the integrator's
    counts (steps, residual_evals, jacobian_evals, error_test_failures, runs), the wall
    times (s) of building the graphs (``setup_time``, 0-ish when reused), of the
    integration (``wall_time``, of which ``build_time`` building back-ends) and of the
    output sampling (``output_time``), and ``compiled`` (whether compiled code ran).
    """
    opts = SimulatorOptions.build(options, **solver_options)
    for name, val in (("t_final", t_final), ("dt_out", dt_out)):
        if isinstance(val, bool) or not (isinstance(val, (int, float)) and math.isfinite(val) and val > 0):
            raise ModelError(f"`{name}` must be a positive number, got {val!r}")
    grid = time_grid(t_final, t_eval, dt_out)
    if opts.integrator == AUTO:
        cls, choice = _auto_choice(robot, opts, torque, feedback)
    else:
        cls, choice = integrator_class(opts.integrator), None
    p = robot.p0 if p is None else _vector(robot, p, len(robot.parameters), "p")
    pres = _prescriptions(robot, prescribed)
    setup_time = [0.0]

    def setup_for(back_end):
        t0 = time.perf_counter()
        found = _setup(robot, torque, pres, feedback, base_dir, opts.compiled, back_end.form == "ode",
                       back_end.own_code)
        setup_time[0] += time.perf_counter() - t0
        return found

    setup = setup_for(cls)

    x0, start, q_start = _initial_state(robot, setup, torque, q0, v0, grid[0])
    free = list(setup.free)
    robot.check_inertia(q_start, p, free=free, where="simulate")     # a clear error, not a singular solve

    desc = meta.get("case", "simulate") if meta else "simulate"
    discarded = 0.0
    if free:
        res, cls, choice, setup, discarded = _integrate(setup_for, setup, cls, choice, x0, grid, p, opts,
                                                        progress=progress, desc=desc)
        T, X, stats, success, status, message = res.t, res.x, res.stats, res.success, res.status, res.message
    else:            # every coordinate prescribed: nothing to integrate
        T, X, success, status, message = grid, np.tile(x0[:, None], (1, len(grid))), True, 0, None
        stats = {"steps": 0, "residual_evals": 0, "jacobian_evals": 0, "error_test_failures": 0, "runs": 0,
                 "build_time": 0.0, "wall_time": 0.0, "integrator": cls.name}
    t_out = time.perf_counter()
    own = issubclass(cls, DOP853)          # its library also gives the accelerations at the outputs
    Q, V, A, TAU = setup.sample(T, X, p, from_library=own)
    tol = opts.tolerances(cls)
    stats.update(setup_time=setup_time[0], output_time=time.perf_counter() - t_out, compiled=setup.compiled or own,
                 rtol=tol["rtol"], atol=tol["atol"], discarded_time=discarded)
    if choice is not None:
        stats["integrator_choice"] = choice
    info = {"robot": robot.name, "p": p, **(meta or {})}
    if start is not None:
        info["initial_state"] = start
        message = f"{message or STATUS[status]} Initial state: {start}."
    traj = Trajectory(T, Q, V, A, TAU, robot.coordinates, robot=robot, success=success, status=status,
                      message=message, stats=stats, meta=info)
    if not success and raise_on_failure:
        raise SolverError(message)
    return traj


__all__ = ["INTEGRATORS", "SimulatorOptions", "cache_info", "kernel", "simulate", "state_at"]
