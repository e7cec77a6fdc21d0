"""Helpers shared by several modules (one home each): atomic file writes, plain JSON,
interrupts (Ctrl-C, SIGTERM) that solvers cannot swallow, and wall-time limits."""

from __future__ import annotations

import os
import signal
import sys
import tempfile
import threading
from contextlib import contextmanager
from pathlib import Path

import numpy as np


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_UMASK = _umask()


def write_atomically(path: str | os.PathLike, text: str | bytes) -> Path:
    """Write ``text`` to ``path`` through a temporary file in the same folder and a rename,
    so a crash never leaves a half-written file under the final name."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(text.encode() if isinstance(text, str) else text)
        os.chmod(tmp, 0o666 & ~_UMASK)          # mkstemp makes it 0600; give it a normal file's mode
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def jsonable(x):
    """JSON stand-in for numpy scalars and arrays (others: their str)."""
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    return str(x)


# ------------------------------------------------------------------ interrupts and time limits
class Interrupted(KeyboardInterrupt):
    """A run stopped by Ctrl-C (SIGINT) or SIGTERM; the message says what was left."""


_INTERRUPT = {"requested": False, "signal": None, "depth": 0}


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


@contextmanager
def interruptible():
    """Within this block SIGINT and SIGTERM raise KeyboardInterrupt *and are remembered*.

    SUNDIALS and IPOPT (through CasADi) catch a KeyboardInterrupt raised while they run and
    return a failure instead (IDAS: ``IDA_RES_FAIL``; IPOPT: ``NonIpopt_Exception_Thrown``);
    :func:`interrupt_requested` then still says that the user asked to stop, and
    :func:`check_interrupt` raises it again. Outside the main thread (where signals cannot
    be handled) the block runs unchanged. Blocks nest; leaving the outermost one forgets
    the interrupt (it has been raised by then).
    """
    if not _main_thread():
        yield
        return
    signals = [signal.SIGINT] + ([signal.SIGTERM] if hasattr(signal, "SIGTERM") else [])
    previous = {s: signal.getsignal(s) for s in signals}
    if not _INTERRUPT["depth"]:
        _INTERRUPT.update(requested=False, signal=None)
    _INTERRUPT["depth"] += 1

    def handler(signum, frame):
        _INTERRUPT.update(requested=True, signal=signum)
        raise KeyboardInterrupt

    for s in signals:
        signal.signal(s, handler)
    try:
        yield
    except BaseException as exc:
        # a KeyboardInterrupt raised inside a C extension's conversion code can surface as
        # another exception (SystemError, RuntimeError): an interrupt is what happened
        if _INTERRUPT["requested"] and not isinstance(exc, KeyboardInterrupt):
            raise KeyboardInterrupt from exc
        raise
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
        _INTERRUPT["depth"] -= 1
        if not _INTERRUPT["depth"]:            # outside every block, nothing is pending
            _INTERRUPT.update(requested=False, signal=None)


def interrupt_requested() -> bool:
    """Whether SIGINT or SIGTERM arrived inside the current :func:`interruptible` block."""
    return bool(_INTERRUPT["requested"])


def check_interrupt() -> None:
    """Raise KeyboardInterrupt if an interrupt arrived (and a solver swallowed it)."""
    if _INTERRUPT["requested"]:
        raise KeyboardInterrupt


class WallTimeExceeded(Exception):
    """A case ran longer than its wall-time limit."""


class WallTimeLimit:
    """State of a :func:`wall_time_limit` block: ``seconds`` and whether it ``expired``."""

    def __init__(self, seconds):
        self.seconds = seconds
        self.expired = False
        self.enforced = False


@contextmanager
def wall_time_limit(seconds: float | None):
    """Stop the block after ``seconds`` of wall time (None: no limit).

    SIGALRM raises :class:`WallTimeExceeded` in the block; inside SUNDIALS the solver stops
    with a failure instead, so test ``limit.expired`` after it. Enforced in the main thread
    on POSIX systems (``limit.enforced``); elsewhere (Dask worker threads) not at all.
    """
    limit = WallTimeLimit(seconds)
    if not seconds:
        yield limit
        return
    # registered even where it is not enforced, so that the integration is the same
    # (pieces, see flexoc.solvers.integration) in every process and thread of a sweep
    _LIMITS.append(limit)
    try:
        if not hasattr(signal, "setitimer") or not _main_thread():
            yield limit
            return

        def handler(signum, frame):
            limit.expired = True
            raise WallTimeExceeded(f"stopped after the wall-time limit of {seconds:g} s")

        previous = signal.signal(signal.SIGALRM, handler)
        limit.enforced = True
        signal.setitimer(signal.ITIMER_REAL, float(seconds))
        try:
            yield limit
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0.0)
            signal.signal(signal.SIGALRM, previous)
    finally:
        _LIMITS.remove(limit)


#: the wall-time limits in force (innermost last)
_LIMITS: list = []


def wall_time_limited() -> bool:
    """Whether the code runs inside a :func:`wall_time_limit` block (enforced or not)."""
    return bool(_LIMITS)


def wall_time_expired() -> bool:
    """Whether a :func:`wall_time_limit` in force has expired (a solver that swallowed its
    signal must then stop, not retry)."""
    return any(limit.expired for limit in _LIMITS)


_NOTICES: set[str] = set()


def notice_once(text: str, key: str | None = None) -> None:
    """A one-line notice ``flexoc: text`` on stderr, once per process (per ``key`` if given,
    else per text)."""
    key = text if key is None else key
    if key not in _NOTICES:
        _NOTICES.add(key)
        sys.stderr.write(f"flexoc: {text}\n")
        sys.stderr.flush()
