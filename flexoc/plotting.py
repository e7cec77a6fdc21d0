"""Matplotlib figures of trajectories (imported lazily; the Agg backend needs no screen)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ._common import write_atomically


def series_label(traj, name: str) -> str:
    """Axis label of a series: its name and SI unit from the trajectory's registry
    (:mod:`flexoc.results.series`), e.g. ``tip1_y (m)``."""
    from .results.series import axis_label, unit_of

    unit = unit_of(traj.robot, name) if traj.robot is not None else traj.units().get(name, "")
    return axis_label(name, unit)


#: two lines closer than this share of the plotted range cannot be told apart on a figure
COINCIDE = 2e-3


def case_colours(names) -> dict:
    """One colour per case, from its place in the problem's list of cases, so that a case
    has the same colour in every figure of its problem (also in a figure of some cases)."""
    return {name: f"C{k % 10}" for k, name in enumerate(names)}


def _shade(colour: str, series: int, count: int):
    """The colour of series ``series`` of a case drawn in ``colour``: the case's own colour
    for the first, lighter shades of it for the others."""
    import matplotlib.colors as mcolors

    rgb = np.array(mcolors.to_rgb(colour))
    return tuple(rgb + (1 - rgb) * (0.55 * series / max(count - 1, 1)))


def _coincides(x, y, drawn, scale):
    """The label of an earlier line that (x, y) draws over (within COINCIDE of ``scale``), or None."""
    for label, x0, y0 in drawn:
        if len(x0) == len(x) and np.array_equal(x0, x) and np.max(np.abs(y0 - y), initial=0.0) <= COINCIDE * scale:
            return label
    return None


def _other(name: str, mine: str, several: bool) -> str:
    """How a legend names the line another one coincides with: its case alone when the
    series is the same."""
    case, _, series = name.rpartition(": ")
    return case if several and series == mine else name


def cases_figure(trajectories: dict, plot: dict, colours: dict | None = None):
    """The figure of :func:`plot_cases`, not saved: one line per case (and series), labelled
    with the case's label (and the series' name when there are several); an incomplete case
    dotted and marked so. ``colours`` maps a case's label to its colour (default
    :func:`case_colours` of the cases given); the series of a case are shades of it. A line
    that hides an earlier one (the same within :data:`COINCIDE` of the plotted range) is
    dashed over it and says so in the legend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ys = plot["y"] if isinstance(plot["y"], list) else [plot["y"]]
    x = plot.get("x", "t")
    colours = colours or case_colours(list(trajectories))
    data = [(label, traj, y, traj.column(x), traj.column(y)) for label, traj in trajectories.items() for y in ys]
    # the range the eye sees: the axis limits given, else the complete runs' (a diverged one is clipped anyway)
    finite = [v[np.isfinite(v)] for _, traj, _, _, v in data if traj.success] or [v[np.isfinite(v)] for *_, v in data]
    scale = (plot["ylim"][1] - plot["ylim"][0] if plot.get("ylim")
             else max((float(np.ptp(v)) for v in finite if v.size), default=0.0)) or 1.0
    fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
    drawn = []
    for label, traj, y, xv, yv in data:
        name = label if len(ys) == 1 else f"{label}: {y}"
        style = "-" if traj.success else ":"
        same = _coincides(xv, yv, drawn, scale) if traj.success else None
        suffix = "" if traj.success else " (incomplete)"
        if same is not None:
            style, suffix = "--", f" (coincides with {_other(same, y, len(ys) > 1)})"
        colour = _shade(colours.get(label, "C0"), ys.index(y), len(ys))
        ax.plot(xv, yv, style, color=colour, label=name + suffix)
        drawn.append((name, xv, yv))
    first = next(iter(trajectories.values()), None)
    if first is not None:
        ax.set_xlabel(plot.get("xlabel") or series_label(first, x))
        ax.set_ylabel(plot.get("ylabel") or (series_label(first, ys[0]) if len(ys) == 1 else ""))
    if plot.get("ylim"):
        ax.set_ylim(*plot["ylim"])
    if plot.get("title"):
        ax.set_title(plot["title"])
    ax.grid(True, alpha=0.3)
    if len(trajectories) * len(ys) > 1:
        ax.legend(fontsize=8)
    return fig


