"""Building the generated C example programs in the tests: make or CMake, in a scratch folder."""

from __future__ import annotations

import os
import pathlib
import subprocess
from collections.abc import Callable

from slipoc.codegen import compiler
from slipoc.export import library


def built_with(
    tool: str, tmp_path: pathlib.Path, write: Callable[[pathlib.Path], object], target: str
) -> pathlib.Path:
    """The program ``target`` of the folder ``write(folder)`` fills, built with ``tool``
    (``"make"`` or ``"cmake"``) under ``tmp_path``; returns the program's path."""
    out = tmp_path / "gen"
    write(out)
    if tool == "make":
        library.build(out, target)
        return out / target
    env = {"CC": compiler() or "cc", "PATH": os.environ["PATH"]}
    build = tmp_path / "build"
    for cmd in (
        ["cmake", "-S", str(out), "-B", str(build)],
        ["cmake", "--build", str(build), "--target", target],
    ):
        subprocess.run(cmd, check=True, capture_output=True, env=env)
    return build / target
