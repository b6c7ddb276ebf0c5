"""Fuzz the output semantics of the ``slipoc`` command (issue 9, sections 3, 4 and 6).

A hypothesis state machine runs random sequences of operations on one output
folder: simulate or solve small valid problems into it (with and without
``--force`` and figures), a copy and an edited version of a problem, a problem
whose gait fails (exit 1), invalid problem files (exit 2), a problem that is
refused only once its run has started (exit 2 after the folder was opened),
``--out ""``, ``--out`` naming a file; and, between the runs, what a user
does: put their own files and folders into it, edit or delete a file slipoc
wrote, damage or delete the manifest, make the folder read-only.

A model of docs/problem-files.md ("Output folders") predicts every exit code
and the folder afterwards, and each step checks:

* the exit code is the predicted one of 0, 1, 2; stderr never holds a
  traceback, an error is exactly one line ``slipoc: error: ...`` and nothing on
  stdout;
* an error (exit 2) leaves the whole tree byte for byte as it was (names and
  bytes, hidden files included; a folder the run would have created does not
  appear), and ``--out ""`` leaves the working directory as it was;
* a file slipoc did not write is never modified or deleted without
  ``--force`` (with it, only files of the names the run writes are replaced);
* after a run (exit 0 or 1) the manifest is complete, names the run's owner
  and lists exactly the files present besides itself and the files slipoc did
  not write, each with its size and sha256; no staging is left; the files
  written are those the command printed, the same names for every run of a
  problem (stale files of an earlier run are gone).

A few runs go through a subprocess (``python -m slipoc``), where a traceback
would really reach the terminal.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path

import pytest
from fuzz_files_strategies import (
    all_paths,
    budget,
    get_in,
    same_type,
    set_in,
    write_doc,
)
from hypothesis import event, given, note
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, precondition, rule

from slipoc import ProblemFileError
from slipoc import problem as P
from slipoc.cli import main

ROOT = Path(__file__).resolve().parents[1]
MANIFEST = ".slipoc-manifest.json"
PARTIAL = ".slipoc-partial"


def shipped(name: str) -> str:
    return (ROOT / "problems" / name).read_text(encoding="utf-8")


RUNNING = shipped("running_simulation.toml")
WALKING = shipped("walking_simulation.toml")
DEADBEAT = shipped("running_deadbeat.toml")
OCP = shipped("running_ocp_speed_change.toml")


def edited(text: str, old: str, new: str) -> str:
    assert old in text, old
    return text.replace(old, new, 1)


# name: (command, text, exit code). Small valid problems (--small for the studies).
VALID = {
    "running": ("simulate", RUNNING, 0),
    "walking": ("simulate", edited(WALKING, "n_steps = 10", "n_steps = 3"), 0),
    "deadbeat": ("solve", DEADBEAT, 0),
    "ocp": ("solve", OCP, 0),
    # the gait fails (exit 1): the results are still written
    "falls": ("simulate", edited(RUNNING, "neutral_offset = -0.02", "neutral_offset = 0.08"), 1),
}
_SIM = {"results.json", "inputs.csv", "events.csv", "trajectory.csv"}
_SOLVE = {"results.json", "apex.csv", "inputs.csv", "events.csv"}
#: The files each problem's run writes without figures, and the figures it adds
#: (docs/problem-files.md, "Output files" and the studies' table).
OUTPUTS = {
    "running": (_SIM | {"apex.csv"}, {"trajectory.png", "apex.png", "inputs.png"}),
    "walking": (_SIM | {"vlo.csv"}, {"trajectory.png", "vlo.png", "inputs.png"}),
    "falls": (_SIM | {"apex.csv"}, {"trajectory.png", "apex.png", "inputs.png"}),
    "deadbeat": (_SOLVE | {"controller.csv"}, {"trajectory.png", "apex.png", "inputs.png"}),
    "ocp": (_SOLVE | {"replay.csv"}, {"trajectory.png", "apex.png", "inputs.png"}),
}


def outputs(name: str, plot: bool) -> set[str]:
    files, figures = OUTPUTS[name]
    return files | (figures if plot else set())


#: Same content as "running" at another path: the same owner (by sha256).
COPY_OF = {"running_copy": "running"}
#: "running" edited in place: the same owner (by path), other content and results.
RUNNING_EDITED = edited(RUNNING, "n_strides = 5", "n_strides = 3").replace(
    "terrain = [0.0, 0.05, 0.1, 0.05, 0.0]", "terrain = [0.0, 0.05, 0.1]"
)

# name: (command, text or None for a missing file). Every one exits 2 with nothing written.
INVALID = {
    "negative_k": ("simulate", edited(RUNNING, "k = 1000.0", "k = -1.0")),
    "syntax": ("simulate", RUNNING[: RUNNING.index("[simulation]") + 5]),
    "unknown_key": ("solve", edited(DEADBEAT, "[study]\n", "[study]\nstiffnes = 1\n")),
    "nan": ("solve", edited(OCP, "apex_speed = 3.0", "apex_speed = nan")),
    # (a study file given to simulate, or a simulation file to solve, runs: one front end)
    "missing_file": ("simulate", None),
    "not_utf8": ("simulate", RUNNING.replace("# ", "# \udcff ", 1)),
    # valid, but refused once the run has started: no neutral angle over a 2 m step
    "no_neutral_angle": (
        "simulate",
        edited(
            RUNNING, "terrain = [0.0, 0.05, 0.1, 0.05, 0.0]", "terrain = [2.0, 0.0, 0.0, 0.0, 0.0]"
        ),
    ),
}

# once a traceback each (tests/test_fuzz_files.py keeps their minimal reproducers)
INVALID["huge_integer"] = ("simulate", edited(RUNNING, "k = 1000.0", "k = 1" + "0" * 309))
INVALID["deep_array"] = (
    "simulate",
    edited(RUNNING, "apex_height = 1.3", "apex_height = " + "[" * 500 + "]" * 500),
)


def run_cli(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def snapshot(root: Path) -> dict[str, object]:
    """Every file (bytes), folder and link under ``root``, hidden ones included."""
    if not root.exists():
        return {}
    out: dict[str, object] = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for n in dirnames + filenames:
            p = Path(dirpath) / n
            rel = str(p.relative_to(root))
            if p.is_symlink():
                out[rel] = ("link", os.readlink(p))
            elif p.is_dir():
                out[rel] = "<dir>"
            else:
                out[rel] = p.read_bytes()
    return out


def sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


# -- making a folder read-only (root ignores permissions: the immutable flag then) ----------------
def _probe_read_only(mark, unmark) -> bool:
    d = Path(tempfile.mkdtemp(prefix="slipoc-ro-probe-"))
    try:
        if not mark(d):
            return False
        try:
            (d / "x").write_bytes(b"x")
        except OSError:
            return True
        return False
    finally:
        unmark(d)
        shutil.rmtree(d, ignore_errors=True)


def _chmod_ro(d: Path) -> bool:
    d.chmod(0o555)
    return not os.access(d, os.W_OK)


def _chmod_rw(d: Path) -> None:
    with contextlib.suppress(OSError):
        d.chmod(0o755)


def _chattr(flag: str):
    def apply(d: Path) -> bool:
        return subprocess.run(["chattr", flag, str(d)], capture_output=True).returncode == 0

    return apply


if os.geteuid() != 0 and _probe_read_only(_chmod_ro, _chmod_rw):
    READ_ONLY = (_chmod_ro, _chmod_rw)
elif (
    os.geteuid() == 0 and shutil.which("chattr") and _probe_read_only(_chattr("+i"), _chattr("-i"))
):
    READ_ONLY = (_chattr("+i"), _chattr("-i"))  # root ignores permissions
else:  # pragma: no cover - root without chattr: the read-only rule is skipped
    READ_ONLY = None


# -- the model of docs/problem-files.md, "Output folders" ------------------------------------
class Folder(RuleBasedStateMachine):
    """One output folder, its problem files, and a model of what it must hold."""

    def __init__(self):
        super().__init__()
        self.base = Path(tempfile.mkdtemp(prefix="slipoc-fuzz-cli-"))
        self.tree = self.base / "tree"  # everything a run may touch lies under it
        self.tree.mkdir()
        self.cwd = self.base / "cwd"  # the working directory of --out ""
        self.cwd.mkdir()
        (self.cwd / "results.json").write_text('{"mine": true}\n')
        self.out = self.tree / "runs" / "o"  # does not exist yet: a run creates it
        self.pdir = self.base / "problems"
        self.pdir.mkdir()
        self.files: dict[str, Path] = {}
        for name, (_, text, _) in VALID.items():
            self.files[name] = self.write_problem(name, text)
        for name, of in COPY_OF.items():
            self.files[name] = self.write_problem(name, VALID[of][1])
        for name, (_, text) in INVALID.items():
            self.files[name] = self.pdir / f"{name}.toml"
            if text is not None:
                self.files[name].write_bytes(text.encode("utf-8", "surrogateescape"))
        # The model: the manifest's state and owner, the run's files, the foreign ones.
        # none | ok | corrupt (unreadable: its files count as foreign) | unowned (valid, but
        # no owner: another run's results, its files removed by a forced run)
        self.manifest = "none"
        self.owner = None  # (command, resolved path, sha256) of the last run
        self.run_files: set[str] = set()
        self.foreign: dict[str, object] = {}  # name -> snapshot of what the user put there
        self.read_only: Path | None = None

    def write_problem(self, name: str, text: str) -> Path:
        p = self.pdir / f"{name}.toml"
        p.write_text(text, encoding="utf-8")
        return p

    def teardown(self):
        if self.read_only is not None and READ_ONLY is not None:
            READ_ONLY[1](self.read_only)
        shutil.rmtree(self.base, ignore_errors=True)

    # -- helpers --------------------------------------------------------------------------------
    def owner_of(self, name: str):
        command = VALID[COPY_OF.get(name, name)][0]
        path = self.files[name]
        return command, str(path.resolve()), sha256(path.read_bytes())

    def same_owner(self, a, b) -> bool:
        return a[0] == b[0] and (a[1] == b[1] or a[2] == b[2])

    def visible(self) -> dict[str, object]:
        """The folder's entries besides the manifest and the hidden partial folder."""
        if not self.out.is_dir():
            return {}
        snap = snapshot(self.out)
        return {n: v for n, v in snap.items() if n.split(os.sep)[0] not in (MANIFEST, PARTIAL)}

    def foreign_snapshot(self, names) -> dict[str, object]:
        snap = snapshot(self.out)
        return {n: v for n, v in snap.items() if n.split(os.sep)[0] in names}

    def invoke(self, command: str, problem: Path | str, *extra: str, out=None):
        argv = [command, str(problem), "--out", str(self.out if out is None else out), *extra]
        if command == "solve":
            argv += ["--small", "--quiet"]
        code, stdout, stderr = run_cli(argv)
        note(f"slipoc {' '.join(argv)} -> {code}\n{stderr.strip()}")
        why = (
            next(
                (
                    w
                    for w in (
                        "another run",
                        "did not write",
                        "manifest",
                        "cannot write",
                        "empty path",
                        "not a folder",
                        "too long",
                        "null byte",
                        "neutral",
                        "syntax",
                        "cannot read",
                        "needs a",
                    )
                    if w in stderr
                ),
                "other",
            )
            if code == 2
            else ""
        )
        event(f"exit {code}{' --force' if '--force' in extra else ''} {why}")
        assert "Traceback" not in stderr and "Traceback" not in stdout, stderr
        assert code in (0, 1, 2), code
        if code == 2:
            assert stdout == "", f"an error printed results: {stdout!r}"
            lines = stderr.strip().splitlines()
            assert len(lines) == 1 and lines[0].startswith("slipoc: error: "), stderr
        return code, stdout, stderr

    def expect_unchanged(self, before, code):
        assert code == 2
        after = snapshot(self.tree)
        changed = sorted(k for k in before if k in after and after[k] != before[k])
        assert after == before, (
            f"an error changed the folder: "
            f"{sorted(set(after) ^ set(before))} added or removed, "
            f"{changed} changed"
        )

    def refused(self, force: bool, owner, writes: set[str]) -> bool:
        """Whether the model refuses a run (before any work) in the folder as it is."""
        if self.read_only is not None:
            return True
        if any(n in writes and (self.out / n).is_dir() for n in self.foreign):
            return True  # a user's folder of a name the run writes cannot be replaced
        if force:
            return False
        # "unowned" (no owner recorded) is another run: refused, and replaced with --force
        return (
            self.manifest in ("corrupt", "unowned")
            or bool(self.foreign)
            or (self.manifest == "ok" and not self.same_owner(self.owner, owner))
        )

    # -- runs --------------------------------------------------------------------------------
    @rule(
        name=st.sampled_from(sorted(VALID) + sorted(COPY_OF)),
        force=st.booleans(),
        plot=st.sampled_from([False, False, False, True]),
    )
    def run_valid(self, name, force, plot):
        command, _, expected = VALID[COPY_OF.get(name, name)]
        if plot and command == "solve":
            plot = name == "deadbeat"  # the OCP's figures are slow: deadbeat's suffice
        owner = self.owner_of(name)
        refused = self.refused(force, owner, outputs(COPY_OF.get(name, name), plot))
        before = snapshot(self.tree)
        foreign_before = dict(self.foreign)
        visible_before = {n.split(os.sep)[0] for n in self.visible()}
        extra = (["--force"] if force else []) + ([] if plot else ["--no-plot"])
        code, stdout, _ = self.invoke(command, self.files[name], *extra)
        if refused:
            return self.expect_unchanged(before, code)
        assert code == expected, f"exit {code}, expected {expected}"
        # What the run wrote: the printed names, those the docs list for this problem.
        last = stdout.strip().splitlines()[-1]
        assert last.startswith("wrote ") and last.endswith(f" to {self.out}"), last
        written = set(last[len("wrote ") : -len(f" to {self.out}")].split(", "))
        assert written == outputs(COPY_OF.get(name, name), plot), sorted(written)
        # The foreign files: those of the names the run writes are replaced (with --force);
        # a forced run over an unreadable manifest makes every earlier file foreign.
        if self.manifest == "corrupt":
            self.foreign = {t: foreign_before.get(t) for t in visible_before if t not in written}
        else:
            self.foreign = {n: v for n, v in foreign_before.items() if n not in written}
        self.check_committed(written, foreign_before, owner)
        self.manifest, self.owner, self.run_files = "ok", owner, written

    # Runs are most of what a user does: two more rules, so that most examples commit.
    @rule(
        name=st.sampled_from(sorted(VALID) + sorted(COPY_OF)),
        plot=st.sampled_from([False, False, True]),
    )
    def run_valid_forced(self, name, plot):
        self.run_valid(name, True, plot)

    @precondition(lambda self: self.owner is not None)
    @rule(plot=st.booleans())
    def run_the_last_problem_again(self, plot):
        last = next(
            n
            for n in sorted(self.files)
            if n in VALID or n in COPY_OF
            if self.owner_of(n)[1] == self.owner[1]
        )
        self.run_valid(last, False, plot)

    def check_committed(self, written: set[str], foreign_before: dict, owner):
        m = json.loads((self.out / MANIFEST).read_text(encoding="utf-8"))
        assert m["complete"] is True
        command, key, digest = owner
        assert m["owner"] == {"command": command, "key": key, "sha256": digest}
        assert not (self.out / PARTIAL).exists(), "the staging was left behind"
        present = {n for n in os.listdir(self.out)} - {MANIFEST, PARTIAL}
        assert set(m["files"]) == written, (sorted(m["files"]), sorted(written))
        assert present == written | set(self.foreign), (
            f"present {sorted(present)}, expected {sorted(written | set(self.foreign))}"
        )
        for n, entry in m["files"].items():
            data = (self.out / n).read_bytes()
            assert entry["size"] == len(data) and entry["sha256"] == sha256(data), n
        # A user's file of another name than the run's is untouched, with or without --force.
        now = self.foreign_snapshot(set(self.foreign))
        for n, v in now.items():
            top = n.split(os.sep)[0]
            if top in foreign_before and foreign_before[top] is not None:
                assert foreign_before[top].get(n) == v, f"the user's {n} was changed"
        for top, snap in foreign_before.items():
            if top not in written and snap is not None:
                assert set(snap) <= set(now), f"the user's {top} was deleted"
        for top in self.foreign:  # the bytes the model must protect from now on
            self.foreign[top] = {n: v for n, v in now.items() if n.split(os.sep)[0] == top}

    @rule(name=st.sampled_from(sorted(INVALID)), force=st.booleans())
    def run_invalid(self, name, force):
        command = INVALID[name][0]
        before = snapshot(self.tree)
        code, _, _ = self.invoke(
            command, self.files[name], "--no-plot", *(["--force"] if force else [])
        )
        self.expect_unchanged(before, code)

    @rule(force=st.booleans())
    def run_refused_once_started(self, force):
        """A valid file the run refuses after the folder was opened (no neutral angle)."""
        self.run_invalid("no_neutral_angle", force)

    @rule(force=st.booleans(), command=st.sampled_from(["simulate", "solve"]))
    def run_empty_out(self, force, command):
        name = "running" if command == "simulate" else "deadbeat"
        before, cwd_before = snapshot(self.tree), snapshot(self.cwd)
        old = os.getcwd()
        os.chdir(self.cwd)
        try:
            code, _, stderr = self.invoke(
                command, self.files[name], "--no-plot", *(["--force"] if force else []), out=""
            )
        finally:
            os.chdir(old)
        assert "empty" in stderr
        self.expect_unchanged(before, code)
        assert snapshot(self.cwd) == cwd_before, '--out "" touched the working directory'

    @precondition(
        lambda self: any(
            isinstance(v, dict) and any(isinstance(b, bytes) for b in v.values())
            for v in self.foreign.values()
        )
    )
    @rule(data=st.data(), force=st.booleans())
    def run_out_is_a_file(self, data, force):
        files = sorted(n for n, v in snapshot(self.out).items() if isinstance(v, bytes))
        target = self.out / data.draw(st.sampled_from(files))
        before = snapshot(self.tree)
        code, _, _ = self.invoke(
            "simulate",
            self.files["running"],
            "--no-plot",
            *(["--force"] if force else []),
            out=target,
        )
        self.expect_unchanged(before, code)

    @rule(
        kind=st.sampled_from(
            [
                "under_a_file",
                "dangling_link",
                "nul",
                "parent_is_a_file",
                "long_name",
                "long_leaf_in_new_folder",
            ]
        ),
        force=st.booleans(),
    )
    def run_into_an_odd_out(self, kind, force):
        """--out a path that cannot be a folder: exit 2, nothing created or changed."""
        if self.read_only is not None and kind in ("dangling_link", "parent_is_a_file"):
            return
        if kind == "under_a_file":
            files = [n for n, v in snapshot(self.tree).items() if isinstance(v, bytes)]
            if not files:
                return
            out = self.tree / sorted(files)[0] / "sub"
        elif kind == "dangling_link":
            link = self.tree / "link"
            if not link.is_symlink():
                link.symlink_to(self.tree / "nowhere")
            out = link
        elif kind == "nul":
            out = str(self.tree / "a\x00b")
        elif kind == "parent_is_a_file":
            (self.tree / "plain").write_bytes(b"a file")
            out = self.tree / "plain" / "new" / "o"
        elif kind == "long_name":  # longer than the file system allows
            out = self.tree / ("x" * 256)
        else:  # the new parent folder must not be left behind
            out = self.tree / "fresh" / ("y" * 256)
        before = snapshot(self.tree)
        code, _, _ = self.invoke(
            "simulate", self.files["running"], "--no-plot", *(["--force"] if force else []), out=out
        )
        self.expect_unchanged(before, code)

    @rule(text=st.sampled_from([RUNNING, RUNNING_EDITED]))
    def edit_running_problem(self, text):
        """The user edits the problem file "running" in place (its owner stays by path)."""
        self.files["running"].write_text(text, encoding="utf-8")

    # -- what a user does to the folder ------------------------------------------------------------
    @rule(
        name=st.sampled_from(
            [
                "results.json",
                "events.csv",
                "trajectory.png",
                "apex.csv",
                "notes.txt",
                "Makefile",
                ".hidden",
                "mydata",
                "my data.csv",
                ".slipoc-partial-not",
                "résumé.txt",
            ]
        ),
        content=st.binary(max_size=64),
        folder=st.booleans(),
    )
    def put_user_file(self, name, content, folder):
        if self.read_only is not None:
            return
        self.out.mkdir(parents=True, exist_ok=True)
        p = self.out / name
        if p.exists():
            return
        if name in self.run_files:
            return self.edit_run_file(name, content)
        if folder:
            p.mkdir()
            (p / "inside.txt").write_bytes(content)
        else:
            p.write_bytes(content)
        self.foreign[name] = {
            n: v for n, v in snapshot(self.out).items() if n.split(os.sep)[0] == name
        }

    def edit_run_file(self, name, content):
        (self.out / name).write_bytes(content)  # listed in the manifest: slipoc's own file

    @precondition(lambda self: bool(self.run_files))
    @rule(data=st.data(), content=st.binary(max_size=32))
    def edit_a_file_slipoc_wrote(self, data, content):
        if self.read_only is None:
            name = data.draw(st.sampled_from(sorted(self.run_files)))
            if (self.out / name).is_file():
                self.edit_run_file(name, content)

    @precondition(lambda self: bool(self.run_files))
    @rule(data=st.data())
    def delete_a_file_slipoc_wrote(self, data):
        if self.read_only is None:
            name = data.draw(st.sampled_from(sorted(self.run_files)))
            (self.out / name).unlink(missing_ok=True)

    @precondition(lambda self: self.manifest == "ok")
    @rule(
        how=st.sampled_from(
            [
                "truncate",
                "garbage",
                "list",
                "files_not_table",
                "entry_not_table",
                "no_owner",
                "delete",
            ]
        ),
        data=st.data(),
    )
    def damage_the_manifest(self, how, data):
        if self.read_only is not None:
            return
        path = self.out / MANIFEST
        text = path.read_bytes()
        if how == "truncate":
            path.write_bytes(text[: data.draw(st.integers(0, len(text) - 2))])
            # a cut that still parses is not possible: the object's closing brace is gone
            self.manifest = "corrupt"
        elif how == "garbage":
            path.write_bytes(data.draw(st.binary(min_size=1, max_size=40)).replace(b"{", b"("))
            self.manifest = "corrupt"
        elif how == "list":
            path.write_text("[1, 2]")
            self.manifest = "corrupt"
        elif how == "files_not_table":
            doc = json.loads(text)
            doc["files"] = list(doc["files"])
            path.write_text(json.dumps(doc))
            self.manifest = "corrupt"
        elif how == "entry_not_table":
            doc = json.loads(text)
            doc["files"][sorted(doc["files"])[0]] = 5
            path.write_text(json.dumps(doc))
            self.manifest = "corrupt"
        elif how == "no_owner":  # valid JSON, but whose results?
            doc = json.loads(text)
            doc.pop("owner")
            path.write_text(json.dumps(doc))
            self.manifest = "unowned"
        else:  # the files slipoc wrote are now files nothing records
            path.unlink()
            self.manifest, self.owner = "none", None
            for n in self.run_files:
                if (self.out / n).exists():
                    self.foreign[n] = {n: (self.out / n).read_bytes()}
            self.run_files = set()

    @precondition(lambda self: self.read_only is None and bool(self.foreign))
    @rule()
    def remove_the_users_files(self):
        """The user takes their own files out of the folder again."""
        for name in self.foreign:
            p = self.out / name
            shutil.rmtree(p) if p.is_dir() and not p.is_symlink() else p.unlink()
        self.foreign = {}

    @precondition(lambda self: self.read_only is None and self.out.parent.exists())
    @rule()
    def remove_the_folder(self):
        """The user deletes the output folder (and its parent): the next run creates both."""
        shutil.rmtree(self.out.parent)
        self.manifest, self.owner, self.run_files, self.foreign = "none", None, set(), {}

    @precondition(lambda self: READ_ONLY is not None and self.read_only is None)
    @rule()
    def make_read_only(self):
        target = self.out if self.out.is_dir() else self.tree
        assert READ_ONLY[0](target)
        self.read_only = target

    @precondition(lambda self: self.read_only is not None)
    @rule()
    def make_writable(self):
        READ_ONLY[1](self.read_only)
        self.read_only = None


