"""Fast evaluation, compilation and caching of casadi Functions.

Imports casadi and numpy only.
"""

from .compile import compilation_enabled, compile_function, compiler
from .fastcall import FastCall

__all__ = ["FastCall", "compile_function", "compiler", "compilation_enabled"]