def plot_cases(trajectories: dict, plot: dict, path: str | Path, colours: dict | None = None) -> Path:
    """One figure: the series ``plot['y']`` against ``plot['x']`` for each case.

    ``trajectories`` maps a case label to its Trajectory; ``colours`` a case label to its
    colour (see :func:`cases_figure`). Written atomically as PNG (or PDF/SVG by extension).
    """
    return _save(cases_figure(trajectories, plot, colours), path)


def _save(fig, path):
    import io

    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format=Path(path).suffix.lstrip(".") or "png", dpi=120)
    plt.close(fig)
    return write_atomically(path, buf.getvalue())


def _torques(traj, title, path):
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
    for i in range(traj.tau.shape[1]):
        ax.plot(traj.t, traj.tau[:, i], label=f"τ{i + 1}")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("joint torque (N·m)")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend()
    return _save(fig, path)


def stick_figure(robot, traj, times, path, title=""):
    """The arm's configurations (x–y projection of the link frames) at the given times."""
    import casadi as ca
    import matplotlib.pyplot as plt
    import numpy as np

    q = ca.SX.sym("q", robot.nq)
    frames = robot.functions["frames"](q=q)
    pts = ca.Function("pts", [q], [ca.horzcat(ca.DM.zeros(3, 1), *[frames[n][:3, 3] for n in robot.frame_names[1:]])])
    fig, ax = plt.subplots(figsize=(6, 6), constrained_layout=True)
    ee = traj.end_effector
    ax.plot(ee[:, 0], ee[:, 1], "k--", lw=0.8, label="end-effector path")
    for t in times:
        k = int(np.argmin(np.abs(traj.t - t)))
        P = np.array(pts(traj.q[k]))
        ax.plot(P[0], P[1], "-o", ms=3, label=f"t = {traj.t[k]:.1f} s")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    return _save(fig, path)


def inverse_figures(problem, robot, solutions, applied, out) -> list:
    """Figures of an inverse-dynamics problem, after the paper's figs. 12–15."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    out = Path(out)
    paths = []
    if "rigid" in solutions:
        paths.append(_torques(solutions["rigid"], "Joint torques, rigid joints (paper fig. 12)",
                              out / "fig12_rigid_joint_torques.png"))
    first = solutions.get("rigid") or solutions.get("flexible")
    times = problem.snapshots or np.linspace(0, problem.t_final, 6)
    paths.append(stick_figure(first.robot, first, times, out / "fig13_configurations.png",
                              "Configurations of the arm (paper fig. 13)"))
    if "flexible" in solutions:
        paths.append(_torques(solutions["flexible"], "Joint torques, flexible joints (paper fig. 15)",
                              out / "fig15_flexible_joint_torques.png"))
        fl = solutions["flexible"]
        fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
        for j in range(1, robot.nu + 1):
            if robot.spec.joints[j - 1].flexible:
                ax.plot(fl.t, fl.joint_deflection(j), label=f"q{j}_motor − q{j}_link")
        ax.set_xlabel("t (s)")
        ax.set_ylabel("motor − link angle (rad)")
        ax.set_title("Spring deflection needed by the flexible-joint feedforward")
        ax.grid(True, alpha=0.3)
        ax.legend()
        paths.append(_save(fig, out / "motor_link_difference.png"))
    if applied:
        paths += _applied_figures(problem, applied, out)
    return paths


def apply_label(case: dict) -> str:
    """A legend's words for an applied inverse solution (its ``label``, else what drives it)."""
    if case.get("label"):
        return case["label"]
    words = f"{case['torques']}-joint torques"
    fb = case.get("feedback")
    if not fb:
        return words + ", open loop"
    gains = ", ".join(f"{k} {v:g}" if isinstance(v, (int, float)) else f"{k} {v}" for k, v in fb.items()
                      if k in ("kp", "kd", "ki") and v)
    law = "PID" if fb.get("ki") else "PD"
    return f"{words} + {law} on {fb.get('angles', 'motor')} angles ({gains})"


