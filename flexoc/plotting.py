"""Matplotlib figures of trajectories (imported lazily; the Agg backend needs no screen)."""

from __future__ import annotations

from pathlib import Path

from .trajectory import write_atomically

LABELS = {"t": "t (s)"}


def _axis_label(name: str) -> str:
    if name in LABELS:
        return LABELS[name]
    if name.startswith(("tip", "ee_")):
        return f"{name} (m)"
    if name.startswith("energy"):
        return f"{name} (J)"
    if name.startswith("tau"):
        return f"{name} (N·m)"
    return name


def plot_cases(trajectories: dict, plot: dict, path: str | Path) -> Path:
    """One figure: the series ``plot['y']`` against ``plot['x']`` for each case.

    ``trajectories`` maps a case label to its Trajectory. Written atomically as PNG
    (or PDF/SVG by extension).
    """
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ys = plot["y"] if isinstance(plot["y"], list) else [plot["y"]]
    fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
    for label, traj in trajectories.items():
        for y in ys:
            name = label if len(ys) == 1 else f"{label}: {y}"
            style = "-" if traj.success else ":"
            ax.plot(traj.column(plot.get("x", "t")), traj.column(y), style,
                    label=name + ("" if traj.success else " (incomplete)"))
    ax.set_xlabel(plot.get("xlabel") or _axis_label(plot.get("x", "t")))
    ax.set_ylabel(plot.get("ylabel") or (_axis_label(ys[0]) if len(ys) == 1 else ""))
    if plot.get("ylim"):
        ax.set_ylim(*plot["ylim"])
    if plot.get("title"):
        ax.set_title(plot["title"])
    ax.grid(True, alpha=0.3)
    if len(trajectories) * len(ys) > 1:
        ax.legend(fontsize=8)
    buf = io.BytesIO()
    fmt = Path(path).suffix.lstrip(".") or "png"
    fig.savefig(buf, format=fmt, dpi=120)
    plt.close(fig)
    return write_atomically(path, buf.getvalue())
