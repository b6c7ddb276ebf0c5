"""Compile a casadi Function to a shared library, cached by content, and load it.

The interpreted SX virtual machine costs a few microseconds per evaluation of
an integrator step; the same Function compiled with ``-O3`` costs a few tenths.
Compilation happens once per machine and content: the cache key hashes
``Function.serialize()``, the compiler flags, the casadi version and what the
library holds (with or without the Jacobian), never a file name alone
(STYLE.md), so a changed model never loads a stale library. A second request
in the same process is a dictionary look-up.

No compiler, or a failed compile: a warning and the interpreted Function,
never a crash. ``CC`` names the compiler (when set it is the only one tried);
``SLIPOC_NO_COMPILE=1`` disables compilation (e.g. to compare);
``SLIPOC_CACHE_DIR`` moves the cache (default ``~/.cache/slipoc``).
"""

from __future__ import annotations

import hashlib
import os
import pathlib
import shutil
import subprocess
import tempfile
import warnings
from collections.abc import Sequence

import casadi as ca

DEFAULT_FLAGS = ("-O3", "-fPIC", "-shared")
#: Thread-parallel maps (``Function.map(n, "thread", k)``) generate pthread calls.
THREAD_FLAGS = DEFAULT_FLAGS + ("-pthread",)
#: Marks libraries that also hold ``jac_<name>`` (bump if their content changes).
_LAYOUT = "slipoc-codegen/2"
_loaded: dict[str, ca.Function] = {}


def cache_dir() -> pathlib.Path:
    """Where compiled libraries are kept (``$SLIPOC_CACHE_DIR``, else ``~/.cache/slipoc``)."""
    d = os.environ.get("SLIPOC_CACHE_DIR")
    return pathlib.Path(d) if d else pathlib.Path.home() / ".cache" / "slipoc"


def compiler() -> str | None:
    """The C compiler slipoc would use, as an absolute path, or None.

    ``$CC`` when set (and then only it: an explicit choice that does not exist
    is reported, not silently replaced), else the first of cc, gcc, clang on
    ``PATH``.
    """
    cc = os.environ.get("CC")
    if cc:
        return shutil.which(cc)
    for name in ("cc", "gcc", "clang"):
        if shutil.which(name):
            return shutil.which(name)
    return None


def _disabled() -> bool:
    return os.environ.get("SLIPOC_NO_COMPILE", "") in ("1", "true", "yes")


def compilation_enabled() -> bool:
    """True when :func:`compile_function` would compile (a compiler, not disabled)."""
    return not _disabled() and compiler() is not None


def cache_key(
    f: ca.Function, flags: Sequence[str] = DEFAULT_FLAGS, *, jacobian: bool = False
) -> str:
    """Content key of the library for ``f``: sha256 of its serialization, flags, versions."""
    h = hashlib.sha256()
    h.update(f.serialize().encode())
    h.update(" ".join(flags).encode())
    h.update(ca.CasadiMeta.version().encode())  # = ca.__version__ (not in casadi's stubs)
    if jacobian:  # (keys without it are those of earlier versions: caches stay valid)
        h.update(f"{_LAYOUT} jacobian".encode())
    return h.hexdigest()


def generate_source(
    f: ca.Function,
    directory: str | os.PathLike[str],
    *,
    jacobian: bool = False,
    with_header: bool = False,
    extra: Sequence[ca.Function] = (),
) -> pathlib.Path:
    """Write ``<f.name()>.c`` (and ``.h`` with ``with_header``) into ``directory``.

    ``jacobian=True`` also emits ``jac_<name>``, which ``casadi.external``
    picks up so that the loaded Function's ``jacobian()`` is exact (generated,
    not finite differences). ``extra`` are further Functions for the same file.
    """
    directory = pathlib.Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    name = f.name()
    cg = ca.CodeGenerator(f"{name}.c", {"with_header": with_header})
    cg.add(f)
    if jacobian:
        cg.add(f.jacobian())
    for g in extra:
        cg.add(g)
    cg.generate(str(directory) + os.sep)
    return directory / f"{name}.c"


