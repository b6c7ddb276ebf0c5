"""Output folders: never lost, never half-written, never mixed with another run's files.

The semantics of :mod:`slipoc.transaction`, through the commands that use it
(``simulate``, ``solve``, ``codegen``) and directly.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import slipoc
from slipoc import transaction as T
from slipoc.cli import main
from slipoc.codegen.compile import compiler
from slipoc.errors import ManifestError, OutputConflictError, OutputFolderError

ROOT = Path(__file__).resolve().parents[1]
RUNNING = ROOT / "problems" / "running_simulation.toml"
WALKING = ROOT / "problems" / "walking_simulation.toml"
MANIFEST = T.MANIFEST
#: The tables every running simulation writes (the one study writer: events, inputs, apex).
RUNNING_TABLES = ("apex.csv", "inputs.csv", "events.csv")


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every visible file and the manifest, by name (the hidden staging is not the folder)."""
    return {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()}


def simulate(file, out, *extra) -> int:
    return main(["simulate", str(file), "--out", str(out), "--no-plot", *extra])


def no_dense(text: str) -> str:
    assert "dense = true " in text
    return text.replace("dense = true ", "dense = false ", 1)


def small_running(tmp_path, name="small.toml") -> Path:
    f = tmp_path / name
    f.write_text(
        RUNNING.read_text()
        .replace("n_strides = 5", "n_strides = 1")
        .replace("terrain = [0.0, 0.05, 0.1, 0.05, 0.0]", "")
    )
    return f


def test_the_manifest_lists_every_file_with_size_and_hash(tmp_path):
    out = tmp_path / "o"
    f = small_running(tmp_path)
    assert simulate(f, out) == 0
    m = json.loads((out / MANIFEST).read_text())
    assert m["complete"] is True and m["slipoc_version"] == slipoc.__version__
    assert m["owner"] == {
        "command": "simulate",
        "key": str(f.resolve()),
        "sha256": T.sha256_file(f),
    }
    files = {p.name for p in out.iterdir()} - {MANIFEST}
    assert set(m["files"]) == files == {"results.json", *RUNNING_TABLES, "trajectory.csv"}
    for name, entry in m["files"].items():
        assert entry == {"size": (out / name).stat().st_size, "sha256": T.sha256_file(out / name)}
    assert not (out / T.PARTIAL).exists()


def test_another_problem_in_the_same_folder_is_refused_and_nothing_is_touched(tmp_path, capsys):
    out = tmp_path / "o"
    assert simulate(small_running(tmp_path), out) == 0
    before = snapshot(out)
    assert simulate(WALKING, out) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "holds the results of another run" in err
    assert "--force" in err and "Traceback" not in err
    assert snapshot(out) == before and not (out / T.PARTIAL).exists()


def test_force_replaces_another_runs_files_and_removes_its_stale_ones(tmp_path):
    out = tmp_path / "o"
    assert simulate(small_running(tmp_path), out) == 0
    assert (out / "trajectory.csv").exists()
    (out / "notes.txt").write_text("mine")  # not slipoc's: stays, and is never listed
    walking = tmp_path / "walk.toml"
    walking.write_text(no_dense(WALKING.read_text()))
    assert simulate(walking, out, "--force") == 0
    doc = json.loads((out / "results.json").read_text())
    assert "vlo" in doc
    # The first run's trajectory.csv is not beside the walking results as if it were theirs.
    assert not (out / "trajectory.csv").exists()
    assert (out / "notes.txt").read_text() == "mine"
    files = set(json.loads((out / MANIFEST).read_text())["files"])
    assert files == {"results.json", "vlo.csv", "inputs.csv", "events.csv"}


def test_a_rerun_of_the_same_problem_replaces_its_files_and_drops_stale_ones(tmp_path):
    out = tmp_path / "o"
    f = small_running(tmp_path)
    assert simulate(f, out) == 0
    # The same file, edited: still its own folder; the new run writes no trajectory.csv.
    f.write_text(no_dense(f.read_text()))
    assert simulate(f, out) == 0
    assert not (out / "trajectory.csv").exists()
    assert {p.name for p in out.iterdir()} == {"results.json", *RUNNING_TABLES, MANIFEST}


def test_files_slipoc_did_not_write_are_refused_unless_forced(tmp_path, capsys):
    out = tmp_path / "o"
    out.mkdir()
    (out / "results.json").write_text('{"mine": true}')
    assert simulate(small_running(tmp_path), out) == 2
    err = capsys.readouterr().err
    assert "did not write (results.json)" in err
    assert (out / "results.json").read_text() == '{"mine": true}'
    assert {p.name for p in out.iterdir()} == {"results.json"}
    assert simulate(small_running(tmp_path), out, "--force") == 0
    assert "apex" in json.loads((out / "results.json").read_text())


