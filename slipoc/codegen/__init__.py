"""Fast evaluation, compilation, caching and export of casadi Functions.

* :func:`compile_function` / :func:`compiled_map`: C for any Function,
  compiled ``-O3``, cached by content, loaded back as a ``casadi.Function``
  (the interpreted one, with a warning, when there is no compiler);
* :class:`FastCall`: single calls through ``Function.buffer()``;
* :mod:`slipoc.codegen.catalog`: the named Functions slipoc exports;
* :mod:`slipoc.codegen.library`: a self-contained C library of them, with a
  documented allocation-free wrapper, Makefile, CMakeLists.txt and example
  (``slipoc codegen``, :mod:`slipoc.codegen.command`; docs/codegen.md).

This package imports casadi and numpy only; ``catalog`` (and ``library``,
``command``, which use it) reach up into the models and maps and are
imported on demand.
"""

from .compile import (DEFAULT_FLAGS, THREAD_FLAGS, cache_dir, cache_key, compilation_enabled,
                      compile_function, compiled_map, compiler, generate_source)
from .fastcall import FastCall

__all__ = ["FastCall", "compile_function", "compiled_map", "compiler", "compilation_enabled",
           "cache_key", "cache_dir", "generate_source", "DEFAULT_FLAGS", "THREAD_FLAGS"]
