"""Compiled CasADi Functions with an on-disk cache shared by processes and runs.

:func:`cached_library` builds any shared library once per machine into the
cache (the simulator's compiled integrator, :mod:`cargo_opt.hybrid.compiled`,
uses it directly); :func:`compile_function` turns a CasADi Function into an equivalent one
evaluated by machine code: CasADi generates C for it, the system C compiler
(``gcc``, as CasADi's "shell" JIT would use) builds a shared library, and
``casadi.external`` loads it. The library is kept in a cache directory,
keyed by a hash of the Function's serialized form, the CasADi version, the
compiler and its flags, so that a Function built identically in another
process (a sweep worker, the next run) is loaded in milliseconds instead of
compiled again.

* **Where.** ``$CARGO_OPT_JIT_CACHE`` if set, else
  ``$XDG_CACHE_HOME/cargo_opt/jit``, else ``~/.cache/cargo_opt/jit``.
* **Entries.** ``<key>.so`` and ``<key>.sha256`` (the library's checksum,
  checked before every load, so that a truncated or corrupted library is
  recompiled instead of being handed to the dynamic loader). The library
  carries its own key as a trailer after the ELF data (:func:`_identity`),
  checked with the checksum: an entry copied over another (its checksum
  rewritten to match) is an entry of another key, rebuilt rather than
  loaded. Compilation
  happens in a private temporary directory inside the cache; the library is
  then renamed into place (atomic on one file system) and its checksum
  written the same way, so that concurrent processes never see a partial
  file. A per-key lock file (``fcntl.flock``) makes a second process wait for
  the first one's compilation and reuse it rather than compile in parallel.
* **Bad entries.** An entry whose library does not load as its caller needs
  it (a missing symbol, a structure layout of another version: a valid
  library whose checksum matches, but not the one of its key) is rebuilt,
  once, under the lock, and loaded through a fresh name (the dynamic loader
  would hand back the bad library it loaded under the old one).
* **Failure.** No compiler, a compiler error or a library that does not load:
  :func:`compile_function` logs one warning per process and returns the
  Function unchanged (CasADi's SX virtual machine evaluates it), so callers
  never depend on a compiler being present.
* **Off switch.** ``CARGO_OPT_JIT=0`` (or ``off``/``false``/``no``) disables
  compilation everywhere (see :func:`enabled`).

Floating-point results of :func:`compile_function` are identical to the
virtual machine's for its flags (no ``-ffast-math``, no ``-march``: no
contraction into fused multiply-adds), and its cache entries stay valid
across machines of one architecture; the compiled integrators' libraries
use :data:`NATIVE_FLAGS` and are keyed by the host's CPU as well.
"""

from __future__ import annotations

import contextlib
import hashlib
import logging
import os
import platform
import shutil
import subprocess
import tempfile
import time
from pathlib import Path
from typing import TypeVar
from collections.abc import Callable

import casadi as ca

from cargo_opt.hybrid.casadi_errors import last_line

log = logging.getLogger(__name__)

#: Compiler flags for Functions evaluated tens of thousands of times per run
#: (right-hand sides inside CVODES, guard values on every grid point): optimised
#: code (docs/architecture.md has the measurements behind the flags).
FLAGS: tuple[str, ...] = ("-O2",)
#: Flags for Functions evaluated a few hundred times per run (guard rates,
#: outcome maps): code that compiles fast and still runs faster than the
#: virtual machine.
LIGHT_FLAGS: tuple[str, ...] = ("-O0",)
#: Flags of the compiled integrators' libraries (the simulator's and the node flows',
#: :mod:`cargo_opt.hybrid.compiled`), whose inner loops (stages, dense output, the
#: variational equations' matrix products) vectorise with the host's instructions.
#: Their results differ from -O2's in the last bits (fused multiply-adds); the host's
#: CPU is part of their cache key (:func:`host`).
NATIVE_FLAGS: tuple[str, ...] = ("-O3", "-march=native")
#: Bumped whenever the generated code or the entry layout changes.
FORMAT = "cargo_opt-jit-1"
#: The file in the cache directory that keeps what the compiler printed on success (warnings of generated code).
COMPILER_LOG = "compiler.log"

#: What this process did, for tests and benchmarks: counts and compile seconds.
stats = {"compiled": 0, "loaded": 0, "failed": 0, "compile_time": 0.0}
_warned = False
_loaded: dict[str, ca.Function] = {}  # key -> external, loaded once per process
_built_here: set[Path] = set()  # cache entries this process built (loaded through fresh names)
T = TypeVar("T")