@pytest.mark.parametrize("command", ["simulate", "solve", "codegen"])
def test_an_empty_out_is_refused(tmp_path, monkeypatch, capsys, command):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "results.json").write_text("mine")
    argv = {
        "simulate": ["simulate", str(small_running(tmp_path))],
        "solve": ["solve", str(ROOT / "problems" / "running_deadbeat.toml")],
        "codegen": ["codegen", "slip_stance_rhs"],
    }[command]
    before = snapshot(tmp_path)
    assert main(argv + ["--out", "", "--force"]) == 2
    assert "empty path" in capsys.readouterr().err
    assert snapshot(tmp_path) == before and not (tmp_path / T.PARTIAL).exists()


def _read_only_folder(tmp_path) -> Path:
    if os.geteuid() != 0:
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o555)
        return ro / "out"
    # root writes through permissions: take a read-only file system (sysfs) instead.
    probe = Path("/sys/slipoc-write-probe")
    try:
        probe.mkdir()
    except OSError:
        return probe / "out"
    probe.rmdir()
    pytest.skip("no read-only folder available")


def test_a_read_only_out_is_a_named_error_before_any_work(tmp_path, monkeypatch, capsys):
    out = _read_only_folder(tmp_path)

    def never(*a, **k):
        raise AssertionError("the simulation ran before the output folder was checked")

    monkeypatch.setattr("slipoc.studies.simulation.simulate", never)
    assert simulate(small_running(tmp_path), out) == 2
    err = capsys.readouterr().err
    assert err.startswith("slipoc: error: cannot write to the output folder")
    assert err.count("\n") == 1 and "Traceback" not in err


def test_a_full_disk_leaves_the_earlier_results_as_they_were(tmp_path, monkeypatch, capsys):
    out = tmp_path / "o"
    f = small_running(tmp_path)
    assert simulate(f, out) == 0
    before = snapshot(out)

    def disk_full(path, run, running):
        with open(path, "w") as fh:
            fh.write("stride,t,x")  # a truncated table
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr("slipoc.output.write_trajectory_csv", disk_full)
    assert simulate(f, out) == 2
    assert "No space left on device" in capsys.readouterr().err
    assert snapshot(out) == before and not (out / T.PARTIAL).exists()


KILLED_WHILE_PLOTTING = """
import os, signal, sys
import matplotlib.figure

def savefig(self, path, **kw):
    open(path, "wb").close()  # what a kill in the middle of savefig leaves
    os.kill(os.getpid(), signal.SIGKILL)

matplotlib.figure.Figure.savefig = savefig
from slipoc.cli import main
from slipoc.codegen.compile import compiler
sys.exit(main(["simulate", sys.argv[1], "--out", sys.argv[2]]))
"""