Folder.TestCase.settings = budget(10, stateful_step_count=10)
TestOutputFolder = Folder.TestCase


# -- any problem that loads runs to a documented exit --------------------------------------------
CHEAP = {
    "running_simulation.toml": "simulate",
    "walking_simulation.toml": "simulate",
    "running_deadbeat.toml": "solve",
}


def cheap_enough(problem, doc) -> bool:
    """Runs of at most 12 strides (a dense trajectory is capped by
    slipoc.sim.engine.MAX_DENSE_SAMPLES, so a tiny dense_dt or a long fall is cheap: it
    ends as too_many_samples); the deadbeat study runs at most 6 (--small)."""
    sim = problem.simulation
    if sim is not None:
        return sim.count <= 12
    opts = problem.study.options
    return getattr(opts, "max_iter", 1) <= 60


class _Slow(Exception):
    pass


@contextlib.contextmanager
def memory_limit(extra: int = 3 << 30):
    """At most ``extra`` bytes more address space while the block runs (a MemoryError, not
    the kernel's OOM killer, if a run asks for more)."""
    try:
        size = next(
            int(line.split()[1]) * 1024
            for line in open("/proc/self/status")
            if line.startswith("VmSize:")
        )
    except (OSError, StopIteration, ValueError):
        yield
        return
    old = resource.getrlimit(resource.RLIMIT_AS)
    soft = size + extra if old[1] == resource.RLIM_INFINITY else min(size + extra, old[1])
    resource.setrlimit(resource.RLIMIT_AS, (soft, old[1]))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, old)


