"""The optimal-control problem (:class:`OCP`), its physical limits and what a solve reports
(:class:`OCPStats`). Units: s, rad, m, N·m."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...errors import ModelError
from ...model.robot import Robot

ROBUST_MODES = ("constraints", "penalty")


@dataclass
class OCP:
    """An optimal control problem for a robot (all fields SI).

    Attributes
    ----------
    horizon : final time T (s); with ``free_time`` the initial guess, bounded by ``time_bounds``.
    intervals, degree, scheme : N grid intervals, collocation degree d, "radau" | "legendre".
    refine_start : None — N equal intervals; (m, τ) — the first τ seconds in m equal
        intervals, the rest of the horizon in N − m (a motion that starts with a fast
        transient, e.g. an active speed limit from t ≈ 0, is resolved there).
    initial : {coordinate or "v_"+coordinate: value}; unnamed states start at the robot's
        q0 and at rest.
    final : {coordinate or "v_"+coordinate: value} at t = T.
    rest_to_rest : at T all velocities, modal coordinates and joint deflections q_i1 − q_i2
        vanish (on top of ``final``). (The torque at T need not hold the robot: after T a
        simulation should apply the holding torque, see flexoc.runners.ocp.)
    torque_bounds : (lo, hi) N·m, scalars or one per joint; ``torque_rate_bounds`` N·m/s.
    state_bounds : {coordinate or "v_"+coordinate: (lo, hi)} on the grid and collocation
        points: link angle ranges are ``{"q1_link": (lo, hi)}``.
    motor_speed_limit : |q̇_i1| ≤ limit (rad/s, link side of the gearbox: the motor's own
        speed is n_i times it), scalar or one per joint (inf: none); rigid joints: |q̇_i|.
    deflection_limit : |q_i1 − q_i2| ≤ limit (rad), the transmission's rated wind-up, scalar
        or one per joint; only flexible joints are constrained.
    tip_deflection_limit : the tip's transverse deflection of each flexible link, in the
        link's own frame, √(y² + z²) ≤ limit (m), scalar or one per link.
    limit_margin : the limits (torques, torque rates, speeds, angles, deflections) are
        imposed at the
        grid and collocation points this fraction inside their values, so that the motion
        between the points — checked on the re-simulation against the values themselves —
        stays within them (0: at the values).
    robot_limits : take the limits the robot file states where the problem sets none: a URDF's
        ``<limit effort>`` (torque), ``velocity`` (motor speed and link speed) and
        ``lower``/``upper`` (link angle); YAML robot files state none.
    effort, time_weight, vibration : weights of ∫|τ|² dt, T and the residual vibration energy
        (kinetic + elastic energy at T).
    tracking : list of (Task, weight): weight ∫|y(q) − ρ(t)|² dt.
    path : list of Tasks imposed as equalities y(q) = ρ(t) at the grid nodes after t = 0.
    path_stabilization : None — ``path`` is imposed as y(q) = ρ(t) at the nodes; λ (1/s) —
        in its index-reduced form Σ_k C(r,k) λ^(k−r)(y⁽ᵏ⁾ − ρ⁽ᵏ⁾) = 0 (r the relative degree,
        y⁽ᵏ⁾ Lie derivatives) at every collocation point, as the DAE inverse
        does; needs ``torque_form="collocation"`` and an initial state consistent with the
        path (e.g. the inverse-dynamics solution's). For outputs of high relative degree
        (r = 4 through flexible joints) y(q_k) = ρ(t_k) is ill-posed on a fine grid (it
        depends on the newest torque only through h⁴, and IPOPT does not converge); the
        index-reduced form involves the torques algebraically.
    torque_form : "linear" — torques linear between the nodes; "collocation" — one
        polynomial of degree d − 1 per interval through the d torques at the collocation
        points, as rich as the states; it ends at the next node's torque but need not start
        at its own (the torque may jump at the nodes, so no torque rate bound applies).
    torque_scale : N·m, the order of magnitude of the torques. IPOPT works with τ / scale
        and with the equations of motion divided by it, so that a robot needing kN·m
        (the paper's three-link arm) is as well conditioned as one needing N·m. None: the
        largest finite torque bound, else 1 (the problem alone decides, so that a re-solve
        from another guess reuses the solver — and its compiled code).
    plants : robust optimal control over several models: further robots (the same joints
        and coordinates, other parameters — e.g. the spring stiffness ±20 %) driven by the
        *same* torque from the same initial state, each with its own states in the NLP.
    robust : how the plants enter — "constraints": every plant ends at rest elastically
        (with ``rest_to_rest``: its modal coordinates, joint deflections and their rates
        vanish at T; its rigid-body motion is the torque's, the nominal robot's when only
        stiffness or damping differ) and keeps the limits and the path (the multi-model problem);
        "penalty": only the nominal robot does, and the plants' vibration energy at T
        (kinetic + elastic, J) is added to the cost with weight ``robust_weight``, the
        residual-energy form of desensitisation.
    """

    robot: Robot
    horizon: float
    intervals: int = 100
    degree: int = 3
    scheme: str = "radau"
    refine_start: tuple | None = None
    free_time: bool = False
    time_bounds: tuple = (1e-3, 1e3)
    initial: dict = field(default_factory=dict)
    final: dict = field(default_factory=dict)
    rest_to_rest: bool = False
    torque_bounds: tuple | None = None
    torque_rate_bounds: tuple | None = None
    state_bounds: dict = field(default_factory=dict)
    motor_speed_limit: float | list | None = None
    deflection_limit: float | list | None = None
    tip_deflection_limit: float | list | None = None
    limit_margin: float = 0.0
    robot_limits: bool = True
    effort: float = 0.0
    time_weight: float = 0.0
    vibration: float = 0.0
    tracking: list = field(default_factory=list)
    path: list = field(default_factory=list)
    torque_scale: float | None = None
    path_stabilization: float | None = None
    torque_form: str = "linear"
    plants: list = field(default_factory=list)
    robust: str = "constraints"
    robust_weight: float = 1.0
    solver_options: dict = field(default_factory=dict)
    """IPOPT options (``max_iter``, ``tol``, ...) and CasADi's (``expand``, ``jit``).
    ``{"jit": True}`` compiles the NLP's functions to C once, into flexoc's disk cache
    (:func:`flexoc.model.codegen.compiled_nlpsol`; ``compiler`` and ``jit_options`` are
    ignored), and IPOPT then runs several times faster, in this process and every later one
    that solves the same problem: worth it for repeated solves (the single-link slew, 200 × 3:
    86 s of gcc once, then 0.54 s of IPOPT per solve against 3.7 s uncompiled)."""

    def __post_init__(self):
        if self.scheme not in ("radau", "legendre"):
            raise ModelError(f"`scheme` must be 'radau' or 'legendre', got {self.scheme!r}")
        if self.torque_form not in ("linear", "collocation"):
            raise ModelError(f"`torque_form` must be 'linear' or 'collocation', got {self.torque_form!r}")
        if self.path_stabilization is not None and self.torque_form != "collocation":
            raise ModelError("`path_stabilization` imposes the path at every collocation point, which needs as "
                             "many torque values: set torque_form='collocation'")
        if not (isinstance(self.intervals, int) and self.intervals >= 1):
            raise ModelError(f"`intervals` must be a positive integer, got {self.intervals!r}")
        if not 1 <= self.degree <= 9:
            raise ModelError(f"`degree` must be between 1 and 9, got {self.degree!r}")
        if not self.horizon > 0:
            raise ModelError(f"`horizon` must be > 0 s, got {self.horizon!r}")
        if self.refine_start is not None:
            m, tau = self.refine_start
            if not (isinstance(m, int) and 1 <= m < self.intervals and 0 < tau < self.horizon):
                raise ModelError(f"`refine_start` must be (m, τ) with 1 <= m < intervals ({self.intervals}) and "
                                 f"0 < τ < horizon ({self.horizon} s), got {self.refine_start!r}")
        lo, hi = self.time_bounds
        if self.free_time and not (0 < lo <= self.horizon <= hi):
            raise ModelError(f"free final time: need 0 < time_bounds[0] <= horizon <= time_bounds[1], got "
                             f"{self.time_bounds} and horizon {self.horizon}")
        if self.torque_scale is not None and not (np.isfinite(self.torque_scale) and self.torque_scale > 0):
            raise ModelError(f"`torque_scale` must be a positive number of N·m, got {self.torque_scale!r}")
        if not (self.effort or self.time_weight or self.vibration or self.tracking):
            raise ModelError("the problem has no cost: set effort, time_weight, vibration or tracking")
        for name, n, unit in (("motor_speed_limit", self.robot.nu, "rad/s"), ("deflection_limit", self.robot.nu, "rad"),
                              ("tip_deflection_limit", len(self.robot.spec.links), "m")):
            per_item(getattr(self, name), n, name, unit)
        if self.torque_rate_bounds is not None and self.torque_form == "collocation":
            raise ModelError("`torque_rate_bounds` need torque_form='linear': the collocation polynomials may jump at "
                             "the grid nodes, so their rate is not bounded (measured: 1.33 N·m/s between the samples "
                             "of a 0.9-N·m/s bound)")
        if not 0.0 <= self.limit_margin < 0.5:
            raise ModelError(f"`limit_margin` must be a fraction in [0, 0.5), got {self.limit_margin!r}")
        if self.robust not in ROBUST_MODES:
            raise ModelError(f"`robust` must be one of {', '.join(ROBUST_MODES)}, got {self.robust!r}")
        if not (np.isfinite(self.robust_weight) and self.robust_weight > 0):
            raise ModelError(f"`robust_weight` must be a positive number, got {self.robust_weight!r}")
        for k, plant in enumerate(self.plants, start=1):
            if not isinstance(plant, Robot):
                raise ModelError(f"`plants[{k}]` must be a flexoc.Robot, got {type(plant).__name__}")
            if plant.coordinates != self.robot.coordinates or plant.nu != self.robot.nu:
                raise ModelError(f"`plants[{k}]` has the coordinates {plant.coordinates}; a plant of a robust problem "
                                 f"must have the nominal robot's ({self.robot.coordinates}): change its parameters, "
                                 "not its joints or modes")
        if self.robust == "penalty" and not self.plants:
            raise ModelError("`robust='penalty'` penalises the plants' residual vibration: give `plants`")


def per_item(value, n: int, what: str, unit: str) -> np.ndarray | None:
    """A limit given as a scalar or as one positive value per joint (or link): (n,) array, or
    None when not given."""
    if value is None:
        return None
    arr = np.asarray(value, dtype=float)
    if arr.ndim > 1 or (arr.ndim == 1 and arr.size != n):
        raise ModelError(f"`{what}` must be one number or {n} numbers ({unit}), got {value!r}")
    arr = np.broadcast_to(arr, (n,)).copy()
    if np.any(np.isnan(arr)) or np.any(arr <= 0):
        raise ModelError(f"`{what}` must be positive ({unit}; inf for none), got {value!r}")
    return arr


def grid_nodes(pb) -> np.ndarray:
    """The grid nodes as fractions of the horizon, (N + 1,), from 0 to 1 (evenly spaced by
    np.linspace, so that uniform nodes are exact multiples of T/N)."""
    N = pb.intervals
    if pb.refine_start is None:
        return np.linspace(0.0, 1.0, N + 1)
    m, tau = pb.refine_start
    s = tau / pb.horizon
    return np.r_[np.linspace(0.0, s, m + 1), np.linspace(s, 1.0, N - m + 1)[1:]]


def grid_fractions(pb) -> np.ndarray:
    """The intervals' lengths as fractions of the horizon, (N,)."""
    return np.diff(grid_nodes(pb))


@dataclass
class LimitUse:
    """How a solution uses one limit: its value, the peak reached on the optimiser's grid and
    in the re-simulation (dense output), and whether it is active (the value imposed on the
    grid — the limit, or inside it by ``limit_margin`` — reached to 0.1 %) or violated in the
    re-simulation (the limit exceeded by more than 0.1 %)."""

    name: str
    unit: str
    limit: float
    peak: float
    peak_resimulated: float = float("nan")
    active: bool = False
    violated: bool = False
    sense: float = 1.0
    """+1 for an upper limit (the peak is the largest value), −1 for a lower one."""

    def describe(self) -> str:
        state = "ACTIVE" if self.active else "inactive"
        if self.violated:
            state = "VIOLATED in the re-simulation"
        return f"{self.name} {self.peak:.4g}/{self.limit:.4g} {self.unit} ({state})"


@dataclass
class OCPStats:
    """What IPOPT did and how the re-simulation compared.

    ``limits`` lists the use of every limit of the problem (:class:`LimitUse`);
    ``residual_vibration`` (only for problems that end at rest) holds, for the robot and
    for each plant, the largest tip deflection (m) and joint deflection (rad) over the
    re-simulation of ``settle`` seconds after T, with the holding torque applied
    (see :func:`flexoc.solvers.ocp.residual_vibration`)."""

    success: bool
    return_status: str
    iterations: int
    wall_time: float
    cost: float
    constraint_violation: float
    horizon: float
    resimulation_error_rad: float = float("nan")
    resimulation_error_m: float = float("nan")
    verified: bool = False
    message: str = ""
    limits: list = field(default_factory=list)
    plant_solutions: list = field(default_factory=list, repr=False)
    """The optimiser's trajectories of the plants of a robust problem (same torques)."""

    @property
    def plants(self) -> int:
        """How many plants besides the robot the problem had."""
        return len(self.plant_solutions)

    @property
    def active_limits(self) -> list:
        return [u.name for u in self.limits if u.active]

    def statement(self) -> str:
        """One plain paragraph: converged or not, verified or not, the limits and their use."""
        parts = [self.message]
        if self.limits:
            parts.append("limits: " + "; ".join(u.describe() for u in self.limits))
        if self.plants:
            parts.append(f"robust over {self.plants + 1} models")
        return ". ".join(parts)