def host() -> str:
    """The architecture and the CPU's instruction-set flags (Linux), for cache keys of ``-march=native`` code."""
    flags = ""
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith(("flags", "Features")):
                flags = line.split(":", 1)[1].strip()
                break
    return platform.machine() + " " + hashlib.sha256(flags.encode()).hexdigest()[:16]


def enabled() -> bool:
    """False when the environment variable CARGO_OPT_JIT is 0/off/false/no."""
    return os.environ.get("CARGO_OPT_JIT", "1").strip().lower() not in ("0", "off", "false", "no")


def cache_dir() -> Path:
    """The cache directory (created on first use), see the module docstring."""
    explicit = os.environ.get("CARGO_OPT_JIT_CACHE")
    if explicit:
        return Path(explicit).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "cargo_opt" / "jit"


def compiler() -> str:
    """The C compiler command (``gcc``)."""
    return "gcc"


def cache_key(function: ca.Function, flags: tuple[str, ...] = FLAGS) -> str:
    """Hex digest identifying the compiled form of ``function`` with these flags."""
    digest = hashlib.sha256()
    for part in (FORMAT, ca.__version__, platform.machine(), compiler(), " ".join(flags), function.name()):
        digest.update(part.encode())
        digest.update(b"\0")
    digest.update(function.serialize().encode())
    return digest.hexdigest()[:40]


def compile_function(function: ca.Function, flags: tuple[str, ...] = FLAGS,
                     options: dict | None = None) -> ca.Function:
    """``function`` evaluated by compiled code, from the cache or compiled now; itself on failure.

    ``options`` go to ``casadi.external`` (e.g. ``{"enable_fd": True}`` so
    that CasADi can differentiate the external by finite differences, as
    CVODES' initialisation needs).
    """
    key = cache_key(function, flags)
    memo = key + repr(sorted((options or {}).items()))
    if memo in _loaded:
        return _loaded[memo]

    def build(work: Path) -> Path:
        source = work / f"{function.name()}.c"
        generator = ca.CodeGenerator(source.name, {"with_header": False})
        generator.add(function)
        generator.generate(str(work) + os.sep)
        return compile_sources([source], work / "lib.so", flags)

    try:
        compiled = cached_library(key, build, lambda path: ca.external(function.name(), str(path), options or {}))
    except Exception as err:  # noqa: BLE001 - any failure falls back to the virtual machine
        fallback(f"JIT compilation of CasADi function {function.name()!r}", "CasADi's virtual machine", err)
        return function
    _loaded[memo] = compiled
    return compiled


def cached_library(key: str, build: Callable[[Path], Path], load: Callable[[Path], T]) -> T:
    """``load(path)`` of the verified cache entry ``<key>.so``, built first if it is missing or corrupted.

    ``build(work)`` writes its sources into the private directory ``work``
    and returns the shared library it compiled there (see
    :func:`compile_sources`); the library is then moved into place with its
    checksum. ``load`` returns the loaded object or raises. The per-key lock
    makes a second process wait for the first one's build and load it.
    Raises when the build fails or the built library does not load.
    """
    directory = cache_dir()
    directory.mkdir(parents=True, exist_ok=True)
    library = directory / f"{key}.so"
    loaded = _load(library, load)
    if loaded is not None:
        stats["loaded"] += 1
        return loaded
    with _locked(directory / f"{key}.lock"):
        loaded = _load(library, load)  # built meanwhile by another process?
        if loaded is None:
            _build(library, build)
            _built_here.add(library)
            loaded = _load(library, load)
            if loaded is None:
                raise RuntimeError(f"{library} does not load after compilation")
    return loaded


def compile_sources(sources: list[Path | tuple[Path, tuple[str, ...]]], output: Path, flags: tuple[str, ...]) -> Path:
    """Compile C ``sources`` into the shared library ``output`` with the system compiler; returns ``output``.

    Each source is a path or (path, flags of that source alone: warnings,
    defines). Each is compiled to an object file, then linked; what the
    compiler prints on success (warnings) is appended to :data:`COMPILER_LOG`
    in the cache directory, not printed.
    """
    if shutil.which(compiler()) is None:
        raise RuntimeError(f"no C compiler {compiler()!r} on PATH")
    objects = []
    for source in sources:
        path, extra = (source, ()) if isinstance(source, Path) else source
        objects.append(output.with_name(path.stem + ".o"))
        _compile([*flags, *extra, "-fPIC", "-c", "-o", str(objects[-1]), str(path)], path.name)
    _compile([*flags, "-fPIC", "-shared", "-o", str(output), *map(str, objects), "-lm"], output.name)
    return output