@contextlib.contextmanager
def time_limit(seconds: float):
    def alarm(signum, frame):
        raise _Slow(f"the run took more than {seconds} s")

    old = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def plausible(old):
    """A value near ``old`` (most of the draws), else any value of its type."""
    if isinstance(old, bool):
        near = st.just(not old)
    elif isinstance(old, int):
        near = st.integers(1, 12)
    elif isinstance(old, float):
        near = st.one_of(
            st.floats(0.2, 5.0).map(lambda f: old * f), st.floats(-1.0, 1.0).map(lambda d: old + d)
        )
    elif isinstance(old, list):
        near = (
            st.lists(plausible(old[0]), min_size=len(old), max_size=len(old))
            if old
            else st.just(old)
        )
    else:
        near = same_type(old)
    return st.one_of(near, near, near, same_type(old))


@budget(40)
@given(name=st.sampled_from(sorted(CHEAP)), data=st.data())
def test_a_mutated_problem_that_loads_runs_to_a_documented_exit(name, data, tmp_path_factory):
    """Any value of the right type put into a cheap problem: the command ends with 0, 1 or
    2, never a traceback; exit 2 leaves no folder behind; 0 and 1 a complete manifest."""
    doc = tomllib.loads(shipped(name))
    paths = [p for p in all_paths(doc) if not isinstance(get_in(doc, p), dict)]
    for p in data.draw(
        st.lists(st.sampled_from(paths), min_size=1, max_size=3, unique=True), label="keys"
    ):
        try:
            old = get_in(doc, p)
        except (KeyError, IndexError, TypeError):  # inside a value replaced before
            continue
        set_in(doc, p, data.draw(plausible(old), label=".".join(map(str, p))))
    text, _ = write_doc(doc)
    base = tmp_path_factory.mktemp("mutated")
    f = base / name
    f.write_text(text)
    try:
        problem = P.load(f)
    except ProblemFileError:
        event("refused by the loader")
        return
    if not cheap_enough(problem, doc):
        event("too long a run for this test")
        return
    note(text)
    out = base / "new" / "o"
    argv = [CHEAP[name], str(f), "--out", str(out), "--no-plot"]
    argv += ["--small", "--quiet"] if CHEAP[name] == "solve" else []
    with time_limit(60), memory_limit():
        code, stdout, stderr = run_cli(argv)
    event(f"exit {code}")
    assert code in (0, 1, 2) and "Traceback" not in stderr, stderr
    if code == 2:
        assert stdout == "" and len(stderr.strip().splitlines()) == 1, stderr
        assert not (base / "new").exists(), "a refused run left a folder behind"
        return
    m = json.loads((out / MANIFEST).read_text())
    assert m["complete"] is True and not (out / PARTIAL).exists()
    assert set(m["files"]) == set(os.listdir(out)) - {MANIFEST}
    for n, entry in m["files"].items():
        assert entry["sha256"] == sha256((out / n).read_bytes()), n
    doc = json.loads((out / "results.json").read_text())
    assert (doc["status"] == "ok") == (code == 0) or CHEAP[name] == "solve", (code, doc["status"])


