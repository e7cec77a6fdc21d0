"""Integrator back-ends behind one contract, and the registry that names them.

The shape is scipy's ``integrate/_ivp`` (``OdeSolver`` in ``base.py``, ``METHODS`` in
``ivp.py``): :class:`Integrator` states what a back-end receives and returns, one class per
back-end implements it, and :data:`INTEGRATORS` maps names to classes. The driver that runs
them over an output grid (restarts, progress, failure dating) is
:func:`flexoc.solvers.integration.integrate`.

Adding a back-end touches this module only: write the class, add it to
:data:`INTEGRATORS`; ``simulate(..., integrator="name")`` and the ``solver.integrator`` key
of problem files accept it from then on.

>>> from flexoc.solvers.integrators import INTEGRATORS, integrator_class
>>> list(INTEGRATORS)[:2]
['idas', 'cvodes']
>>> integrator_class("IDAS").name
'idas'
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .._common import interrupt_requested
from ..errors import ModelError

#: absolute tolerance (rad/s², m/s²) of the accelerations, IDAS's algebraic unknowns,
#: which are outside the error test; only IDACalcIC's convergence test uses it
ALGEBRAIC_ATOL = 1.0

#: stats every back-end reports (ints; 0 where a back-end has no such count)
STAT_KEYS = ("steps", "residual_evals", "jacobian_evals", "error_test_failures")


class IntegrationFailure(RuntimeError):
    """A back-end could not integrate over its grid; the message says why, briefly."""


class StiffProblem(IntegrationFailure):
    """An explicit back-end asked to stop on stiffness found its step held at its stability
    limit (``integrator="auto"`` then integrates the run with IDAS); ``t`` is when (s)."""

    def __init__(self, message: str, t: float):
        super().__init__(message)
        self.t = t


@dataclass(frozen=True)
class DynamicSystem:
    """The equations a back-end integrates, as CasADi expressions (SX or MX).

    Attributes
    ----------
    t : time since the start of the run (s); the absolute time is ``t + p[-1]``.
    x : differential states (nx).
    z : algebraic unknowns (nz, possibly 0).
    p : parameters; the last entry is the absolute time t0 (s) at which a run starts, so
        that one back-end built for a relative grid serves every restart.
    ode, alg : the semi-explicit index-1 DAE ẋ = ode(t, x, z, p), 0 = alg(t, x, z, p),
        with ∂alg/∂z regular.
    explicit : ẋ = explicit(t, x, p), the same equations with z eliminated, or None when
        the system has no explicit form (then only ``form = "dae"`` back-ends run it).
    consistent_z : numeric ``(x, t_abs, p) -> z`` solving alg exactly at state x and
        absolute time t_abs (``p`` without its t0 entry); DAE back-ends start from it.
    """

    t: ca.SX | ca.MX
    x: ca.SX | ca.MX
    z: ca.SX | ca.MX
    p: ca.SX | ca.MX
    ode: ca.SX | ca.MX
    alg: ca.SX | ca.MX
    explicit: ca.SX | ca.MX | None
    consistent_z: Callable[[np.ndarray, float, np.ndarray], np.ndarray]

    @property
    def nx(self) -> int:
        return int(self.x.numel())

    @property
    def nz(self) -> int:
        return int(self.z.numel())


class Integrator:
    """Base class of the integrator back-ends.

    A back-end integrates one :class:`DynamicSystem` over one output grid, as many times as
    it is asked: the driver builds it once per system, grid and tolerances, keeps it, and
    calls it for every run (and every restart) with new initial values. To write one:

    1. Subclass and set the class attributes ``name`` (its key in :data:`INTEGRATORS`,
       lower case), ``form`` — ``"dae"`` to integrate ``ode``/``alg`` with the algebraic
       unknowns, ``"ode"`` to integrate ``explicit`` — and a one-line ``description``.
    2. ``__init__(system, grid, *, rtol, atol, max_step, max_num_steps)`` receives the
       system, the output times relative to the start of a run (``grid[0] == 0``, s,
       strictly increasing), the relative tolerance (dimensionless), the absolute one (in
       the states' own units: rad, m, rad/s, m/s), the largest step (s, or None) and the
       step budget of one run. Call ``super().__init__`` first, then build everything a run
       needs (a CasADi integrator, compiled code) — never per run.
    3. Implement ``_run(x0, z0, p) -> (X, stats)``: integrate from the states ``x0`` (and
       ``z0``, the algebraic values consistent with them; ignore it if ``form == "ode"``)
       with the parameters ``p`` (last entry t0) over the whole grid, and return ``X`` of
       shape (nx, len(grid) - 1), the states at ``grid[1:]``, and a dict with any of
       :data:`STAT_KEYS` (counts of this run).
    4. On failure raise :class:`IntegrationFailure` with a short reason; never return a
       partial ``X`` (the driver dates the failure by restarting on shorter grids).
       Let ``KeyboardInterrupt`` through.
    5. Keep no state between runs beyond what ``__init__`` built: runs may come in any
       order (restarts, repeated simulations).

    6. Set ``default_rtol``/``default_atol``, the tolerances used when the user gives none
       (measured: the loosest that meet the accuracy target of the tolerance study in
       ``benchmarks/bench_simulation.py``).
    7. Optionally set ``own_code = True`` when the back-end generates and compiles C for the
       whole system itself (as :class:`DOP853` does): it then receives expressions whose
       robot kernels are CasADi's own functions, which code generation can inline, rather
       than libraries already compiled.

    The public :meth:`run` checks the arguments and the shape of ``X`` and completes the
    stats; the driver calls only it.
    """

    name: str = ""
    form: str = "dae"
    description: str = ""
    own_code: bool = False
    #: the tolerances used when none are given (``rtol``, ``atol``): per back-end, because
    #: one tolerance gives different errors with different methods; see :func:`default_tolerances`
    default_rtol: float = 1e-8
    default_atol: float = 1e-10

    def __init__(self, system: DynamicSystem, grid: np.ndarray, *, rtol: float, atol: float,
                 max_step: float | None = None, max_num_steps: int = 1_000_000):
        if self.form == "ode" and system.explicit is None:
            raise ModelError(f"integrator {self.name!r} integrates explicit ODEs, and this system has "
                             "algebraic unknowns without an explicit form; use integrator='idas'")
        grid = np.asarray(grid, dtype=float)
        if grid.ndim != 1 or grid.size < 2 or grid[0] != 0.0 or np.any(np.diff(grid) <= 0):
            raise ModelError("a back-end's grid must start at 0 and increase strictly, with at least 2 times")
        self.system, self.grid = system, grid
        self.rtol, self.atol, self.max_step, self.max_num_steps = rtol, atol, max_step, int(max_num_steps)

    def run(self, x0: np.ndarray, z0: np.ndarray | None, p: np.ndarray) -> tuple[np.ndarray, dict]:
        """States at ``grid[1:]`` (nx × K−1) from ``x0`` (``z0`` consistent algebraic
        values, DAE back-ends only), parameters ``p`` (last entry t0); raises
        :class:`IntegrationFailure`."""
        nx = self.system.nx
        x0 = np.asarray(x0, dtype=float).reshape(nx)
        z0 = np.zeros(self.system.nz) if z0 is None else np.asarray(z0, dtype=float).reshape(self.system.nz)
        X, stats = self._run(x0, z0, np.asarray(p, dtype=float).ravel())
        X = np.asarray(X, dtype=float).reshape(nx, len(self.grid) - 1)
        return X, {k: int(stats.get(k, 0)) for k in STAT_KEYS}

    def _run(self, x0, z0, p):     # pragma: no cover - the contract
        raise NotImplementedError(f"{type(self).__name__} must implement _run (see Integrator)")


def _sundials_call(F, args, plugin):
    """Call a CasADi SUNDIALS integrator; its failure as IntegrationFailure."""
    try:
        return F(**args)
    except RuntimeError as exc:
        if "KeyboardInterrupt" in str(exc) or interrupt_requested():   # Ctrl-C inside SUNDIALS: a failure
            raise KeyboardInterrupt from None
        text = str(exc).strip().splitlines()
        keep = [ln for ln in text if "IDA" in ln or "CV" in ln or "failed" in ln.lower()]
        raise IntegrationFailure((keep[-1] if keep else text[-1] if text else plugin)[:300]) from None


def _sundials_stats(F) -> dict:
    st = F.stats()
    return {"steps": st.get("nsteps", 0), "residual_evals": st.get("nfevals", 0),
            "jacobian_evals": st.get("nlinsetups", 0), "error_test_failures": st.get("netfails", 0)}


def _sundials_options(backend: Integrator) -> dict:
    opts = {"abstol": backend.atol, "reltol": backend.rtol, "max_num_steps": backend.max_num_steps}
    if backend.max_step:
        opts["max_step_size"] = float(backend.max_step)
    return opts


class IDAS(Integrator):
    """SUNDIALS IDAS (variable-order BDF) on the semi-explicit index-1 DAE."""

    name = "idas"
    form = "dae"
    description = "SUNDIALS IDAS, variable-order BDF on the index-1 DAE (no mass-matrix inverse formed)"

    def __init__(self, system, grid, **kw):
        super().__init__(system, grid, **kw)
        s = system
        opts = _sundials_options(self)
        # IDACalcIC also sets the derivative of x consistently (CasADi does not take it from
        # the ODE otherwise); z0 passed in is exactly consistent, so it converges at once.
        # The algebraic unknowns are fixed by the state (index 1): keep them out of the
        # error test, which otherwise chases the stiff modes' accelerations with tiny steps,
        # and give them a loose absolute tolerance: IDACalcIC weighs its residual with
        # these, and at 1e-10 the round-off of large accelerations alone fails its test
        opts.update(calc_ic=True, suppress_algebraic=True,
                    abstolv=[self.atol] * s.nx + [ALGEBRAIC_ATOL] * s.nz)
        dae = {"t": s.t, "x": s.x, "z": s.z, "p": s.p, "ode": s.ode, "alg": s.alg}
        self._F = ca.integrator("flexoc_idas", "idas", dae, 0.0, list(self.grid[1:]), opts)

    def _run(self, x0, z0, p):
        res = _sundials_call(self._F, {"x0": x0, "z0": z0, "p": p}, "IDAS")
        return np.array(res["xf"]), _sundials_stats(self._F)


class CVODES(Integrator):
    """SUNDIALS CVODES (variable-order BDF) on the ODE, accelerations from the forward dynamics."""

    name = "cvodes"
    form = "ode"
    description = "SUNDIALS CVODES, variable-order BDF on the ODE (forward dynamics)"

    def __init__(self, system, grid, **kw):
        super().__init__(system, grid, **kw)
        s = system
        dae = {"t": s.t, "x": s.x, "p": s.p, "ode": s.explicit}
        self._F = ca.integrator("flexoc_cvodes", "cvodes", dae, 0.0, list(self.grid[1:]), _sundials_options(self))

    def _run(self, x0, z0, p):
        res = _sundials_call(self._F, {"x0": x0, "p": p}, "CVODES")
        return np.array(res["xf"]), _sundials_stats(self._F)


class DOP853(Integrator):
    """Dormand–Prince 8(5,3), explicit and adaptive (Hairer's DOP853, as scipy's), run as a
    loop in C compiled together with the system's right-hand side (:mod:`.dop853_c`).

    For non-stiff models — flexible links without axial or torsion modes, whose highest
    frequency sets the stable step: no Jacobian, no linear algebra, and no numerical damping
    of the oscillations, so that it wins where BDF needs small steps for accuracy (see the
    tolerance study of ``benchmarks/bench_simulation.py``). On stiff models (kHz axial modes)
    its step is held at the stability limit: use IDAS there."""

    name = "dop853"
    form = "ode"
    own_code = True
    description = "Dormand-Prince 8(5,3), explicit adaptive Runge-Kutta, compiled loop (non-stiff models)"
    default_rtol = 1e-7
    default_atol = 1e-8
    #: stop with :class:`StiffProblem` once the problem looks stiff (``integrator="auto"``);
    #: else go on, with a one-line notice that IDAS is likely faster
    stop_if_stiff = False
    #: the problem looks stiff when 15 steps in a row are held at the stability limit
    #: (Hairer's test, h|λ| > 6.1) below this length (s): eigenvalues above ~6/STIFF_STEP
    #: (~3e4 s⁻¹, 5 kHz). Measured on the paper's link, 10 s (benchmarks/bench_simulation.py
    #: and the tests): with a stiff damped joint (k = 2e5 N·m/rad, c = 500 N·m·s/rad) DOP853
    #: is held at 25 µs steps and takes 9.4 s where IDAS takes 0.044 s; with an undamped
    #: axial mode (~2 kHz) it is held at 1 ms steps and is 3.4× faster than IDAS (0.29 s
    #: against 0.98 s), IDAS having to resolve the excited mode too; with the stiff joint
    #: undamped (0.2 ms steps) both take 1.35 s.
    stiff_step = 2e-4

    def __init__(self, system, grid, **kw):
        from ..model.codegen import find_c_compiler
        from .dop853_c import dop853_library, ode_function

        super().__init__(system, grid, **kw)
        if find_c_compiler() is None:
            raise ModelError("integrator 'dop853' runs compiled code and no C compiler was found (set $CC or "
                             "install gcc); use integrator='idas'")
        self._fn = dop853_library(ode_function(system))

    def _run(self, x0, z0, p):
        from .dop853_c import MESSAGES, as_pointer, signal_fd

        nx, K = self.system.nx, len(self.grid)
        x0, p, grid = (np.ascontiguousarray(a, dtype=float) for a in (x0, p, self.grid))
        out = np.zeros((K - 1, nx))
        counts = np.zeros(4, dtype=np.dtype(ctypes.c_long))
        reached, stiff_at = np.zeros(1), np.zeros(1)
        with signal_fd() as stop_fd:
            rc = self._fn(nx, as_pointer(x0), as_pointer(p), K, as_pointer(grid), self.rtol, self.atol,
                          float(self.max_step or 0.0), self.max_num_steps, int(self.stop_if_stiff), self.stiff_step,
                          stop_fd, as_pointer(out), as_pointer(counts, ctypes.c_long), as_pointer(reached),
                          as_pointer(stiff_at))
            if rc == 7:       # a signal stopped the loop; its handler (run now) raises, or else this does
                raise KeyboardInterrupt
        if rc == 6:
            at = float(p[-1] + stiff_at[0])
            raise StiffProblem(f"DOP853: {MESSAGES[6]} at t = {at:.6g} s", at)
        if rc:
            raise IntegrationFailure(f"DOP853: {MESSAGES.get(rc, f'status {rc}')}")
        if stiff_at[0] >= 0:
            from .._common import notice_once

            notice_once(f"DOP853: the problem looks stiff from t = {p[-1] + stiff_at[0]:.6g} s (its step is held "
                        "at the explicit method's stability limit); integrator='idas' is likely faster",
                        key="dop853 stiff")
        return out.T, {"steps": counts[0], "residual_evals": counts[1], "error_test_failures": counts[2]}


#: name -> back-end class; the one list of valid ``integrator`` names
INTEGRATORS: dict[str, type[Integrator]] = {"idas": IDAS, "cvodes": CVODES, "dop853": DOP853}

#: the ``integrator`` name that lets :func:`flexoc.simulate` choose (see ``SimulatorOptions.integrator``)
AUTO = "auto"


class AutoDOP853(DOP853):
    """DOP853 as ``integrator="auto"`` runs it: it stops on stiffness, so that the run can
    be handed to IDAS."""

    stop_if_stiff = True


def default_tolerances(cls: type[Integrator]) -> tuple[float, float]:
    """(rtol, atol) a back-end uses when none are given."""
    return cls.default_rtol, cls.default_atol


def integrator_class(spec) -> type[Integrator]:
    """The back-end class for ``spec``: a name of :data:`INTEGRATORS` (any case) or an
    :class:`Integrator` subclass."""
    if isinstance(spec, type) and issubclass(spec, Integrator):
        return spec
    if isinstance(spec, str) and spec.lower() in INTEGRATORS:
        return INTEGRATORS[spec.lower()]
    raise ModelError(f"`integrator` must be one of {', '.join(INTEGRATORS)} or an Integrator subclass, "
                     f"got {spec!r}")


__all__ = ["ALGEBRAIC_ATOL", "AUTO", "CVODES", "DOP853", "IDAS", "INTEGRATORS", "STAT_KEYS", "AutoDOP853",
           "DynamicSystem", "Integrator", "IntegrationFailure", "StiffProblem", "default_tolerances",
           "integrator_class"]