def _compile(arguments: list[str], what: str) -> None:
    """Run the compiler with ``arguments``; raise on failure, log what it printed otherwise."""
    result = subprocess.run([compiler(), *arguments], capture_output=True, text=True)
    if result.returncode != 0:
        raise RuntimeError(f"{compiler()} failed: {result.stderr.strip()[-500:]}")
    if result.stderr.strip():  # warnings of generated code: kept in the cache's log, off the user's stderr
        note = f"{time.strftime('%Y-%m-%d %H:%M:%S')} {compiler()} {' '.join(arguments)}\n{result.stderr.strip()}\n"
        try:
            with open(cache_dir() / COMPILER_LOG, "a", encoding="utf-8") as stream:
                stream.write(note)
        except OSError:
            pass
        log.debug("%s printed for %s (kept in %s):\n%s", compiler(), what, cache_dir() / COMPILER_LOG,
                  result.stderr.strip())


def fallback(what: str, instead: str, err: Exception) -> None:
    """Count a failed compilation and warn once per process that ``what`` failed and ``instead`` is used."""
    stats["failed"] += 1
    _warn(f"{what} failed, using {instead} instead ({type(err).__name__}: {last_line(err)})")


def _warn(message: str):
    global _warned
    if not _warned:
        _warned = True
        log.warning(message)
    else:
        log.debug(message)


def _checksum(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _identity(key: str) -> bytes:
    """The trailer appended to the library of cache entry ``key``: the entry's own name inside its bytes."""
    return f"\0{FORMAT}-key:{key}\n".encode()


def _load(library: Path, load: Callable[[Path], T]) -> T | None:
    """The loaded library from a verified cache entry, or None if absent, corrupted, of another key or unloadable.

    Integrity (the checksum) and identity: the library must end with its own key (:func:`_identity`), so
    that an entry copied over another, with its checksum rewritten to match, is rebuilt rather than loaded.
    """
    checksum = library.with_suffix(".sha256")
    try:
        expected = checksum.read_text().strip()
        data = library.read_bytes()
    except OSError:
        return None
    if hashlib.sha256(data).hexdigest() != expected or not data.endswith(_identity(library.stem)):
        return None
    return (_load_built_here if library in _built_here else _attempt)(library, load)


def _attempt(path: Path, load: Callable[[Path], T]) -> T | None:
    """``load(path)``, or None when it raises in any way: a missing symbol or a structure layout of another
    version (a valid library with a matching checksum, but not the one of its key) means the entry is rebuilt."""
    try:
        return load(path)
    except Exception as err:  # noqa: BLE001 - see the docstring
        log.debug("%s does not load (%s: %s)", path, type(err).__name__, err)
        return None


def _load_built_here(library: Path, load: Callable[[Path], T]) -> T | None:
    """:func:`_attempt` on an entry this process built, through a name of its own.

    The dynamic loader hands out the library it already loaded under a path
    when asked for that path again, even after the file was replaced: a bad
    entry this process loaded before rebuilding it would come back. A hard
    link with a new name opens the new file (and later ones the same, which
    the loader knows by its inode); it is removed once loaded.
    """
    fresh = library.with_name(f"{library.stem}.{os.getpid()}.{time.monotonic_ns()}.so")
    try:
        os.link(library, fresh)
    except OSError:
        return _load(library, load)
    try:
        return _attempt(fresh, load)
    finally:
        fresh.unlink()


def _build(library: Path, build: Callable[[Path], Path]):
    """Build in a private directory, then move library and checksum into place."""
    started = time.perf_counter()
    work = Path(tempfile.mkdtemp(prefix="build-", dir=library.parent))
    try:
        built = build(work)
        with open(built, "ab") as stream:  # the dynamic loader maps segments, not the file's trailing bytes
            stream.write(_identity(library.stem))
        digest = _checksum(built)
        os.replace(built, library)
        note = work / "sha256"
        note.write_text(digest + "\n")
        os.replace(note, library.with_suffix(".sha256"))
    finally:
        shutil.rmtree(work, ignore_errors=True)
    stats["compiled"] += 1
    stats["compile_time"] += time.perf_counter() - started
    log.debug("compiled %s in %.2f s", library, time.perf_counter() - started)


@contextlib.contextmanager
def _locked(path: Path):
    """An exclusive advisory lock on ``path`` (a no-op where fcntl is unavailable)."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield
        return
    with open(path, "a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)