# -- the baseline the model assumes ----------------------------------------------------------------
def test_the_models_problems_behave_as_assumed(tmp_path):
    """Each valid problem runs with its exit code; each invalid one exits 2 (the model's
    premises; the state machine above would otherwise blame the wrong thing)."""
    for name, (command, text, expected) in VALID.items():
        f = tmp_path / f"{name}.toml"
        f.write_text(text)
        extra = ["--small", "--quiet"] if command == "solve" else []
        assert (
            run_cli([command, str(f), "--out", str(tmp_path / name), "--no-plot", *extra])[0]
            == expected
        ), name
    for name, (command, text) in INVALID.items():
        f = tmp_path / f"bad_{name}.toml"
        if text is not None:
            f.write_bytes(text.encode("utf-8", "surrogateescape"))
        code, out, err = run_cli([command, str(f), "--out", str(tmp_path / "bad")])
        assert code == 2 and not (tmp_path / "bad").exists(), (name, err)


# -- through a subprocess: what really reaches the terminal ----------------------------------------
def child_env() -> dict:
    """The environment of a child ``python -m slipoc``: this tree's slipoc first (the
    editable install may point at another clone)."""
    path = os.environ.get("PYTHONPATH", "")
    return {**os.environ, "PYTHONPATH": str(ROOT) + (os.pathsep + path if path else "")}


