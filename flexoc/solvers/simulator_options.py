"""The simulator's options: one frozen dataclass, :class:`SimulatorOptions`, used by
:func:`flexoc.simulate` (its keywords, or ``options=``) and by the ``solver:`` section of
simulation problem files, which builds it (no second list of names, defaults or checks).

>>> SimulatorOptions().integrator
'auto'
>>> SimulatorOptions.build({"rtol": 1e-6}, integrator="CVODES").tolerances("cvodes")["atol"]
1e-10
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from collections.abc import Mapping
from dataclasses import dataclass

from ..errors import ModelError
from .integrators import AUTO, INTEGRATORS, default_tolerances, integrator_class


def _positive(value):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value > 0):
        raise ValueError
    return float(value)


def _optional_positive(value):
    return None if value is None else _positive(value)


def _count(value):
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError
    return int(value)


def _flag(value):
    if not isinstance(value, bool):
        raise ValueError
    return value


def _integrator(value):
    if isinstance(value, str) and value.lower() == AUTO:
        return AUTO
    try:
        cls = integrator_class(value)
    except ModelError:
        raise ValueError from None
    return cls.name if isinstance(value, str) else cls


#: per option: (check returning the normalised value or raising ValueError, what is expected)
_CHECKS = {
    "integrator": (_integrator, lambda: f"one of {', '.join([AUTO, *INTEGRATORS])}"),   # the registry as it is now
    "rtol": (_optional_positive, "a positive number or null (the integrator's default)"),
    "atol": (_optional_positive, "a positive number (in each state's unit) or null (the integrator's default)"),
    "max_step": (_optional_positive, "a positive number (s) or null"),
    "max_num_steps": (_count, "a positive integer"),
    "compiled": (_flag, "true or false"),
}


def check_option(name: str, value):
    """``value`` of the simulator option ``name``, normalised; ModelError if it is invalid
    (the YAML layer words the same check for its files)."""
    try:
        return _CHECKS[name][0](value)
    except ValueError:
        extra = " or an Integrator subclass" if name == "integrator" else ""
        raise ModelError(f"`{name}` must be {expected_option(name)}{extra}, got {value!r}") from None


def expected_option(name: str) -> str:
    """What the option ``name`` accepts, in words (for messages)."""
    expected = _CHECKS[name][1]
    return expected() if callable(expected) else expected


@dataclass(frozen=True)
class SimulatorOptions:
    """Numerical settings of :func:`simulate`, the same for the Python API (keywords of
    ``simulate`` or ``options=``) and the ``solver:`` section of simulation problem files.
    """

    integrator: str | type = "auto"
    """Integrator back-end: ``"auto"``, a name of :data:`~flexoc.solvers.integrators.INTEGRATORS`
    (``"idas"``: BDF on the DAE, for any model; ``"cvodes"``: BDF on the ODE; ``"dop853"``:
    explicit 8th order, faster at equal accuracy on non-stiff models) or an ``Integrator``
    subclass. ``"auto"`` runs DOP853 where it is measured faster — compiled code, inputs
    with C code (formulas, tables), at most :data:`~flexoc.solvers.simulate.AUTO_EXPLICIT_MAX_NQ`
    coordinates — and hands the run to IDAS if DOP853 finds the model stiff (its step held
    at the stability limit below 0.2 ms, as by a stiff damped joint); IDAS everywhere else.
    ``stats["integrator"]`` says which ran and ``stats["integrator_choice"]`` why."""
    rtol: float | None = None
    """Relative tolerance of the integrator's local error test (dimensionless); None: the
    back-end's default (IDAS and CVODES 1e-8, DOP853 1e-7)."""
    atol: float | None = None
    """Absolute tolerance of the local error test, in each state's unit (rad, m, rad/s, m/s);
    None: the back-end's default (IDAS and CVODES 1e-10, DOP853 1e-8). The defaults come
    from the tolerance study of ``benchmarks/bench_simulation.py`` (the paper's single link,
    10 s, against IDAS at rtol 1e-12): for each back-end the setting with the fewest steps
    that keeps the tip error within 7.5e-8 m (half of 1e-6 of its 0.15 m peak) and the angles within
    5e-8 rad (half of 1e-7) — see the README's table of the errors each default gives."""
    max_step: float | None = None
    """Largest integration step (s); None for no limit."""
    max_num_steps: int = 1_000_000
    """Most steps the integrator may take in one call before it reports a failure."""
    compiled: bool = True
    """Run the robot's equations and the output sampling as C compiled once and cached on
    disk (:mod:`flexoc.model.codegen`); without a C compiler this falls back, with a
    one-line notice, to CasADi's virtual machine (the same arithmetic, several times slower)."""

    def __post_init__(self):
        for f in dataclasses.fields(self):
            object.__setattr__(self, f.name, check_option(f.name, getattr(self, f.name)))

    @classmethod
    def build(cls, options: SimulatorOptions | Mapping | None = None, /, **changes) -> SimulatorOptions:
        """Options from ``options`` (an instance, a mapping or None for the defaults) with
        ``changes`` applied; unknown names are rejected with the valid ones listed."""
        base = {} if options is None else dataclasses.asdict(options) if isinstance(options, cls) \
            else dict(options)
        merged = {**base, **changes}
        names = [f.name for f in dataclasses.fields(cls)]
        unknown = [k for k in merged if k not in names]
        if unknown:
            hints = [f"{k!r}" + (f" (did you mean {close[0]!r}?)" if (close := difflib.get_close_matches(
                str(k), names, n=1)) else "") for k in unknown]
            raise ModelError(f"unknown simulator option(s) {', '.join(hints)}; options are {', '.join(names)}")
        if isinstance(options, cls) and not changes:
            return options
        return cls(**merged)

    def tolerances(self, integrator) -> dict:
        """The keyword arguments of the back-end ``integrator`` (a name or class; see
        ``Integrator``), its own default for a tolerance that is None."""
        rtol, atol = default_tolerances(integrator_class(integrator))
        return {"rtol": rtol if self.rtol is None else self.rtol, "atol": atol if self.atol is None else self.atol,
                "max_step": self.max_step, "max_num_steps": self.max_num_steps}


__all__ = ["SimulatorOptions", "check_option", "expected_option"]