def test_sigkill_while_writing_leaves_the_earlier_run_complete(tmp_path):
    out = tmp_path / "o"
    f = small_running(tmp_path)
    assert simulate(f, out) == 0
    before = snapshot(out)
    r = subprocess.run(
        [sys.executable, "-c", KILLED_WHILE_PLOTTING, str(f), str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == -9
    assert snapshot(out) == before  # no 0-byte figure beside the old results
    assert simulate(f, out) == 0  # the killed run's staging does not stand in the way
    assert not (out / T.PARTIAL).exists()


def test_a_commit_cut_short_can_be_rerun(tmp_path, monkeypatch):
    out = tmp_path / "o"
    f = small_running(tmp_path)
    assert simulate(f, out, "--force") == 0
    real, moved = os.replace, []

    def dies_after_one_file(src, dst):
        if Path(dst).parent == out and Path(dst).name != MANIFEST:
            if moved:
                raise OSError(errno.EIO, "simulated crash")
            moved.append(dst)
        return real(src, dst)

    monkeypatch.setattr(T.os, "replace", dies_after_one_file)
    assert main(["simulate", str(f), "--out", str(out)]) == 2  # now with trajectory.png
    monkeypatch.setattr(T.os, "replace", real)
    m = json.loads((out / MANIFEST).read_text())
    assert m["complete"] is False and m["files"]["trajectory.png"] == {"pending": True}
    assert simulate(f, out) == 0  # its own half-committed files are not "foreign"
    m = json.loads((out / MANIFEST).read_text())
    assert m["complete"] is True and "trajectory.png" not in m["files"]
    assert not (out / "trajectory.png").exists()


def test_errors_before_the_work_leave_no_folder_behind(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(
        RUNNING.read_text().replace(
            "terrain = [0.0, 0.05, 0.1, 0.05, 0.0]", "terrain = [2.0, 0.0, 0.0, 0.0, 0.0]"
        )
    )
    out = tmp_path / "a" / "b"
    assert simulate(bad, out) == 2  # no neutral angle: found after the folder was checked
    assert not (tmp_path / "a").exists()


# -- the transaction itself -------------------------------------------------------------------
def test_transaction_commit_abort_and_lock(tmp_path):
    owner = T.Owner("test", "k")
    with T.OutputTransaction(tmp_path / "d", owner) as tx:
        tx.write_text("a.txt", "A")
        assert not (tmp_path / "d" / "a.txt").exists()  # staged, not in place
        with pytest.raises(OutputFolderError, match="another slipoc process"):
            T.OutputTransaction(tmp_path / "d", owner).open()
        assert tx.commit() == ["a.txt"]
    assert (tmp_path / "d" / "a.txt").read_text() == "A"
    with T.OutputTransaction(tmp_path / "d", owner) as tx:
        tx.write_text("b.txt", "B")  # leaving without a commit: nothing happened
    assert snapshot(tmp_path / "d").keys() == {"a.txt", MANIFEST}
    with pytest.raises(ValueError):
        T.OutputTransaction(tmp_path / "d", owner).open().path("../escape")
    with pytest.raises(OutputConflictError):
        T.OutputTransaction(tmp_path / "d", T.Owner("test", "other")).open()


def test_a_corrupt_manifest_is_a_named_error(tmp_path):
    owner = T.Owner("test", "k")
    with T.OutputTransaction(tmp_path, owner) as tx:
        tx.write_text("a.txt", "A")
        tx.commit()
    (tmp_path / MANIFEST).write_text('{"files": {"a.txt"')  # truncated
    with pytest.raises(ManifestError, match="not a readable slipoc manifest"):
        T.OutputTransaction(tmp_path, owner).open()
    with T.OutputTransaction(tmp_path, owner, force=True) as tx:
        tx.write_text("a.txt", "A2")
        tx.commit()
    assert T.read_manifest(tmp_path)["complete"] is True


def test_owner_identity():
    a = T.Owner("solve", "/p/a.toml", "h1")
    assert a.same_as(T.Owner("solve", "/p/a.toml", "h2"))  # edited in place
    assert a.same_as(T.Owner("solve", "/q/a.toml", "h1"))  # moved
    assert not a.same_as(T.Owner("solve", "/p/b.toml", "h3"))
    assert not a.same_as(T.Owner("simulate", "/p/a.toml", "h1"))


# -- codegen ---------------------------------------------------------------------------------
def test_codegen_does_not_overwrite_a_users_makefile(tmp_path, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "Makefile").write_text("all:\n\techo mine\n")
    (out / "example.c").write_text("int main(void) { return 0; }\n")
    before = snapshot(out)
    assert main(["codegen", "slip_stance_rhs", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "Makefile, example.c" in err and "--force" in err
    assert snapshot(out) == before and not (out / T.PARTIAL).exists()


def test_codegen_rerun_replaces_its_own_files(tmp_path):
    out = tmp_path / "gen"
    assert main(["codegen", "slip_stance_rhs", "bslip_rhs", "--out", str(out)]) == 0
    assert (out / "bslip_rhs.c").exists()
    assert main(["codegen", "slip_stance_rhs", "--out", str(out)]) == 0
    assert not (out / "bslip_rhs.c").exists()  # stale: this run did not write it
    assert set(json.loads((out / MANIFEST).read_text())["files"]) == {
        p.name for p in out.iterdir()
    } - {MANIFEST}


def test_codegen_calls_zero_is_refused(tmp_path, capsys):
    assert (
        main(
            ["codegen", "slip_stance_rhs", "--out", str(tmp_path / "g"), "--build", "--calls", "0"]
        )
        == 2
    )
    assert "--calls must be at least 1" in capsys.readouterr().err
    assert not (tmp_path / "g").exists()


@pytest.mark.skipif(
    shutil.which("make") is None or compiler() is None, reason="needs make and a C compiler"
)
def test_readme_codegen_example_with_a_relative_out(tmp_path):
    # The README's command, as typed: a relative --out, built and checked.
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "slipoc",
            "codegen",
            "slip_stance_damped",
            "slip_return_map_damped",
            "--out",
            "gen",
            "--build",
            "--calls",
            "10",
        ],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    assert "(ok, tolerance 1e-12)" in r.stdout
    assert (tmp_path / "gen" / "example").exists()
    manifest = json.loads((tmp_path / "gen" / MANIFEST).read_text())
    assert "example" in manifest["files"] and "Makefile" in manifest["files"]


def test_docs_describe_output_folders():
    doc = (ROOT / "docs" / "problem-files.md").read_text(encoding="utf-8")
    section = doc[doc.index("## Output folders") :]
    for needle in (MANIFEST, T.PARTIAL, "--force", "os.replace", "130"):
        assert needle in section, needle


def test_the_python_writers_take_a_folder_and_use_the_transaction(tmp_path):
    from slipoc.output import write_results
    from slipoc.problem import load
    from slipoc.studies.simulation import simulate as run_simulation

    problem = load(small_running(tmp_path))
    sim = run_simulation(problem)
    out = tmp_path / "py"
    written = write_results(out, problem, sim, 0.1, plot=False)
    assert written == ["results.json", *RUNNING_TABLES, "trajectory.csv"]
    assert write_results(out, problem, sim, 0.1, plot=False)  # its own folder: a re-run is fine
    assert T.read_manifest(out)["owner"]["command"] == "simulate"
    with pytest.raises(OutputConflictError):
        write_results(tmp_path, problem, sim, 0.1, plot=False)  # holds small.toml, not slipoc's
