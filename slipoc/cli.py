"""The ``slipoc`` command: argument parsing and exit codes only.

::

    slipoc --version
    slipoc solve FILE [--out DIR] [--no-plot] [--small] [--quiet] [--force]
                      [--scheduler ADDRESS]
    slipoc simulate FILE ...        (the same command, kept as an alias)
    slipoc codegen ...              (slipoc.export.command)

``solve`` runs any problem file through :func:`slipoc.solve.run_problem` into one output
transaction (:mod:`slipoc.transaction`), as :func:`_cmd_solve` says. Exit codes (the
parser's epilog, docs/problem-files.md): 0 completed; 1 the gait failed or the study's
status is not ``"ok"`` (results written); 2 a slipoc error, one line on stderr and the
folder left as it was; 130 Ctrl-C (a study's checkpoints are kept for the resume).
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from ._version import __version__
from .errors import SlipocError
from .export.command import add_subparser as add_codegen
from .export.command import run as codegen
from .output import problem_owner
from .problem import Problem, load
from .solve import run_problem
from .transaction import OutputTransaction

__all__ = ["main"]


def _out_folder(args: argparse.Namespace, problem: Problem) -> str:
    """--out, else [output] dir, else out/<FILE stem> (an empty --out is refused later)."""
    if args.out is not None:
        return args.out
    if problem.output.dir is not None:
        return problem.output.dir
    return str(Path("out") / Path(args.file).stem)


def _scheduler_address(text: str) -> str:
    """``--scheduler``'s argument, refused as a usage error (exit code 2) if malformed."""
    from .sim.sweep_dask import SCHEDULER_ADDRESS, SCHEDULER_FORM

    if not SCHEDULER_ADDRESS.fullmatch(text):
        raise argparse.ArgumentTypeError(f"not {SCHEDULER_FORM}: {text!r}")
    return text


def _error(err: BaseException) -> int:
    """The error as one line on stderr; the exit code 2."""
    text = re.sub(r"\s*\n\s*", " ", str(err)).strip() or type(err).__name__
    print(f"slipoc: error: {text}", file=sys.stderr)
    return 2


def _interrupted(tx: OutputTransaction | None) -> int:
    """The one line printed on Ctrl-C; the exit code 130 (128 + SIGINT)."""
    if tx is not None and tx.has_checkpoints:
        text = (
            f"interrupted; the finished part is kept in {tx.folder}: run the same "
            f"command again to resume"
        )
    else:
        text = "interrupted; nothing was written" + (f" to {tx.folder}" if tx else "")
    # On a terminal the line starts after the echoed ^C, not beside it.
    lead = "\n" if getattr(sys.stderr, "isatty", lambda: False)() else ""
    print(f"{lead}slipoc: {text}", file=sys.stderr)
    return 130


def _cmd_solve(args: argparse.Namespace) -> int:
    """``slipoc solve FILE`` (and its alias ``simulate``): load FILE, open its output
    transaction, run it (:func:`slipoc.solve.run_problem`), commit.

    The output folder is refused or found unwritable before the run starts; any slipoc
    error (exit code 2) or Ctrl-C (130) aborts the transaction, so the folder is left as
    it was (checkpoints of an interrupted study stay for the resume).
    """
    tx = None
    try:
        problem = load(args.file)
        if args.scheduler is not None:
            problem = problem.with_option("scheduler", args.scheduler, "--scheduler")
        tx = OutputTransaction(_out_folder(args, problem), problem_owner(problem), force=args.force)
        tx.open()
        run = {"small": args.small, "progress": not args.quiet, "plot": not args.no_plot}
        written, text, ok = run_problem(problem, tx, **run)
        tx.commit()
    except KeyboardInterrupt:
        return _interrupted(tx)
    except (SlipocError, ValueError) as e:  # ValueError: an input a model or study rejected
        return _error(e)
    finally:
        # Ctrl-C, an error or an unexpected one: the folder is left as it was (after the
        # commit, a no-op)
        if tx is not None:
            tx.abort()
    print(text)
    print(f"wrote {', '.join(written)} to {tx.folder}")
    return 0 if ok else 1


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="slipoc",
        description="SLIP-family models: run problem files, generate C.",
        epilog="Exit codes: 0 completed, 1 the gait failed or the study's status is not ok "
        "(results written), 2 invalid input or an output folder refused or not "
        "writable (nothing written), 130 interrupted (Ctrl-C).",
    )
    p.add_argument("--version", action="version", version=f"slipoc {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", required=True)
    v = sub.add_parser(
        "solve",
        aliases=["simulate"],  # the older name of the same command, kept for existing scripts
        help="run a TOML problem file: a [simulation] or a [study] (controller, OCP, seed "
        "case study); simulate is the same command",
        description="Validate a problem file (a [simulation] or a [study]), "
        "run it and write results.json, CSV tables and figures "
        "(see docs/problem-files.md).",
    )
    v.add_argument("file", metavar="FILE", help="the problem file (TOML)")
    v.add_argument(
        "--out", metavar="DIR", help="output folder (default: [output] dir, else out/<FILE stem>/)"
    )
    v.add_argument("--no-plot", action="store_true", help="write no figures and no animation")
    v.add_argument(
        "--small", action="store_true", help="a study's reduced settings (also SLIPOC_SMALL=1)"
    )
    v.add_argument("--quiet", action="store_true", help="no progress bar")
    v.add_argument(
        "--force",
        action="store_true",
        help="write into the output folder even if it holds another run's results or files "
        "slipoc did not write",
    )
    v.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        type=_scheduler_address,
        help="run a sweeping study's grid on the Dask cluster at ADDRESS (tcp://host:8786); "
        "overrides the file's [sweep] or [study] scheduler",
    )
    v.set_defaults(func=_cmd_solve)
    add_codegen(sub).set_defaults(func=codegen)
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``slipoc`` command; returns the exit code.

    Every :class:`~slipoc.SlipocError` becomes one line on stderr and exit
    code 2, Ctrl-C one line and 130; only an unexpected internal error shows
    a traceback.
    """
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # --version, --help and usage errors: still return a code
        return e.code if isinstance(e.code, int) else (0 if e.code is None else 2)
    try:
        return args.func(args)
    except SlipocError as e:  # a user error that a command did not report itself
        return _error(e)
    except KeyboardInterrupt:
        return _interrupted(None)