def _warn(msg: str) -> None:
    # stacklevel 3: the caller of compile_function, where the slow path starts.
    warnings.warn(msg, RuntimeWarning, stacklevel=3)


def build_library(
    f: ca.Function,
    target: pathlib.Path,
    cc: str,
    flags: Sequence[str] = DEFAULT_FLAGS,
    *,
    jacobian: bool = False,
    extra_source: str = "",
    extra: Sequence[ca.Function] = (),
) -> pathlib.Path:
    """Generate ``f``'s C (plus ``extra_source``, appended to the same file: a hand-written
    driver over the generated Function; ``extra``, further Functions generated into the
    same file) and compile it to the shared library ``target``.

    Built in a scratch folder and moved into place with ``os.replace``: concurrent workers
    may build the same library, and a reader never loads half a file. Raises
    ``OSError`` / ``subprocess.CalledProcessError`` when the build fails.
    """
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="slipoc_cg_") as tmp:
        src = generate_source(f, tmp, jacobian=jacobian, extra=extra)
        if extra_source:
            src.write_text(src.read_text() + extra_source)
        lib = pathlib.Path(tmp) / f"{f.name()}.so"
        subprocess.run(
            [cc, *flags, "-o", str(lib), str(src), "-lm"],
            check=True,
            capture_output=True,
            text=True,
        )
        part = target.with_suffix(f".{os.getpid()}.part")
        shutil.copyfile(lib, part)
        os.replace(part, target)
    return target


def compile_function(
    f: ca.Function, flags: Sequence[str] = DEFAULT_FLAGS, *, jacobian: bool = False
) -> ca.Function:
    """``f`` compiled to C and loaded back (``casadi.external``); ``f`` itself on failure.

    Parameters
    ----------
    f : casadi.Function
        Any Function that casadi can generate C for (SX and MX graphs, maps).
    flags : sequence of str
        Compiler flags; part of the cache key. Use :data:`THREAD_FLAGS` for
        thread-parallel maps.
    jacobian : bool
        Also compile ``f.jacobian()`` into the library (exact derivatives of
        the loaded Function).

    Returns
    -------
    casadi.Function
        The compiled Function (same name, inputs and outputs), or ``f`` with a
        ``RuntimeWarning`` when there is no compiler or compilation failed.
        A library already in the cache is loaded even without a compiler.
    """
    if _disabled():
        return f
    flags = tuple(flags)
    key = cache_key(f, flags, jacobian=jacobian)
    hit = _loaded.get(key)
    if hit is not None:
        return hit
    name = f.name()
    target = cache_dir() / f"{name}_{key[:24]}.so"
    if not target.exists():
        cc = compiler()
        if cc is None:
            cc_env = os.environ.get("CC")
            why = (
                f"the compiler CC={cc_env!r} was not found"
                if cc_env
                else "no C compiler found (set CC)"
            )
            _warn(
                f"{why}: slipoc uses the interpreted casadi Function {name!r}, several times slower"
            )
            return f
        try:
            build_library(f, target, cc, flags, jacobian=jacobian)
        except (OSError, subprocess.CalledProcessError, RuntimeError) as e:
            detail = getattr(e, "stderr", "") or str(e)
            _warn(
                f"compiling {name} failed, using the interpreted Function: {detail.strip()[:500]}"
            )
            return f
    out = ca.external(name, str(target))
    _loaded[key] = out
    return out


def compiled_map(
    f: ca.Function, n: int, parallelization: str = "serial", n_threads: int | None = None
) -> ca.Function:
    """``f.map(n, parallelization[, n_threads])`` compiled: batch evaluation in C.

    ``"thread"`` splits the n evaluations over ``n_threads`` pthreads inside
    one call (default: the machine's cores); ``"serial"`` is one loop. Inputs
    are the columns of ``(nnz, n)`` matrices; a single column is broadcast.
    """
    if parallelization == "thread":
        k = n_threads or os.cpu_count() or 1
        return compile_function(f.map(n, "thread", k), THREAD_FLAGS)
    return compile_function(f.map(n, parallelization))
