"""Compile CasADi Functions to native code with the system C compiler, cached on disk.

The cache
---------
One folder holds every compiled library: :func:`cache_dir`, which is ``$FLEXOC_CACHE_DIR``
when set, else ``$XDG_CACHE_HOME/flexoc``, else ``~/.cache/flexoc``. Delete the folder to
clear it. A library is named ``<function>_<hash>.so``; the hash (SHA-256) covers everything
that decides its machine code: the Function as CasADi serializes it
(``Function.serialize()``, exact and cheap — a few ms where generating the C source costs
tens), the derivatives it carries, the CasADi version, the compiler (path and
``--version``) and its flags. A changed graph gets another name, so a stale library is never
loaded; nothing is compiled twice, by this process or the next.

Processes and Dask workers may share the folder: the compiler writes to a uniquely named
temporary file that is renamed into place (atomic), and a lock file per library (POSIX
``flock``) makes a second process wait for the first one's compilation instead of
repeating it.

Optimisation level (:func:`optimisation_flags`), chosen by measurement
-----------------------------------------------------------------------
gcc 12 on this project's graphs, 2 cores under load (load average 3–6); time of gcc, and
µs per evaluation of the function (batched, ``benchmarks/bench_simulation.py`` section 6):

    library                                        instructions  gcc -O0         gcc -O1         gcc -O2
    single link (4 modes), inverse dyn. + Jacobian       15 652  0.6 s, 5.6 µs   1.7 s, 1.4 µs   4.3 s, 1.4 µs
    single link (4 modes), forward dynamics               5 352  0.3 s, 3.5 µs   0.8 s, 1.4 µs   1.2 s, 1.3 µs
    6-link 2-mode, inverse dynamics                      35 793  3.1 s, 46 µs    12 s, 12 µs     —
    6-link, inverse dynamics + reverse derivative       115 825  9.4 s           143 s           —
    6-link, the inverse dynamics' full Jacobian         746 303  121 s           —               —

(CasADi's virtual machine: 21 µs for the single link's inverse dynamics, 230 µs for the
6-link's.) -O2 buys nothing over -O1 at 2–3× the compile time; -O1 runs 3–4× faster than -O0,
but its register allocation grows faster than linearly with the size of CasADi's
single-function code, so libraries above :data:`O1_LIMIT` instructions (the function and
its derivatives together) are compiled at -O0, still 5× faster than the virtual machine.
Even -O0 grows faster than linearly, in gcc's out-of-SSA pass, with the live variables of
one function: the 6-link robot with flexible joints (36 coordinates, a larger graph than the
table's) has a reverse derivative of 414k instructions and 31k locals that took 60 s, and
318k once the inverse dynamics' common subexpressions are merged, 24 s.

A library's C files are compiled side by side (:func:`start_library` queues one compiler per
file, at most one per core, the largest first) and linked once all are done; a caller may
start several libraries before waiting for any (``flexoc.solvers.simulate.start_kernel``).
``-ffp-contract=off`` keeps the arithmetic of the virtual machine (no fused multiply-add),
so compiled and interpreted runs agree to the last bits.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Mapping
from pathlib import Path

import casadi as ca

from ..errors import ModelError

#: environment variable naming the cache folder
CACHE_ENV = "FLEXOC_CACHE_DIR"
#: graphs up to this many instructions are compiled at -O1, larger ones at -O0 (see above)
O1_LIMIT = 20_000
#: flags every library is compiled with, besides the optimisation level
BASE_FLAGS = ("-ffp-contract=off", "-fPIC", "-shared")
#: the derivative functions a library can carry: CasADi's name prefix for each
DERIVATIVES = {"jacobian": "jac", "forward": "fwd1", "reverse": "adj1"}

#: what this process did: libraries compiled, loaded from the disk cache, found in memory
STATS = {"compiled": 0, "loaded": 0, "reused": 0, "compile_time": 0.0}

_LOADED: dict[Path, ca.Function] = {}


def cache_dir() -> Path:
    """The folder of compiled libraries: ``$FLEXOC_CACHE_DIR``, else
    ``$XDG_CACHE_HOME/flexoc``, else ``~/.cache/flexoc`` (created on first use)."""
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV]).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base).expanduser() / "flexoc"


def find_c_compiler() -> str | None:
    """Path of the C compiler (``$CC``, else cc/gcc/clang on PATH), or None."""
    for cand in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if cand and shutil.which(cand):
            return shutil.which(cand)
    return None


def c_compiler() -> str:
    """Path of the C compiler; :class:`~flexoc.errors.ModelError` if there is none."""
    cc = find_c_compiler()
    if cc is None:
        raise ModelError("no C compiler found (set $CC or install gcc) — needed to compile CasADi Functions")
    return cc


@functools.lru_cache(maxsize=8)
def _compiler_identity(cc: str) -> str:
    """Path and first ``--version`` line of the compiler (part of every cache key)."""
    try:
        out = subprocess.run([cc, "--version"], capture_output=True, text=True, timeout=30).stdout
    except (OSError, subprocess.SubprocessError):
        out = ""
    return f"{cc} {(out.splitlines() or [''])[0]}"


def optimisation_flags(n_instructions: int) -> tuple[str, ...]:
    """Compiler flags for a graph of ``n_instructions`` (see the module's table)."""
    return ("-O1" if n_instructions <= O1_LIMIT else "-O0", *BASE_FLAGS)


def _note(text: str) -> None:
    sys.stderr.write(text)
    sys.stderr.flush()


def _lock(path: Path):
    """An open file holding an exclusive lock on ``path`` (POSIX flock; None where there is
    no flock: unique names and os.replace still protect)."""
    try:
        import fcntl
    except ImportError:          # pragma: no cover - Windows
        return None
    fh = open(path, "a+")
    try:
        fcntl.flock(fh, fcntl.LOCK_EX)
    except BaseException:
        fh.close()
        raise
    return fh


def _unlock(fh) -> None:
    if fh is not None and not fh.closed:
        import fcntl

        fcntl.flock(fh, fcntl.LOCK_UN)
        fh.close()


class _Job:
    """One compiler process, queued until a core is free (:func:`_pump`)."""

    def __init__(self, argv: list, size: int, log: Path):
        self.argv, self.size, self.log, self.proc, self.error = argv, size, log, None, None

    def start(self):
        try:
            with open(self.log, "w") as err:
                self.proc = subprocess.Popen(self.argv, stdout=subprocess.DEVNULL, stderr=err)
        except OSError as exc:          # the compiler could not be started: a failed job
            self.error = f"{self.argv[0]}: {exc}"

    @property
    def done(self) -> bool:
        return self.error is not None or self.proc is not None and self.proc.poll() is not None

    def wait(self) -> tuple[int, str]:
        """(exit code, stderr) once it ran; keeps the queue moving while it waits."""
        while not self.done:
            with _QUEUE_LOCK:
                cancelled = self.proc is None and self.error is None and self not in _QUEUE
            if cancelled:
                return 1, "cancelled"
            _pump()
            if self.proc is not None:
                try:
                    self.proc.wait(timeout=0.05)
                except subprocess.TimeoutExpired:
                    pass
            else:
                time.sleep(0.05)
        _pump()
        if self.error is not None:
            return 1, self.error
        return self.proc.returncode, self.log.read_text(errors="replace")

    def cancel(self):
        with _QUEUE_LOCK:
            if self in _QUEUE:
                _QUEUE.remove(self)
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()


#: compiler processes waiting for a core, and running (this process's; at most one per core)
_QUEUE: list[_Job] = []
_RUNNING: list[_Job] = []
_QUEUE_LOCK = threading.Lock()


def _pump() -> None:
    """Start queued compilations, the largest source first, while fewer run than there are cores:
    the largest file is the critical path, and the small ones fill the other cores around it."""
    with _QUEUE_LOCK:                   # threads of one process share the queue
        _RUNNING[:] = [job for job in _RUNNING if not job.done]
        while _QUEUE and len(_RUNNING) < (os.cpu_count() or 1):
            job = max(_QUEUE, key=lambda j: j.size)
            _QUEUE.remove(job)
            job.start()
            if not job.done:
                _RUNNING.append(job)


class Pending:
    """A library whose compilation :func:`start_library` started; :meth:`result` waits for
    it. While it is pending its lock is held: another process asking for the same library
    waits for this one."""

    def __init__(self, lib: Path, what: str, quiet: bool, cc: str, flags, lock, tmp: Path, jobs, objects):
        self.lib, self._what, self._quiet, self._cc, self._flags = lib, what, quiet, cc, flags
        self._lock, self._tmp, self._jobs, self._objects = lock, tmp, jobs, objects
        self._t0 = time.perf_counter()
        self._outcome = None            # the path, or the exception, once finished

    def result(self) -> Path:
        """The library's path once compiled (ModelError if the compiler failed); the same
        answer on every later call."""
        if self._outcome is None:
            try:
                self._outcome = self._finish()
            except BaseException as exc:
                self._outcome = exc
        if isinstance(self._outcome, BaseException):
            raise self._outcome
        return self._outcome

    def cancel(self) -> None:
        """Stop the compilation (its compilers killed, its files removed, its lock released)."""
        if self._outcome is None:
            self._outcome = ModelError(f"compiling {self._what} was cancelled")
            self._cleanup()

    def _cleanup(self) -> None:
        for job in self._jobs:
            job.cancel()
        shutil.rmtree(self._tmp, ignore_errors=True)
        _unlock(self._lock)

    def _finish(self) -> Path:
        try:
            errors = [job.wait() for job in self._jobs]
            failed = [err for code, err in errors if code != 0]
            out = self._tmp / "lib.so"
            if not failed:
                link = subprocess.run([self._cc, *self._flags, *map(str, self._objects), "-o", str(out), "-lm"],
                                      capture_output=True, text=True)
                failed = [link.stderr] if link.returncode != 0 else []
            if failed:
                if not self._quiet:
                    _note(f"flexoc: compiling {self._what} failed\n")
                raise ModelError(f"compiling {self._what} failed ({self._cc} {' '.join(self._flags)}):\n"
                                 + "\n".join(failed)[-2000:])
            os.replace(out, self.lib)          # atomic: readers see no library or a whole one
            dt = time.perf_counter() - self._t0
            STATS["compiled"] += 1
            STATS["compile_time"] += dt
            if not self._quiet:
                _note(f"flexoc: compiled {self._what}, ready after {dt:.1f} s\n")
            return self.lib
        finally:
            self._cleanup()


def start_library(name: str, key: str, write_source: Callable[[Path], tuple[Path, int]], *,
                  flags: tuple[str, ...] | None = None, directory: str | os.PathLike | None = None,
                  quiet: bool = False) -> Path | Pending:
    """The library's path if it is in the cache, else a :class:`Pending` compilation: its
    sources written and a compiler queued for each file (running as soon as a core is
    free, the largest file first), so that the caller can start others before waiting.
    Arguments as :func:`cached_library`."""
    directory = Path(directory) if directory else cache_dir()
    directory.mkdir(parents=True, exist_ok=True)
    cc = c_compiler()
    rule = list(flags) if flags is not None else [f"auto -O1 up to {O1_LIMIT} instructions, else -O0", *BASE_FLAGS]
    digest = hashlib.sha256("\0".join([key, _compiler_identity(cc), *rule]).encode()).hexdigest()[:24]
    lib = directory / f"{name}_{digest}.so"
    if lib.exists():
        return lib
    lock = _lock(directory / f".{name}_{digest}.lock")
    tmp, jobs = None, []
    try:
        if lib.exists():                  # another process compiled it while we waited
            _unlock(lock)
            return lib
        tmp = Path(tempfile.mkdtemp(prefix=f".{name}_{digest}.", dir=directory))
        source, size = write_source(tmp)
        flags = tuple(flags) if flags is not None else optimisation_flags(size)
        opt = next((f for f in flags if f.startswith("-O")), "")
        what = f"{name} ({size:,} instructions, {Path(cc).name} {opt})"
        if not quiet:
            _note(f"flexoc: compiling {what} — once, cached in {directory} ...\n")
        sources = source if isinstance(source, list) else [source]
        objects = [Path(src).with_suffix(".o") for src in sources]
        compile_flags = [f for f in flags if f != "-shared"]
        for src, obj in zip(sources, objects):
            jobs.append(_Job([cc, *compile_flags, "-c", str(src), "-o", str(obj)], Path(src).stat().st_size,
                             Path(obj).with_suffix(".log")))
        with _QUEUE_LOCK:
            _QUEUE.extend(jobs)
        _pump()
        return Pending(lib, what, quiet, cc, flags, lock, tmp, jobs, objects)
    except BaseException:
        for job in jobs:
            job.cancel()
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
        _unlock(lock)
        raise


def cached_library(name: str, key: str, write_source: Callable[[Path], tuple[Path, int]], *,
                   flags: tuple[str, ...] | None = None, directory: str | os.PathLike | None = None,
                   quiet: bool = False) -> Path:
    """Path of the shared library ``<name>_<hash>.so`` in the cache, compiled first if absent.

    ``key`` must determine the library's content exactly (the hash also covers the
    compiler and the flags); ``write_source(folder)`` writes the C source into ``folder``
    and returns its path (or a list of paths: compiled side by side, then linked) and
    the number of instructions it holds — it is called only on a cache miss. ``flags``
    None: :func:`optimisation_flags` of that size (the hash then covers the rule,
    :data:`O1_LIMIT` and :data:`BASE_FLAGS`). When the compiler starts and when it ends, a
    note on stderr says what is compiled, where it goes and how long it took (``quiet``
    silences it).
    """
    found = start_library(name, key, write_source, flags=flags, directory=directory, quiet=quiet)
    return found.result() if isinstance(found, Pending) else found


def _derivative_list(derivatives, with_jacobian: bool) -> tuple[str, ...]:
    if derivatives is None:
        derivatives = ("jacobian",) if with_jacobian else ()
    elif isinstance(derivatives, str):
        derivatives = (derivatives,)
    unknown = [d for d in derivatives if d not in DERIVATIVES]
    if unknown:
        raise ModelError(f"`derivatives`: unknown {unknown}; expected some of {', '.join(DERIVATIVES)}")
    return tuple(sorted(set(derivatives)))


def _load(name: str, lib: Path) -> ca.Function:
    if lib in _LOADED:
        STATS["reused"] += 1
        return _LOADED[lib]
    fn = ca.external(name, str(lib))
    _LOADED[lib] = fn
    STATS["loaded"] += 1
    return fn


def compile_function(fn: ca.Function, directory: str | os.PathLike | None = None,
                     flags: tuple[str, ...] | None = None, *, with_jacobian: bool = False,
                     derivatives=None, quiet: bool = False) -> ca.Function:
    """``fn`` as compiled code: a casadi.Function with the same signature, from the cache.

    Parameters
    ----------
    fn : the Function (SX or MX, with no calls to Functions that have no C code).
    directory : cache folder (default :func:`cache_dir`).
    flags : compiler flags (default :func:`optimisation_flags` for the graph's size).
    derivatives : derivative functions the library also holds, which CasADi then uses
        for AD through the compiled function: ``"jacobian"`` (every output with respect to
        every input; fastest to evaluate, largest to compile), ``"forward"`` or
        ``"reverse"`` (one directional derivative: small code, CasADi sweeps it once per
        direction), or a tuple of them. ``with_jacobian=True`` is ``derivatives="jacobian"``.
    quiet : no note on stderr while the compiler runs.

    The first call for a graph compiles it (seconds to a minute, with a note on stderr);
    every later call, in any process, loads the library (milliseconds).
    """
    return start_function(fn, directory, flags, with_jacobian=with_jacobian, derivatives=derivatives,
                          quiet=quiet)()


def start_function(fn: ca.Function, directory: str | os.PathLike | None = None,
                   flags: tuple[str, ...] | None = None, *, with_jacobian: bool = False,
                   derivatives=None, quiet: bool = False) -> Callable[[], ca.Function]:
    """:func:`compile_function` in two halves: start the compiler (or find the library)
    now, and return the call that waits for it and gives the compiled Function — so that
    several graphs compile at once, on as many cores as there are."""
    kinds = _derivative_list(derivatives, with_jacobian)
    name = fn.name()
    key = "\0".join(["function", ca.__version__, name, ",".join(kinds), fn.serialize()])

    def write_source(folder: Path) -> tuple[list, int]:
        # one C file per part, so that a graph and its derivative compile side by side
        parts = [fn] + [{"jacobian": fn.jacobian, "forward": lambda: fn.forward(1),
                         "reverse": lambda: fn.reverse(1)}[kind]() for kind in kinds]
        files = []
        for k, part in enumerate(parts):
            cg = ca.CodeGenerator(f"{name}_{k}.c", {"with_header": False})
            cg.add(part)
            cg.generate(str(folder) + os.sep)
            files.append(folder / f"{name}_{k}.c")
        return files, sum(part.n_instructions() for part in parts)

    found = start_library(name, key, write_source, flags=flags, directory=directory, quiet=quiet)

    def finish() -> ca.Function:
        return _load(name, found.result() if isinstance(found, Pending) else found)
    finish.cancel = found.cancel if isinstance(found, Pending) else (lambda: None)
    return finish


def library_of(fn: ca.Function) -> Path | None:
    """The shared library a Function of :func:`compile_function` was loaded from (None for
    any other Function)."""
    return next((lib for lib, loaded in _LOADED.items() if loaded is fn), None)


def load_library(name: str, lib: str | os.PathLike) -> ca.Function:
    """The Function ``name`` of a compiled library (loaded once per process)."""
    return _load(name, Path(lib))


def index_lookup(key: str, directory: str | os.PathLike | None = None) -> ca.Function | None:
    """The compiled Function that :func:`index_store` filed under ``key``, or None.

    The index lets a caller that can name a graph's content more cheaply than by building
    it (e.g. a robot by its description and the code that builds its equations) find the
    library without building the graph: ``key`` must determine the graph exactly."""
    entry = _index_path(key, directory)
    try:
        name, lib = entry.read_text().split("\n")[:2]
    except (OSError, ValueError):
        return None
    lib = Path(lib)
    return _load(name, lib) if lib.exists() else None


def index_store(key: str, fn: ca.Function, directory: str | os.PathLike | None = None) -> None:
    """File the compiled ``fn`` under ``key`` (see :func:`index_lookup`; atomic)."""
    lib = library_of(fn)
    if lib is None:
        return
    entry = _index_path(key, directory)
    entry.parent.mkdir(parents=True, exist_ok=True)
    tmp = entry.with_name(f".{entry.name}.{os.getpid()}")
    tmp.write_text(f"{fn.name()}\n{lib}\n")
    os.replace(tmp, entry)


def _index_path(key: str, directory) -> Path:
    directory = Path(directory) if directory else cache_dir()
    return directory / "index" / (hashlib.sha256(key.encode()).hexdigest()[:32] + ".txt")


def compiled_nlpsol(name: str, plugin: str, nlp: Mapping, options: Mapping | None = None, *,
                    directory: str | os.PathLike | None = None, flags: tuple[str, ...] | None = None,
                    quiet: bool = False) -> ca.Function:
    """``casadi.nlpsol(name, plugin, nlp, options)`` with its problem functions (objective,
    constraints, their derivatives and the Lagrangian's Hessian, as the solver asks for
    them) compiled and cached on disk like :func:`compile_function`.

    ``nlp`` is the usual ``{"x", "p", "f", "g"}`` dict (SX or MX, no calls to Functions
    without C code — an integrator inside the NLP cannot be compiled). The key covers the
    problem's graph, the plugin and the options, so a second process with the same problem
    loads the library and builds the solver in milliseconds.
    """
    options = dict(options or {})
    sym = type(nlp["x"])
    p = nlp.get("p", sym(0, 1))
    problem = ca.Function("nlp", [nlp["x"], p], [nlp["f"], nlp.get("g", sym(0, 1))])
    # options that only steer the solver's run (IPOPT's tolerances, iteration limits, output)
    # leave the code as it is: they are applied when the library is loaded, not keyed
    shaping = {k: v for k, v in options.items() if not _run_time_option(k)}
    key = "\0".join(["nlpsol", ca.__version__, name, plugin, json.dumps(shaping, sort_keys=True, default=repr),
                     problem.serialize()])

    def write_source(folder: Path) -> tuple[Path, int]:
        solver = ca.nlpsol(name, plugin, nlp, options)
        cg = ca.CodeGenerator(f"{name}.c", {"with_header": False})
        parts = [solver.oracle()] + [solver.get_function(dep) for dep in solver.get_function()]
        for part in parts:                  # what generate_dependencies writes, without its chdir
            cg.add(part)
        cg.generate(str(folder) + os.sep)
        # MX graphs count their nodes, not the scalar operations their C holds: the lines of
        # the generated source (one per operation) measure what the compiler gets
        source = folder / f"{name}.c"
        with open(source, "rb") as fh:
            return source, sum(1 for _ in fh)

    lib = cached_library(name, key, write_source, flags=flags, directory=directory, quiet=quiet)
    # options that shape the symbolic construction mean nothing to a solver built from code
    loaded = {k: v for k, v in options.items() if k not in _CONSTRUCTION_OPTIONS}
    return ca.nlpsol(name, plugin, str(lib), loaded)


def _run_time_option(key: str) -> bool:
    """Whether an nlpsol option leaves the generated code unchanged (IPOPT's own options but
    the Hessian's kind, which decides whether the Lagrangian's Hessian is generated, and
    CasADi's printing and timing)."""
    if key.startswith("ipopt."):
        return key != "ipopt.hessian_approximation"
    return key in {"print_time", "verbose_init", "record_time", "error_on_fail", "verbose"}


#: nlpsol options that act on the symbolic problem only (rejected when loading a library)
_CONSTRUCTION_OPTIONS = {"expand", "jit", "compiler", "jit_options", "jit_name", "jit_temp_suffix"}


__all__ = ["BASE_FLAGS", "CACHE_ENV", "DERIVATIVES", "O1_LIMIT", "STATS", "Pending", "c_compiler", "cache_dir",
           "index_lookup", "index_store", "library_of", "load_library", "cached_library", "compile_function",
           "compiled_nlpsol", "find_c_compiler", "optimisation_flags", "start_function", "start_library"]