def slipoc(*args, cwd, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "slipoc", *map(str, args)],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=300,
        env=child_env(),
        **kw,
    )


@pytest.mark.parametrize("case", ["conflict", "empty_out", "invalid", "user_file"])
def test_refusals_through_a_subprocess_are_one_line_and_exit_2(case, tmp_path):
    out = tmp_path / "o"
    problem = tmp_path / "running.toml"
    problem.write_text(RUNNING)
    walking = tmp_path / "walking.toml"
    walking.write_text(VALID["walking"][1])
    if case in ("conflict", "user_file"):
        assert slipoc("simulate", problem, "--out", out, "--no-plot", cwd=tmp_path).returncode == 0
    if case == "user_file":
        (out / "mine.txt").write_text("keep me")
    before = snapshot(tmp_path)
    args = {
        "conflict": ("simulate", walking, "--out", out),
        "empty_out": ("simulate", problem, "--out", ""),
        "invalid": ("simulate", tmp_path / "missing.toml", "--out", out),
        "user_file": ("simulate", problem, "--out", out),
    }[case]
    r = slipoc(*args, "--no-plot", cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr and r.stdout == ""
    assert len(r.stderr.strip().splitlines()) == 1 and r.stderr.startswith("slipoc: error: ")
    assert snapshot(tmp_path) == before


# -- bugs the fuzzing found (minimal reproducers) --------------------------------------------------
def test_a_manifest_entry_that_is_not_a_table_is_a_named_error(tmp_path):
    out = tmp_path / "o"
    f = tmp_path / "running.toml"
    f.write_text(RUNNING)
    assert run_cli(["simulate", str(f), "--out", str(out), "--no-plot"])[0] == 0
    (out / MANIFEST).write_text('{"files": {"results.json": 5}}')
    code, _, err = run_cli(["simulate", str(f), "--out", str(out), "--no-plot", "--force"])
    assert code in (0, 2) and "Traceback" not in err


def test_a_users_folder_named_like_a_result_file_is_refused_leaving_the_folder_as_it_was(tmp_path):
    out = tmp_path / "o"
    (out / "results.json").mkdir(parents=True)
    f = tmp_path / "running.toml"
    f.write_text(RUNNING)
    before = snapshot(out)
    code, _, err = run_cli(["simulate", str(f), "--out", str(out), "--no-plot", "--force"])
    assert code == 2 and "results.json" in err
    assert snapshot(out) == before, sorted(set(snapshot(out)) - set(before))


def test_an_out_name_too_long_is_a_named_error(tmp_path):
    f = tmp_path / "running.toml"
    f.write_text(RUNNING)
    r = slipoc("simulate", f, "--out", "x" * 256, "--no-plot", cwd=tmp_path)
    assert "slipoc" in r.stderr
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr[-300:]


def test_a_refused_out_leaves_no_new_parent_folder(tmp_path):
    f = tmp_path / "running.toml"
    f.write_text(RUNNING)
    code, _, err = run_cli(
        ["simulate", str(f), "--out", str(tmp_path / "new" / ("y" * 256)), "--no-plot"]
    )
    assert code == 2 and "too long" in err
    assert not (tmp_path / "new").exists()


def test_a_huge_integer_in_a_problem_file_is_exit_2_without_a_traceback(tmp_path):
    f = tmp_path / "huge.toml"
    f.write_text(edited(RUNNING, "k = 1000.0", "k = 1" + "0" * 309))
    r = slipoc("simulate", f, "--out", tmp_path / "o", "--no-plot", cwd=tmp_path)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr[-300:]


def _limit_memory(limit: int = 6 << 30):  # the subprocess may not take the machine down
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))


