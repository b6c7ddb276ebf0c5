"""Compile a casadi Function to a shared library, cached by content, and load it.

The interpreted SX virtual machine costs a few microseconds per evaluation of
an integrator step; the same Function compiled with ``-O3`` costs a few tenths.
Compilation happens once per machine and content: the cache key hashes
``Function.serialize()``, the compiler flags and the casadi version (never a
file name alone, STYLE.md), so a changed model never loads a stale library.

No compiler, or a failed compile: a warning and the interpreted Function,
never a crash. ``SLIPOC_NO_COMPILE=1`` disables compilation (e.g. to compare);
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

import casadi as ca

DEFAULT_FLAGS = ("-O3", "-fPIC", "-shared")
_warned = False


def cache_dir() -> pathlib.Path:
    d = os.environ.get("SLIPOC_CACHE_DIR")
    return pathlib.Path(d) if d else pathlib.Path.home() / ".cache" / "slipoc"


def compiler() -> str | None:
    """The C compiler slipoc would use ($CC, else cc, gcc or clang), or None."""
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


def compilation_enabled() -> bool:
    return os.environ.get("SLIPOC_NO_COMPILE", "") not in ("1", "true", "yes") and \
        compiler() is not None


def cache_key(f: ca.Function, flags=DEFAULT_FLAGS) -> str:
    h = hashlib.sha256()
    h.update(f.serialize().encode())
    h.update(" ".join(flags).encode())
    h.update(ca.__version__.encode())
    return h.hexdigest()


def compile_function(f: ca.Function, flags=DEFAULT_FLAGS) -> ca.Function:
    """``f`` compiled and loaded back (``casadi.external``), or ``f`` itself on failure."""
    global _warned
    cc = compiler()
    if os.environ.get("SLIPOC_NO_COMPILE", "") in ("1", "true", "yes"):
        return f
    if cc is None:
        if not _warned:
            warnings.warn("no C compiler found (set CC): slipoc uses interpreted casadi "
                          "Functions, several times slower", RuntimeWarning, stacklevel=2)
            _warned = True
        return f
    name = f.name()
    target = cache_dir() / f"{name}_{cache_key(f, flags)[:24]}.so"
    if not target.exists():
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryDirectory(prefix="slipoc_cg_") as tmp:
                src = f"{name}.c"
                cg = ca.CodeGenerator(src, {"with_header": False})
                cg.add(f)
                cg.generate(tmp + os.sep)
                lib = pathlib.Path(tmp) / f"{name}.so"
                subprocess.run([cc, *flags, "-o", str(lib), str(pathlib.Path(tmp) / src)],
                               check=True, capture_output=True, text=True)
                # Atomic: concurrent workers may compile the same Function.
                part = target.with_suffix(f".{os.getpid()}.part")
                shutil.copyfile(lib, part)
                os.replace(part, target)
        except (OSError, subprocess.CalledProcessError) as e:
            detail = getattr(e, "stderr", "") or str(e)
            warnings.warn(f"compiling {name} failed, using the interpreted Function: "
                          f"{detail.strip()[:500]}", RuntimeWarning, stacklevel=2)
            return f
    return ca.external(name, str(target))
