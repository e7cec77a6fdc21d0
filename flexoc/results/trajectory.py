"""The result of a simulation (or an inverse solve): a bunch like scipy's ``OdeResult``.

Arrays are time-major: ``q[k]`` is the configuration at ``t[k]``. Units are SI: s, rad, m,
rad/s, m/s, N·m, J.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import casadi as ca
import numpy as np

from .._common import write_atomically
from ..errors import ModelError
from .series import coordinate_index, registry, series_values

#: status codes, as scipy's solve_ivp: 0 reached the end, -1 the integrator failed
STATUS = {0: "The solver successfully reached the end of the time span.", -1: "Integration step failed."}


class Trajectory:
    """Time history of a robot's motion.

    Attributes
    ----------
    t : (K,) times, s
    q, v, a : (K, nq) coordinates, velocities, accelerations (see ``coordinates``)
    tau : (K, nu) joint torques applied (N·m); for a prescribed joint, the torque that
        produces the prescribed motion (the reaction)
    coordinates : list of the nq coordinate names
    success, status, message : as scipy's ``solve_ivp``
    stats : solver statistics (steps, residual evaluations, Jacobian factorisations, wall time)
    meta : free-form dict (robot name, case, parameters) written to the files
    """

    def __init__(self, t, q, v, a, tau, coordinates, *, robot=None, success=True, status=0, message=None,
                 stats=None, meta=None, derived=None, extra=None):
        self.t = np.asarray(t, dtype=float).ravel()
        self.coordinates = list(coordinates)
        K, nq = len(self.t), len(self.coordinates)
        self.q = np.asarray(q, dtype=float).reshape(K, nq)
        self.v = np.asarray(v, dtype=float).reshape(K, nq)
        self.a = np.asarray(a, dtype=float).reshape(K, nq)
        tau = np.asarray(tau, dtype=float)
        self.tau = tau.reshape(K, tau.size // K if K else (tau.shape[-1] if tau.ndim == 2 else 0))
        self.robot = robot
        self.success = bool(success)
        self.status = int(status)
        self.message = message or STATUS.get(status, "")
        self.stats = dict(stats or {})
        self.meta = dict(meta or {})
        self._derived = dict(derived or {})
        self._series = None
        self._file_units: dict = {}
        #: further named series (K,) stored with the trajectory, e.g. a constraint residual
        self.extra = {k: np.asarray(v, dtype=float).ravel() for k, v in (extra or {}).items()}

    @classmethod
    def at_rest(cls, robot, samples: int = 0) -> Trajectory:
        """``samples`` zero states of ``robot`` (0: none): its series names, without a run."""
        z = np.zeros((samples, robot.nq))
        return cls(np.zeros(samples), z, z, z, np.zeros((samples, robot.nu)), robot.coordinates, robot=robot)

    def __repr__(self):
        return (f"Trajectory(success={self.success}, t=[{self.t[0] if len(self.t) else 0:g} .. "
                f"{self.t[-1] if len(self.t) else 0:g}] ({len(self.t)} samples), message={self.message!r})")

    # ------------------------------------------------------------------ derived series
    def _mapped(self, fn, *args):
        K = len(self.t)
        if K == 0:
            return [np.zeros((0,))] * fn.n_out()
        out = fn.map(K)(*[np.asarray(a).T for a in args])
        out = out if isinstance(out, tuple) else (out,)
        return [np.array(o).T for o in out]

    def _need_robot(self, what):
        if self.robot is None:
            raise ModelError(f"{what} needs the robot: this trajectory was read from a file; "
                             "derived series stored in the file are available through .column()")
        return self.robot

    @property
    def end_effector(self) -> np.ndarray:
        """(K, 3) deformed tip of the last link, base frame (m)."""
        if "ee" not in self._derived:
            fn = self._need_robot("end_effector").functions["end_effector"]
            self._derived["ee"] = self._mapped(fn, self.q)[0].reshape(-1, 3)
        return self._derived["ee"]

    def tip_deflection(self, link: int) -> np.ndarray:
        """(K, 3) deflection of link ``link`` (1-based) at its tip, in its own proximal frame:
        deformed tip position minus the undeformed one (L, 0, 0), m."""
        key = f"tip{link}"
        if key not in self._derived:
            robot = self._need_robot("tip_deflection")
            q = ca.SX.sym("q", robot.nq)
            fn = ca.Function("tip", [q], [robot.tip_deflection_expr(q, link)])
            self._derived[key] = self._mapped(fn, self.q)[0].reshape(-1, 3)
        return self._derived[key]

    @property
    def energy(self) -> dict:
        """Energies (J) over time: kinetic, elastic, gravity and total."""
        if "energy" not in self._derived:
            robot = self._need_robot("energy")
            k, e, g = self._mapped(robot.functions["energy"], self.q, self.v,
                                   np.tile(self.meta.get("p", robot.p0), (len(self.t), 1)))
            self._derived["energy"] = {"kinetic": k.ravel(), "elastic": e.ravel(), "gravity": g.ravel(),
                                       "total": (k + e + g).ravel()}
        return self._derived["energy"]

    def joint_deflection(self, joint: int) -> np.ndarray:
        """q_i1 − q_i2 (rad) of joint ``joint`` (1-based): motor minus link angle, 0 if rigid."""
        m = coordinate_index(self.coordinates, f"q{joint}_motor")
        lk = coordinate_index(self.coordinates, f"q{joint}_link")
        return self.q[:, m] - self.q[:, lk]

    # ------------------------------------------------------------------ series
    @property
    def series(self) -> dict:
        """The registry of this trajectory's named series (:func:`flexoc.results.series.registry`):
        name -> :class:`~flexoc.results.series.Series` with its unit and meaning."""
        if self._series is None:
            self._series = registry(self.coordinates, self.tau.shape[1], self.robot)
        return self._series

    def columns(self) -> list[str]:
        """Names accepted by :meth:`column`, in CSV order."""
        names = list(self.series)
        return names + [n for n in self.extra if n not in names]

    def units(self) -> dict:
        """SI unit of every column ('' where none is known): from the robot's registry, or for
        a trajectory read from a file, as the file says."""
        known = {} if self.robot is None else {n: s.unit for n, s in self.series.items()}
        fallback = {n: s.unit for n, s in self.series.items()}
        return {n: known.get(n) or self._file_units.get(n) or fallback.get(n, "") for n in self.columns()}

    def column(self, name: str) -> np.ndarray:
        """One series by name: ``t``, a coordinate (``q1_link``; ``q1_motor``/``q1_link`` also
        name a rigid joint's angle ``q1``), ``v_<coordinate>``, ``a_<coordinate>``, ``tau_<i>``,
        ``joint<i>_deflection``, ``ee_x|y|z``, ``tip<i>_x|y|z``, ``energy_<kind>`` (see
        :mod:`flexoc.results.series`), or a series stored with the trajectory (:attr:`extra`)."""
        try:
            return series_values(self, self.series, name)
        except KeyError:
            pass
        if name in self.extra:
            return self.extra[name]
        raise KeyError(f"no series {name!r}; available: {', '.join(self.columns())}")

    def sample(self, expr) -> tuple[np.ndarray, np.ndarray]:
        """(t, values) of any series at the trajectory's times, like rockit's ``sample``.

        Parameters
        ----------
        expr
            A series name (see :meth:`column`); a ``casadi.Function`` of q or of (q, v); or a
            Python function ``f(q, v)`` of CasADi symbols (nq each) returning an expression,
            e.g. ``lambda q, v: q[0] - q[1]``.

        Returns
        -------
        t : (K,) times, s
        values : (K,) for a scalar expression, else (K, n)
        """
        if isinstance(expr, str):
            return self.t, self.column(expr)
        nq = len(self.coordinates)
        if isinstance(expr, ca.Function):
            fn = expr
        elif callable(expr):
            q, v = ca.SX.sym("q", nq), ca.SX.sym("v", nq)
            fn = ca.Function("sample", [q, v], [ca.vec(ca.SX(expr(q, v)))])
        else:
            raise ModelError(f"sample: found {type(expr).__name__}; expected a series name, a casadi.Function of "
                             "q or (q, v), or a function f(q, v) returning a CasADi expression")
        if fn.n_in() not in (1, 2) or any(fn.size1_in(i) != nq for i in range(fn.n_in())):
            raise ModelError(f"sample: the function takes {fn.n_in()} inputs of sizes "
                             f"{[fn.size_in(i) for i in range(fn.n_in())]}; expected q, or q and v, of {nq} each")
        out = self._mapped(fn, *(self.q, self.v)[: fn.n_in()])[0]
        out = out.reshape(len(self.t), -1)
        return self.t, (out[:, 0] if out.shape[1] == 1 else out)

    # ------------------------------------------------------------------ files
    def _header_meta(self):
        meta = {"success": self.success, "status": self.status, "message": self.message,
                "coordinates": self.coordinates, **{k: v for k, v in self.meta.items() if k != "p"},
                "units": self.units()}
        if "p" in self.meta:
            meta["p"] = [float(x) for x in np.atleast_1d(self.meta["p"])]
        return meta

    def to_csv(self, path) -> Path:
        """Write every series (see :meth:`columns`) as CSV, atomically. The first line is a
        comment with the status and metadata as JSON; :meth:`from_csv` reads it back."""
        names = self.columns()
        data = np.column_stack([self.column(n) for n in names]) if len(self.t) else np.zeros((0, len(names)))
        buf = io.StringIO()
        buf.write("# flexoc " + json.dumps(self._header_meta()) + "\n")
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(names)
        for row in data:
            w.writerow([repr(float(x)) for x in row])
        return write_atomically(path, buf.getvalue())

    def to_npz(self, path) -> Path:
        """Write the arrays and metadata as a NumPy .npz archive, atomically."""
        buf = io.BytesIO()
        np.savez(buf, t=self.t, q=self.q, v=self.v, a=self.a, tau=self.tau,
                 meta=np.array(json.dumps(self._header_meta())), **{f"extra_{k}": v for k, v in self.extra.items()})
        return write_atomically(path, buf.getvalue())

    @classmethod
    def from_csv(cls, path) -> Trajectory:
        """Read a file written by :meth:`to_csv` (derived series come back as columns)."""
        path = Path(path)
        with open(path, newline="") as fh:
            first = fh.readline()
            if not first.startswith("# flexoc "):
                raise ModelError(f"{path}: not a flexoc trajectory file (no '# flexoc' header line)")
            meta = json.loads(first[len("# flexoc "):])
            rows = list(csv.reader(fh))
        names = rows[0]
        data = np.array([[float(x) for x in r] for r in rows[1:]]).reshape(-1, len(names))
        col = {n: data[:, k] for k, n in enumerate(names)}
        coords = meta.pop("coordinates")
        nu = sum(1 for n in names if n.startswith("tau_"))
        K = data.shape[0]
        q = np.column_stack([col[c] for c in coords]) if coords else np.zeros((K, 0))
        v = np.column_stack([col[f"v_{c}"] for c in coords]) if coords else np.zeros((K, 0))
        tau = np.column_stack([col[f"tau_{i}"] for i in range(1, nu + 1)]) if nu else np.zeros((K, 0))
        known = {"t", *coords, *(f"v_{c}" for c in coords), *(f"tau_{i}" for i in range(1, nu + 1))}
        extra = {n: col[n] for n in names if n not in known}
        success, status, message = meta.pop("success"), meta.pop("status"), meta.pop("message")
        units = meta.pop("units", {})
        traj = cls(col["t"], q, v, np.full_like(q, np.nan), tau, coords, success=success, status=status,
                   message=message, meta=meta, extra=extra)
        traj._file_units = dict(units)
        return traj

    @classmethod
    def from_npz(cls, path) -> Trajectory:
        with np.load(path) as z:
            meta = json.loads(str(z["meta"]))
            coords = meta.pop("coordinates")
            units = meta.pop("units", {})
            extra = {k[len("extra_"):]: z[k] for k in z.files if k.startswith("extra_")}
            traj = cls(z["t"], z["q"], z["v"], z["a"], z["tau"], coords, success=meta.pop("success"),
                       status=meta.pop("status"), message=meta.pop("message"), meta=meta, extra=extra)
        traj._file_units = dict(units)
        return traj