def task_unit(task) -> str:
    """Unit of a task's error |y − ρ|: rad for angles (orientations, joint laws), m otherwise."""
    from .solvers.tasks import JointLaw, Orientation

    return "rad" if isinstance(task, (Orientation, JointLaw)) else "m"


def _applied_figures(problem, applied: dict, out) -> list:
    """The inverse solutions applied to the robot: the distance from the task over time for
    every run (log scale, so that 1e-8 m and 0.4 m both show), and for a task of two or more
    end-effector coordinates the path in its plane beside the prescribed one (paper fig. 14).
    Each run keeps its colour in both; legends give its words and its largest error."""
    import casadi as ca
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .solvers.inverse import path_error
    from .solvers.tasks import PLANES

    out, task, unit = Path(out), problem.task, task_unit(problem.task)
    cases = {c["name"]: c for c in problem.apply}
    colours = case_colours(list(cases))
    errors = {name: path_error(traj, task) for name, traj in applied.items()}
    words = {name: f"{apply_label(cases.get(name, {'torques': '?', 'name': name}))} "
                   f"(max {errors[name]['max']:.2g} {unit})" for name in applied}
    paths = []
    fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
    for name, traj in applied.items():
        ax.semilogy(traj.t, np.maximum(errors[name]["series"], 1e-16), color=colours.get(name), label=words[name])
    ax.set_xlabel("t (s)")
    ax.set_ylabel(f"distance from the task |y − ρ| ({unit})")
    ax.set_title("Inverse solutions applied to the robot: distance from the task")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    paths.append(_save(fig, out / "task_error.png"))
    plane = getattr(task, "plane", None)
    if plane is None or len(PLANES.get(plane, ())) < 2:
        return paths
    i, j = PLANES[plane][:2]
    t = ca.SX.sym("t")
    ref = ca.Function("ref", [t], [task.reference(t)])
    tt = np.linspace(0, problem.t_final, 400)
    R = np.array(ref.map(len(tt))(tt)).T
    fig, ax = plt.subplots(figsize=(6.5, 6), constrained_layout=True)
    close = {n for n in applied if errors[n]["max"] < 1e-3 * max(np.ptp(R[:, 0]), np.ptp(R[:, 1]), 1.0)}
    for name, traj in applied.items():
        ee = traj.end_effector
        ax.plot(ee[:, i], ee[:, j], color=colours.get(name), lw=1.2,
                label=words[name] + (": on the path, under the dashed line" if name in close else ""))
    ax.plot(R[:, 0], R[:, 1], "k--", lw=1.5, label="prescribed path", zorder=5)
    span = max(np.ptp(R[:, 0]), np.ptp(R[:, 1]), 1.0)
    ax.set_xlim(R[:, 0].min() - 0.5 * span, R[:, 0].max() + 0.5 * span)
    ax.set_ylim(R[:, 1].min() - 0.5 * span, R[:, 1].max() + 0.5 * span)
    ax.set_aspect("equal")
    ax.set_xlabel(f"{'xyz'[i]} (m)")
    ax.set_ylabel(f"{'xyz'[j]} (m)")
    ax.set_title("End-effector paths with the inverse solutions' torques (paper fig. 14)", fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
    paths.append(_save(fig, out / "fig14_end_effector_paths.png"))
    return paths


def ocp_figures(robot, traj, rigid_traj, runs, problem, out, reference=None, limits=None) -> list:
    """Torques, link angles, tip deflections and joint deflections of an optimal-control
    solution beside the rigid model's answer applied to the flexible robot; with a DAE
    ``reference`` (compare_inverse), its torques and the end effector's heading beside the
    solution's, and the path error of the re-simulated solution; the drives' use (motor
    speeds, spring deflections) against their ``limits`` (:class:`~flexoc.solvers.ocp.LimitUse`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    paths = []
    fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
    for i in range(traj.tau.shape[1]):
        ax.plot(traj.t, traj.tau[:, i], label=f"optimal τ{i + 1}")
        if rigid_traj is not None and reference is None:
            ax.plot(rigid_traj.t, rigid_traj.tau[:, i], "--", label=f"rigid-model τ{i + 1}")
        if reference is not None:
            ax.plot(reference.t, reference.tau[:, i], "--", label=f"DAE inverse τ{i + 1}")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("torque (N·m)")
    ax.set_title(f"{problem.name}: torques")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    paths.append(_save(fig, out / "torques.png"))
    series = []
    for j, link in enumerate(robot.spec.links, start=1):
        if not link.rigid:
            series.append((f"tip{j}_y", f"tip deflection of link {j} (m)", f"tip{j}_deflection.png"))
    for j, joint in enumerate(robot.spec.joints, start=1):
        series.append((f"q{j}_link", f"link angle q{j}_link (rad)", f"link{j}_angle.png"))
        if joint.flexible:
            series.append((f"joint{j}_deflection", f"q{j}_motor − q{j}_link (rad)", f"joint{j}_deflection.png"))
    T = traj.t[-1]
    if reference is not None:
        paths += _ocp_reference_figures(robot, traj, reference, runs, problem, out, plt)
    paths.append(_drive_figure(robot, traj, reference, limits or [], problem, out, plt))
    for col, label, fname in series:
        fig, ax = plt.subplots(figsize=(7, 3.5), constrained_layout=True)
        for name, run in runs.items():
            ax.plot(run.t, run.column(col), label=f"{name} (simulated)")
        ax.plot(traj.t, traj.column(col), "k:", label="optimiser")
        ax.axvline(T, color="grey", lw=0.8)
        ax.set_xlabel("t (s)")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        paths.append(_save(fig, out / fname))
    return paths


def _drive_figure(robot, traj, reference, limits, problem, out, plt):
    """Motor speeds and spring deflections (the flexible joints) of the optimal motion, and
    of the DAE answer if there is one, with the limits as dashed lines."""
    flexible = [j for j, joint in enumerate(robot.spec.joints, start=1) if joint.flexible]
    rows = 2 if flexible else 1
    fig, axes = plt.subplots(rows, 1, figsize=(7, 2.6 * rows + 0.6), sharex=True, constrained_layout=True,
                             squeeze=False)
    bound = {u.name: u for u in limits}
    for j in range(1, robot.nu + 1):
        name = f"q{j}_motor" if j in flexible else f"q{j}"
        line, = axes[0, 0].plot(traj.t, traj.column("v_" + name), label=f"joint {j}")
        if reference is not None:
            axes[0, 0].plot(reference.t, reference.column("v_" + name), ":", color=line.get_color())
        for side in ("upper", "lower"):
            u = bound.get(f"v_{name} {side}")
            if u is not None:
                axes[0, 0].axhline(u.limit, ls="--", lw=0.8, color=line.get_color())
        if j in flexible:
            axes[1, 0].plot(traj.t, traj.joint_deflection(j), color=line.get_color(), label=f"joint {j}")
            if reference is not None:
                axes[1, 0].plot(reference.t, reference.joint_deflection(j), ":", color=line.get_color())
            u = bound.get(f"spring deflection {j}")
            if u is not None:
                for sign in (1, -1):
                    axes[1, 0].axhline(sign * u.limit, ls="--", lw=0.8, color=line.get_color())
    axes[0, 0].set_ylabel("motor speed (rad/s)")
    title = "drives — solid: optimal" + (", dotted: DAE answer" if reference is not None else "")
    axes[0, 0].set_title(title + ", dashed: limits", fontsize=10)
    if flexible:
        axes[1, 0].set_ylabel("q_motor − q_link (rad)")
    axes[-1, 0].set_xlabel("t (s)")
    for ax in axes[:, 0]:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    return _save(fig, Path(out) / "drives.png")


def sweep_figures(plan, rows: dict, out) -> list:
    """Figures of a sweep's metrics: a heat map per metric for a 2-D numeric grid, a curve
    for one swept value, scatter plots against each value otherwise. Cases without a
    value (failed, invalid, not settled) are grey cells or left out."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    out = Path(out)
    ordered = [rows[k] for k in sorted(rows)]
    axes = plan.spec.axes()
    numeric = [p for p in plan.paths
               if all(isinstance(r.get(p), (int, float)) and not isinstance(r.get(p), bool) for r in ordered)]
    files = []
    kinds = [e if isinstance(e, str) else e.get("metric") for e in plan.metric_entries]
    for (name, unit), kind, entry in zip(plan.metrics, kinds, plan.metric_entries):
        label = f"{name} ({unit})"
        meaning = metric_meaning(entry, plan.problem.t_final)
        z = np.array([r.get(name) if isinstance(r.get(name), (int, float)) else np.nan for r in ordered], float)
        if axes and len(axes) == 2 and len(numeric) == 2 and len(ordered) == len(plan.cases):
            (px, (xs, fx)), (py, (ys, fy)) = axes.items()
            grid = z.reshape(len(xs), len(ys)).T          # the first path varies slowest
            fig, ax = plt.subplots(figsize=(6.5, 5), constrained_layout=True)
            cmap = matplotlib.colormaps["viridis"].with_extremes(bad="0.8")
            finite = grid[np.isfinite(grid)]
            # values over more than two decades (deflections across a stiffness range): log colours
            wide = finite.size and finite.min() > 0 and finite.max() > 100 * finite.min()
            norm = matplotlib.colors.LogNorm(finite.min(), finite.max()) if wide else None
            mesh = ax.pcolormesh(xs, ys, np.ma.masked_invalid(grid), shading="nearest", cmap=cmap, norm=norm)
            fig.colorbar(mesh, ax=ax, label=label)
            ax.set_xscale("log" if fx == "log" or _spans_decades(xs) else "linear")
            ax.set_yscale("log" if fy == "log" or _spans_decades(ys) else "linear")
            ax.set_xlabel(_path_label(px))
            ax.set_ylabel(_path_label(py))
            failed = sum(1 for r in ordered if r.get("status") != "ok")
            unsettled = int(np.isnan(grid).sum()) - failed
            notes = [f"{failed} failed/invalid"] if failed else []
            if unsettled and kind == "settling_time":
                notes.append(f"{unsettled} not settled by t = {plan.problem.t_final:g} s")
            elif unsettled:
                notes.append(f"{unsettled} without a value")
            note = f"\ngrey: {', '.join(notes)}" if notes else ""
            ax.set_title(f"{plan.name}: {name}\n{meaning}{note}", fontsize=9)
        elif len(numeric) == 1 and len(plan.paths) == 1:
            x = np.array([r[numeric[0]] for r in ordered], float)
            fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
            ax.plot(x, z, "o" if kind == "final" else "o-", ms=3)    # a snapshot: no line between cases
            if (axes and axes[numeric[0]][1] == "log") or _spans_decades(x):
                ax.set_xscale("log")
            if _spans_decades(z):
                ax.set_yscale("log")
            ax.set_xlabel(_path_label(numeric[0]))
            ax.set_ylabel(label)
            ax.set_title(f"{plan.name}: {name}\n{meaning}", fontsize=9)
            ax.grid(True, alpha=0.3)
        elif numeric:
            fig, axs = plt.subplots(1, len(numeric), figsize=(4 * len(numeric), 3.6), constrained_layout=True,
                                    squeeze=False)
            for ax, p in zip(axs[0], numeric):
                x = np.array([r[p] for r in ordered], float)
                ax.plot(x, z, "o", ms=3)
                ax.set_xscale("log" if _spans_decades(x) else "linear")
                ax.set_yscale("log" if _spans_decades(z) else "linear")
                ax.set_xlabel(_path_label(p))
                ax.grid(True, alpha=0.3)
            axs[0][0].set_ylabel(label)
            fig.suptitle(f"{plan.name}: {name}\n{meaning}", fontsize=9)
        else:
            continue
        files.append(_save(fig, out / f"sweep_{name}.png"))
    return files


def metric_meaning(entry, t_final: float) -> str:
    """What a sweep metric measures, in words, for a figure's title (``t_final`` in s)."""
    from .results.metrics import KINDS

    entry = {"metric": entry} if isinstance(entry, str) else dict(entry)
    kind = entry["metric"]
    o = {**KINDS.get(kind, ({}, None))[0], **entry}
    words = {
        "peak_joint_deflection": lambda: f"largest |q{o['joint']}_motor − q{o['joint']}_link| over 0–{t_final:g} s",
        "peak_tip_deflection": lambda: f"largest tip deflection of link {o['link']} (own frame) over 0–{t_final:g} s",
        "settling_time": lambda: f"time after which {o['signal']} stays within {o['band']:g} × its peak of "
                                 f"{o['target']:g}",
        "residual_vibration_rms": lambda: f"RMS of {o['signal']} about its mean for t ≥ {o['after']} s",
        "max_torque": lambda: f"largest |τ{o['joint']}| over 0–{t_final:g} s",
        "path_error": lambda: "largest distance of the end effector from the task",
        "peak": lambda: f"largest |{o['signal']}| over 0–{t_final:g} s",
        "final": lambda: f"{o['signal']} at t = {t_final:g} s: one instant of the motion, not an amplitude",
    }
    return words[kind]() if kind in words else str(kind)


def _spans_decades(values, decades: float = 2.0) -> bool:
    """Positive values over more than ``decades`` decades: better seen on a log axis."""
    import numpy as np

    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    return bool(v.size) and v.min() > 0 and v.max() > 10**decades * v.min()


def _path_label(path: str) -> str:
    """A swept path with its SI unit, e.g. 'joints.1.stiffness (N·m/rad)'."""
    from .config.problem_base import key_unit
    from .results.series import axis_label

    return axis_label(path, key_unit(path))


def _ocp_reference_figures(robot, traj, reference, runs, problem, out, plt) -> list:
    """End-effector heading (sum of the link angles about z) of the OCP and of the DAE
    answer, and the path error of the re-simulated OCP torques."""
    import casadi as ca

    from .solvers.inverse import path_error
    from .solvers.tasks import Orientation

    q = ca.SX.sym("q", robot.nq)
    heading = ca.Function("heading", [q], [Orientation(axis="z", value=0.0).output(robot, q)])
    paths = []
    fig, ax = plt.subplots(figsize=(7, 3.5), constrained_layout=True)
    for name, tr, style in (("minimum effort (OCP)", traj, "-"), ("DAE inverse (fixed heading)", reference, "--")):
        ax.plot(tr.t, np.array(heading.map(len(tr.t))(tr.q.T)).ravel(), style, label=name)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("end-effector heading (rad)")
    ax.set_title(f"{problem.name}: redundancy resolution")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    paths.append(_save(fig, Path(out) / "heading.png"))
    run = runs.get("optimal torques")
    if run is not None:
        fig, ax = plt.subplots(figsize=(7, 3.5), constrained_layout=True)
        for k, task in enumerate(problem.path, start=1):
            ax.semilogy(run.t, np.maximum(path_error(run, task)["series"], 1e-16), label=f"path {k}, re-simulated")
            ax.semilogy(traj.t, np.maximum(path_error(traj, task)["series"], 1e-16), ".", ms=2,
                        label=f"path {k}, optimiser (nodes)")
        ax.set_xlabel("t (s)")
        ax.set_ylabel("distance from the path (m)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        paths.append(_save(fig, Path(out) / "path_error.png"))
    return paths


def campbell_figure(rates, F, orders, path, title="", labels=None):
    """Natural frequencies F (Hz, one column per mode, sorted by frequency at each rate)
    against the spin rate (rad/s), with the per-revolution lines k Ω/2π; ``labels`` name
    the modes (what each mostly moves)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    for m in range(F.shape[1]):
        name = f"{m + 1}: {labels[m]}" if labels else f"mode {m + 1}"
        ax.plot(rates, F[:, m], "o-", ms=2.5, lw=1, label=name if F.shape[1] <= 12 else None)
    for k, style in zip(orders, ["--", ":", "-.", (0, (5, 1, 1, 1))] * 4):
        ax.plot(rates, k * np.asarray(rates) / (2 * np.pi), color="k", ls=style, lw=0.9, label=f"{k}× per revolution")
    ax.set_xlabel("spin rate Ω (rad/s)")
    ax.set_ylabel("natural frequency (Hz)")
    ax.set_ylim(0, 1.05 * float(np.max(F)))
    ax.set_title(title + "\n(modes numbered by frequency at each rate)", fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, ncol=2)
    return _save(fig, path)


def robustness_figure(rows, problem, path, T: float):
    """Residual tip vibration (m, largest |tip deflection| over the settle window after T)
    against the relative error of the plant's parameter (%), one curve per design, log
    axis; the dashed grey line is 5 % of the rigid-model feedforward's at each error. One
    panel at equal move time T (s), and one with each method at its own minimum time if the
    rows have them."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .runners.robustness import LABELS

    comparisons = list(dict.fromkeys(r["comparison"] for r in rows))
    fig, axes = plt.subplots(1, len(comparisons), figsize=(7.5 * len(comparisons), 4.8), constrained_layout=True,
                             squeeze=False, sharey=True)
    styles = {"rigid": ("k", "o"), "zv": ("tab:orange", "v"), "zvd": ("tab:green", "^"), "ei": ("tab:purple", "s"),
              "nominal_ocp": ("tab:blue", "D"), "robust_ocp": ("tab:red", "*")}
    floor = 1e-12          # a residual of exactly 0 cannot be drawn on a log axis
    for ax, comparison in zip(axes[0], comparisons):
        for method in problem.methods:
            mine = [r for r in rows if r["method"] == method and r["comparison"] == comparison and r["status"] == "ok"]
            if not mine:
                continue
            x = 100 * np.array([r["error"] for r in mine])
            y = np.maximum(np.array([r["residual_tip_m"] for r in mine], float), floor)
            colour, marker = styles[method]
            label = LABELS[method] + ("" if comparison == "equal_time" else f", T = {mine[0]['T_s']:.3f} s")
            ax.semilogy(x, y, marker=marker, color=colour, ms=4, lw=1.2, label=label)
            if method == "rigid":
                ax.semilogy(x, 0.05 * y, ls="--", color="0.5", lw=1, label="5 % of the rigid feedforward's")
        ax.axvspan(-20, 20, color="0.93", zorder=0)
        ax.set_xlabel(f"error of {problem.parameter} (% of {problem.nominal_value:g})")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8, ncol=2)
        ax.set_title(f"all moves end at T = {T:.3f} s" if comparison == "equal_time" else
                     f"each at its own minimum time, |τ| ≤ {problem.torque_bound:g} N·m", fontsize=9)
    axes[0][0].set_ylabel("residual tip vibration after T (m)")
    fig.suptitle(f"{problem.description or problem.name}\nresidual = max |tip deflection| over {problem.settle:g} s "
                 "after the move (shaded: ±20 %)", fontsize=9)
    return _save(fig, path)
