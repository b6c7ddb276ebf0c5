"""Fast evaluation and (later) C generation of casadi Functions.

Imports casadi and numpy only.
"""

from .fastcall import FastCall

__all__ = ["FastCall"]
