"""Regenerate the results.json baseline of every problem file (tests/test_results_regression.py).

    python tests/data/make_results_baseline.py                   # every problems/*.toml at HEAD
    python tests/data/make_results_baseline.py --commit 7c454ff  # ... at another commit
    python tests/data/make_results_baseline.py running_deadbeat  # only these stems

Exports ``slipoc/``, ``problems/`` and ``pyproject.toml`` of the commit (default
HEAD) into a scratch folder with ``git archive``, so that uncommitted edits of the
working tree play no part (``--worktree`` runs the working tree instead, and refuses
uncommitted changes to those paths unless ``--allow-dirty``). Runs each
``problems/<stem>.toml`` of it the way a user does, through the command line, from
the tree's root (``slipoc solve FILE --small --out DIR --no-plot --quiet`` for a
``[study]`` file, ``slipoc simulate FILE --out DIR --no-plot`` for a ``[simulation]``
file, as ``python -m slipoc`` so that it is this interpreter and that tree's
slipoc), and copies into ``tests/data/results_baseline/<stem>/`` its
``results.json`` and every CSV table smaller than 200 kB (larger ones, the dense
trajectories, are listed in the manifest as skipped).
``tests/data/results_baseline/baseline.json`` records the commit, the versions of
Python, casadi and numpy, and per problem the commit, the command, the wall time of
the run and the files kept.

README -- when regenerating is legitimate: only to record a change of results that
is intended and reviewed on its own (a deliberate fix of the physics or numerics, a
changed or new problem file, a deliberate change of the results.json format), in a
commit that says so, from that commit (the default: the committed HEAD, never
uncommitted edits). Never regenerate to make
the regression test pass after a refactoring: a refactoring (issue 10's redesign of
options, parameters and front end first of all) must reproduce the baseline of the
commit it starts from, recorded in baseline.json. The test's exclusion list (timings,
solver statistics, versions, paths) is in tests/test_results_regression.py.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import pathlib
import platform
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib

ROOT = pathlib.Path(__file__).resolve().parents[2]
PROBLEMS = ROOT / "problems"
BASELINE = pathlib.Path(__file__).resolve().parent / "results_baseline"
MANIFEST = BASELINE / "baseline.json"
#: CSV tables at least this large are not kept (the dense trajectories).
CSV_MAX_BYTES = 200_000
#: What a run needs from the repository (exported from the commit by default).
EXPORTED = ("slipoc", "problems", "pyproject.toml")


def problem_files(root: pathlib.Path = ROOT) -> list[pathlib.Path]:
    """Every problem file of the repository at ``root``, sorted by name."""
    return sorted((root / "problems").glob("*.toml"))


def kind(problem: pathlib.Path) -> str:
    """``"simulation"`` for a file with a [simulation] table, else ``"study"``."""
    doc = tomllib.loads(problem.read_text(encoding="utf-8"))
    return "simulation" if "simulation" in doc else "study"


def command(problem: pathlib.Path, out: pathlib.Path, root: pathlib.Path = ROOT) -> list[str]:
    """The command line that runs ``problem`` into ``out`` (run it with cwd=root)."""
    rel = problem.resolve().relative_to(root.resolve()).as_posix()
    if kind(problem) == "simulation":
        args = ["simulate", rel, "--out", str(out), "--no-plot"]
    else:
        args = ["solve", rel, "--small", "--out", str(out), "--no-plot", "--quiet"]
    return [sys.executable, "-m", "slipoc", *args]


def environment(root: pathlib.Path = ROOT) -> dict[str, str]:
    """The environment of a run: slipoc imported from ``root``, no SLIPOC_SMALL."""
    env = dict(os.environ)
    env.pop("SLIPOC_SMALL", None)  # --small is given explicitly for studies
    if root.resolve() != ROOT:  # an exported commit: its slipoc before the installed one
        env["PYTHONPATH"] = os.pathsep.join(
            [str(root)] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]
        )
    return env


def run(
    problem: pathlib.Path, out: pathlib.Path, root: pathlib.Path = ROOT
) -> tuple[subprocess.CompletedProcess, float]:
    """Run ``problem`` (a file under ``root``) into ``out``; the process and its wall time [s]."""
    t0 = time.perf_counter()
    proc = subprocess.run(
        command(problem, out, root),
        cwd=root,
        env=environment(root),
        capture_output=True,
        text=True,
        check=False,
    )
    return proc, time.perf_counter() - t0


def _git(*args: str) -> str:
    return subprocess.run(
        ["git", *args], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout.strip()


def export(commit: str, dest: pathlib.Path) -> pathlib.Path:
    """Write ``EXPORTED`` of ``commit`` into ``dest``; check that a run imports it there."""
    archive = subprocess.run(
        ["git", "archive", "--format=tar", commit, *EXPORTED],
        cwd=ROOT,
        capture_output=True,
        check=True,
    ).stdout
    dest.mkdir(parents=True, exist_ok=True)
    subprocess.run(["tar", "-x", "-C", str(dest)], input=archive, check=True)
    where = subprocess.run(
        [sys.executable, "-c", "import slipoc; print(slipoc.__file__)"],
        cwd=dest,
        env=environment(dest),
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    if not pathlib.Path(where).resolve().is_relative_to(dest.resolve()):
        raise RuntimeError(f"the exported slipoc is not the one imported ({where})")
    return dest


def _versions(root: pathlib.Path) -> dict[str, str]:
    code = (
        "import json, platform, casadi, numpy, slipoc; print(json.dumps({"
        "'python': platform.python_version(), 'casadi': casadi.__version__, "
        "'numpy': numpy.__version__, 'slipoc': getattr(slipoc, '__version__', '?')}))"
    )
    return json.loads(
        subprocess.run(
            [sys.executable, "-c", code],
            cwd=root,
            env=environment(root),
            capture_output=True,
            text=True,
            check=True,
        ).stdout
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("stems", nargs="*", help="problem stems to regenerate (default: all)")
    ap.add_argument(
        "--commit",
        default="HEAD",
        help="the commit whose slipoc/ and problems/ are run, exported into a "
        "scratch folder so that the working tree plays no part "
        "(default: HEAD)",
    )
    ap.add_argument(
        "--worktree",
        action="store_true",
        help="run the working tree instead (refused if slipoc/ or problems/ "
        "have uncommitted changes, unless --allow-dirty)",
    )
    ap.add_argument("--allow-dirty", action="store_true", help="see --worktree")
    a = ap.parse_args(argv)

    with tempfile.TemporaryDirectory(prefix="slipoc-baseline-") as scratch:
        scratch = pathlib.Path(scratch)
        if a.worktree:
            dirty = _git("status", "--porcelain", "--", *EXPORTED)
            if dirty and not a.allow_dirty:
                print(
                    "uncommitted changes (a baseline records a commit):\n"
                    + dirty
                    + "\nuse --allow-dirty to run them anyway",
                    file=sys.stderr,
                )
                return 2
            commit, root = _git("rev-parse", "HEAD"), ROOT
        else:
            dirty = ""
            commit = _git("rev-parse", "--verify", f"{a.commit}^{{commit}}")
            root = export(commit, scratch / "tree")
        return _generate(a.stems, root, commit, bool(dirty), scratch)


def _generate(
    stems: list[str], root: pathlib.Path, commit: str, dirty: bool, scratch: pathlib.Path
) -> int:
    files = {p.stem: p for p in problem_files(root)}
    unknown = [s for s in stems if s not in files]
    if unknown:
        print(f"no such problem file at {commit[:10]}: {', '.join(unknown)}", file=sys.stderr)
        return 2
    manifest = json.loads(MANIFEST.read_text()) if MANIFEST.exists() else {}
    problems = manifest.get("problems", {})
    for stale in set(problems) - set(files):
        del problems[stale]
    BASELINE.mkdir(parents=True, exist_ok=True)
    failed = []
    for stem in stems or list(files):
        out = scratch / "runs" / stem
        proc, wall = run(files[stem], out, root)
        print(f"{stem:28s} exit {proc.returncode}  {wall:6.1f} s", flush=True)
        if proc.returncode != 0 or not (out / "results.json").is_file():
            print(proc.stdout[-2000:] + proc.stderr[-4000:], file=sys.stderr)
            failed.append(stem)
            continue
        dest = BASELINE / stem
        if dest.exists():
            shutil.rmtree(dest)
        dest.mkdir()
        shutil.copy2(out / "results.json", dest / "results.json")
        kept, skipped = [], []
        for table in sorted(out.glob("*.csv")):
            if table.stat().st_size < CSV_MAX_BYTES:
                shutil.copy2(table, dest / table.name)
                kept.append(table.name)
            else:
                skipped.append(table.name)
        shown = ["slipoc"] + [
            "<out>" if c == str(out) else c for c in command(files[stem], out, root)[3:]
        ]
        problems[stem] = {
            "kind": kind(files[stem]),
            "commit": commit,
            "uncommitted_changes": dirty,
            "command": " ".join(shown),
            "exit_code": proc.returncode,
            "wall_s": round(wall, 2),
            "csv": kept,
            "csv_skipped_large": skipped,
        }
    commits = {p["commit"] for p in problems.values()}
    manifest = {
        "about": "results.json (and the CSV tables < csv_max_bytes) of every "
        "problems/*.toml, written by tests/data/make_results_baseline.py (read its "
        "docstring before regenerating) and compared by "
        "tests/test_results_regression.py; `commit` is the commit run (each "
        "problem records its own), `code_commit` the last commit before it that "
        "changed slipoc/, problems/ or pyproject.toml",
        "commit": commits.pop() if len(commits) == 1 else "mixed: see each problem",
        "uncommitted_changes": any(p["uncommitted_changes"] for p in problems.values()),
        "created": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "versions": _versions(root),
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count()},
        "csv_max_bytes": CSV_MAX_BYTES,
        "problems": dict(sorted(problems.items())),
    }
    if not manifest["commit"].startswith("mixed"):
        manifest["code_commit"] = _git(
            "log", "-1", "--format=%H", manifest["commit"], "--", *EXPORTED
        )
    MANIFEST.write_text(json.dumps(manifest, indent=2) + "\n")
    if failed:
        print(f"failed: {', '.join(failed)} (their baseline was left as it was)", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