def test_a_tiny_dense_dt_is_refused_or_bounded(tmp_path):
    """dense_dt = 1e-12 asked numpy for 1.8 TiB (a MemoryError traceback). The dense
    samples are capped (slipoc.sim.engine.MAX_DENSE_SAMPLES): the stride ends
    too_many_samples, a failed run (exit 1), unless the loader refuses the spacing (2)."""
    f = tmp_path / "tiny_dt.toml"
    f.write_text(
        edited(
            edited(RUNNING, "dense_dt = 0.001", "dense_dt = 1e-12"),
            "n_strides = 5",
            "n_strides = 1",
        ).replace("terrain = [0.0, 0.05, 0.1, 0.05, 0.0]", "")
    )
    r = slipoc(
        "simulate", f, "--out", tmp_path / "o", "--no-plot", cwd=tmp_path, preexec_fn=_limit_memory
    )
    assert r.returncode in (1, 2) and "Traceback" not in r.stderr, r.stderr[-300:]


def test_a_long_fall_does_not_exhaust_memory(tmp_path):
    """A terrain 2e10 m down at the third stride (a 67000 s fall) filled memory with dense
    samples (the kernel's OOM killer at 24 GB). Now it is outside the numerical domain
    (|terrain| <= 1e9 m: exit 2), and a fall inside it is capped (MAX_DENSE_SAMPLES)."""
    f = tmp_path / "long_fall.toml"
    f.write_text(
        edited(
            edited(RUNNING, "n_strides = 5", "n_strides = 3"),
            "terrain = [0.0, 0.05, 0.1, 0.05, 0.0]",
            "terrain = [0.0, 0.0, -2e10]",
        )
    )
    r = slipoc(
        "simulate",
        f,
        "--out",
        tmp_path / "o",
        "--no-plot",
        cwd=tmp_path,
        preexec_fn=lambda: _limit_memory(700 << 20),
    )
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr[-300:]
    assert "terrain" in r.stderr


