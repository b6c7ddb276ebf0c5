""".ci/run: lint, format and type checks, the README's command (the quick suite), the slow tests.

The script is run against stub ``pip``, ``ruff``, ``mypy`` and ``python`` commands
that exit with chosen codes and log their calls, so the test checks its logic in
milliseconds without installing, linting or testing anything.
"""

from __future__ import annotations

import os
import re
import shutil
import stat
import subprocess
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README_COMMAND = 'pip install -e ".[test]" && python -m pytest'
# The package, its tests and the benchmarks are linted and formatted.
LINT = (
    "ruff check slipoc tests benchmarks",
    "ruff format --check slipoc tests benchmarks",
    "mypy",
)


def test_default_run_deselects_the_registered_slow_marker():
    opts = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["pytest"]["ini_options"]
    assert "-m 'not slow'" in opts["addopts"] and "--strict-markers" in opts["addopts"]
    assert any(m.startswith("slow:") for m in opts["markers"])


def test_ci_runs_the_checks_then_the_readme_command_then_the_slow_tests():
    script = (ROOT / ".ci" / "run").read_text()
    readme = (ROOT / "README.md").read_text()
    assert README_COMMAND in readme and f"\n{README_COMMAND}\n" in script
    assert "\npython -m pytest -m slow\n" in script
    at = [script.index(f"\n{c}\n") for c in LINT]
    assert at == sorted(at) and at[-1] < script.index(f"\n{README_COMMAND}\n")
    assert script.index(README_COMMAND) < script.index("python -m pytest -m slow")


def test_the_lint_tools_are_in_the_test_extra_and_configured():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    test_extra = project["project"]["optional-dependencies"]["test"]
    for tool in ("ruff", "mypy"):
        assert any(re.fullmatch(rf"{tool}>=[0-9.]+", req) for req in test_extra), tool
    tool = project["tool"]
    assert tool["ruff"]["line-length"] == 100
    assert {"E", "F", "W", "I", "B", "UP"} <= set(tool["ruff"]["lint"]["select"])
    # mypy checks the whole package; the strict overrides list the fully annotated modules.
    assert tool["mypy"]["files"] == ["slipoc"]
    strict = [o for o in tool["mypy"]["overrides"] if o.get("disallow_untyped_defs")]
    assert strict and "slipoc.errors" in strict[0]["module"]


def test_every_per_file_ignore_says_why():
    """Each entry of [tool.ruff.lint.per-file-ignores] follows a comment (a group of entries
    may share one: a blank line ends the group)."""
    lines = (ROOT / "pyproject.toml").read_text().splitlines()
    start = lines.index("[tool.ruff.lint.per-file-ignores]")
    commented = False
    for line in lines[start + 1 :]:
        if line.startswith("["):
            break
        if line.startswith("#"):
            commented = True
        elif not line.strip():
            commented = False
        else:
            assert commented, f"per-file ignore without a comment saying why: {line}"


# -- the exit codes, with stand-in tools ---------------------------------------------------------
STUBS = {
    "pip": 'echo "pip $*" >> "$LOG"; exit ${PIP:-0}',
    "ruff": 'echo "ruff $*" >> "$LOG"; if [ "$1" = "format" ]; then exit ${RUFF_FORMAT:-0}; fi; '
    "exit ${RUFF_CHECK:-0}",
    "mypy": 'echo "mypy $*" >> "$LOG"; exit ${MYPY:-0}',
    # python -m pytest [-m slow]: the quick pass exits $QUICK, the slow pass $SLOW.
    "python": 'echo "python $*" >> "$LOG"; if [ "$3" = "-m" ]; then exit ${SLOW:-0}; fi; '
    "exit ${QUICK:-0}",
}


@pytest.fixture(scope="module")
def stub(tmp_path_factory):
    if shutil.which("bash") is None:
        pytest.skip("needs bash")
    d = tmp_path_factory.mktemp("ci")
    (d / "repo" / ".ci").mkdir(parents=True)
    shutil.copy(ROOT / ".ci" / "run", d / "repo" / ".ci" / "run")
    (d / "bin").mkdir()
    for name, body in STUBS.items():
        f = d / "bin" / name
        f.write_text(f"#!/bin/sh\n{body}\n")
        f.chmod(f.stat().st_mode | stat.S_IXUSR)
    return d


def run_ci(stub, tmp_path, **codes):
    log = tmp_path / "calls.log"
    env = dict(
        os.environ,
        PATH=f"{stub / 'bin'}{os.pathsep}{os.environ['PATH']}",
        LOG=str(log),
        **{k.upper(): str(v) for k, v in codes.items()},
    )
    r = subprocess.run(
        ["bash", str(stub / "repo" / ".ci" / "run")],
        env=env,
        check=False,
        capture_output=True,
        text=True,
        timeout=60,
    )
    calls = [c.rstrip() for c in log.read_text().splitlines()] if log.exists() else []
    return r, calls


@pytest.mark.parametrize(
    "pip,quick,slow,expected",
    [
        (0, 0, 0, 0),
        (0, 0, 5, 0),
        (0, 5, 0, 0),  # one pass may collect nothing
        (0, 5, 5, 5),  # ... but not both
        (0, 1, 0, 1),
        (0, 0, 1, 1),
        (0, 1, 5, 1),
        (0, 5, 1, 1),
        (0, 2, 0, 2),
        (1, 0, 0, 1),  # the install failed
    ],
)
def test_ci_exit_code(stub, tmp_path, pip, quick, slow, expected):
    r, _ = run_ci(stub, tmp_path, pip=pip, quick=quick, slow=slow)
    assert r.returncode == expected, r.stderr
    assert ("failed:" in r.stderr) == (expected != 0), r.stderr


@pytest.mark.parametrize(
    "codes,expected,named",
    [
        ({"ruff_check": 1}, 1, "ruff check (exit 1)"),
        ({"ruff_format": 1}, 1, "ruff format --check (exit 1)"),
        ({"mypy": 1}, 1, "mypy (exit 1)"),
        ({"mypy": 2}, 2, "mypy (exit 2)"),  # mypy crashed
        ({"ruff_check": 2, "mypy": 1}, 2, "ruff check (exit 2), mypy (exit 1)"),  # the first
        ({"mypy": 1, "quick": 5, "slow": 5}, 1, "mypy (exit 1), pytest (no test ran)"),
        (
            {"ruff_format": 1, "quick": 1},
            1,
            "ruff format --check (exit 1), pytest (quick) (exit 1)",
        ),
        ({"mypy": 5}, 5, "mypy (exit 5)"),  # 5 is only pytest's "no test"
    ],
)
def test_a_failed_check_fails_ci(stub, tmp_path, codes, expected, named):
    r, calls = run_ci(stub, tmp_path, **codes)
    assert r.returncode == expected, r.stderr
    assert f"failed: {named}\n" in r.stderr
    # The tests still ran, so that one CI run reports every failure.
    assert "python -m pytest" in calls and "python -m pytest -m slow" in calls


def test_the_checks_run_before_the_tests(stub, tmp_path):
    r, calls = run_ci(stub, tmp_path)
    assert r.returncode == 0, r.stderr
    assert calls == [
        "pip install -e .[test]",
        *LINT,
        "pip install -e .[test]",
        "python -m pytest",
        "python -m pytest -m slow",
    ]
