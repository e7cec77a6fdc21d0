"""Problem files run end to end: one case or many (sweeps), results written to files and
figures. The CLI and the notebooks call these.

One runner per problem kind, in :data:`RUNNERS`, and one check per kind, in
:data:`~flexoc.runners.checks.CHECKS`; :func:`run_problem` loads a file (or takes a
validated spec), checks it as ``flexoc check`` does, and hands it to the runner of its
``kind`` inside a :class:`~flexoc.runners.outputs.RunFolder` (one run per folder, with a
manifest) and with interrupts that no solver can swallow.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

from .._common import Interrupted, check_interrupt, interruptible
from ..config.problem import load_problem
from ..errors import ConfigError
from .campbell import run_campbell_problem
from .checks import check_problem
from .inverse import run_inverse_problem
from .ocp import run_ocp_problem
from .outputs import MANIFEST, RunFolder, check_out_dir
from .robustness import run_robustness_problem
from .simulate import run_simulate_problem

#: problem kind -> runner(problem, out_dir, *, progress, log) -> summary dict
RUNNERS = {"simulate": run_simulate_problem, "inverse": run_inverse_problem, "ocp": run_ocp_problem,
           "campbell": run_campbell_problem, "robustness": run_robustness_problem}


def run_problem(source, *, out_dir=None, overrides=None, progress: bool = True, log=print,
                allow_outside: bool = False) -> dict:
    """Run a problem file (or a validated problem spec) and write its files and figures.

    Parameters
    ----------
    source
        A problem file, its content as a dict, or a spec from :func:`~flexoc.load_problem`.
    out_dir
        The output folder (default ``out/<problem name>``): new, empty, or one that an
        earlier run wrote, which this run replaces whole (see :mod:`flexoc.runners.outputs`).
    overrides
        Dotted keys to set, as :func:`~flexoc.config.problem.load_problem` takes them.
    progress, log
        Show progress bars; where to send the progress lines.
    allow_outside
        Read robot and table files outside the problem's folder and the working directory.

    Returns
    -------
    dict
        The summary (also in ``summary.json``); ``run.json`` in the folder records the state.

    Raises
    ------
    ConfigError
        For invalid input, before anything is written.
    flexoc._common.Interrupted
        (a KeyboardInterrupt) on Ctrl-C or SIGTERM, its message saying what was left.
    """
    with interruptible():
        if isinstance(source, (str, os.PathLike, Mapping)):
            problem = load_problem(source, overrides=overrides, allow_outside=allow_outside)
        else:
            problem = source
        out = Path(out_dir) if out_dir else Path("out") / problem.name
        check_out_dir(out)
        check_problem(problem)
        folder = RunFolder(out, problem, overrides=overrides)
        try:
            with folder:
                summary = RUNNERS[problem.kind](problem, folder.path, progress=progress, log=log)
                check_interrupt()         # an interrupt a solver returned as a failure
                ok = bool(summary.get("success"))
                folder.finish("complete" if ok else "failed", success=ok)
        except KeyboardInterrupt as exc:
            if isinstance(exc, Interrupted):
                raise
            left = (f"what was written is in {folder.left}, marked interrupted in {folder.left / MANIFEST}"
                    if folder.left else f"nothing was written ({out} is as it was)")
            raise Interrupted(f"interrupted: {left}") from None
        except ConfigError as exc:        # found only while running: say which file
            if problem.source in str(exc):
                raise
            raise ConfigError(f"invalid problem file {problem.source}: {exc}") from None
    return summary


__all__ = ["RUNNERS", "run_problem"]