def test_a_walker_with_a_vanishing_stiffness_is_a_documented_exit(tmp_path):
    """model.k = 5e-324 for a bslip model raised ZeroDivisionError in slipoc/sim/walking.py
    (omega = sqrt(2 k / m) = 0). The spring-leg constructors now refuse a stiffness below
    the numerical domain (k >= 1e-9 N/m, docs/conventions.md): exit 2."""
    f = tmp_path / "soft.toml"
    f.write_text(edited(VALID["walking"][1], "k = 16500.0", "k = 5e-324"))
    code, _, err = run_cli(["simulate", str(f), "--out", str(tmp_path / "o"), "--no-plot"])
    assert code == 2 and "Traceback" not in err, err


def test_a_huge_apex_speed_is_a_documented_exit(tmp_path):
    """1e200 m/s raised OverflowError (its square) in mechanical_energy; it is outside the
    numerical domain of the models (docs/conventions.md): InvalidParameterError, exit 2."""
    f = tmp_path / "fast.toml"
    f.write_text(edited(RUNNING, "apex_speed = 3.0", "apex_speed = 1e200"))
    code, _, err = run_cli(["simulate", str(f), "--out", str(tmp_path / "o"), "--no-plot"])
    assert code == 2 and "Traceback" not in err and "apex_speed" in err, err
