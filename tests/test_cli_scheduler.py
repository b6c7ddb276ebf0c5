"""``slipoc solve FILE --scheduler ADDRESS`` and the ``[sweep] scheduler`` key (issue 15,
item 2): a sweeping study's grid on a Dask cluster, the flag overriding the file's
``[sweep] scheduler`` or ``[study] scheduler`` key.

A malformed address and a study without the key are usage errors (exit code 2, one line on
stderr, nothing written); a good address reaches the sweep, which runs on the cluster and
gives the local run's results, and results.json echoes it as it echoes the key.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from slipoc.cli import main
from slipoc.errors import ProblemFileError
from slipoc.problem import loads

ROOT = Path(__file__).resolve().parents[1]
#: A region of attraction of 6 apexes: seconds on one worker.
ROA = (ROOT / "problems" / "viability_roa.toml").read_text(encoding="utf-8")
ROA = (
    ROA.replace("n = 18", "n = 3")
    .replace("n = 14", "n = 2")
    .replace("n_strides = 8", "n_strides = 3")
)


def _problem(tmp_path: Path, text: str = ROA) -> Path:
    f = tmp_path / "roa.toml"
    f.write_text(text, encoding="utf-8")
    return f


@pytest.mark.parametrize(
    "address",
    ["localhost:8786", "tcp://localhost", "tcp://host:port", "http://host:8786", "", "tcp:// :1"],
)
def test_a_malformed_address_is_a_usage_error_and_writes_nothing(tmp_path, capsys, address):
    out = tmp_path / "out"
    code = main(["solve", str(_problem(tmp_path)), "--out", str(out), "--scheduler", address])
    assert code == 2
    err = capsys.readouterr().err
    assert "--scheduler" in err and "not a Dask scheduler address" in err
    assert "Traceback" not in err
    assert not out.exists()


def test_a_study_without_a_sweep_on_a_cluster_refuses_the_flag(tmp_path, capsys):
    out = tmp_path / "out"
    deadbeat = ROOT / "problems" / "running_deadbeat.toml"
    code = main(["solve", str(deadbeat), "--out", str(out), "--scheduler", "tcp://127.0.0.1:8786"])
    assert code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert '--scheduler sets [study] scheduler, which study "deadbeat" does not have' in err
    assert "running_deadbeat.toml:" in err  # at the line of [study] type
    assert not out.exists()


def test_a_simulation_refuses_the_flag(tmp_path, capsys):
    out = tmp_path / "out"
    sim = ROOT / "problems" / "running_simulation.toml"
    assert main(["solve", str(sim), "--out", str(out), "--scheduler", "tcp://127.0.0.1:1"]) == 2
    assert '"running_simulation" does not have' in capsys.readouterr().err
    assert not out.exists()


def test_a_good_address_runs_the_sweep_on_the_cluster(tmp_path, monkeypatch):
    distributed = pytest.importorskip("distributed")
    import slipoc.sim.sweep_dask as sd

    local = tmp_path / "local"
    f = _problem(tmp_path)
    assert main(["solve", str(f), "--out", str(local), "--small", "--quiet", "--no-plot"]) == 0
    calls = []
    real = sd.compute_on_dask

    def spy(scheduler, *args, **kw):
        calls.append(scheduler)
        return real(scheduler, *args, **kw)

    monkeypatch.setattr(sd, "compute_on_dask", spy)
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None
    ) as cluster:
        address = cluster.scheduler_address
        out = tmp_path / "dask"
        args = ["solve", str(f), "--out", str(out), "--small", "--quiet", "--no-plot"]
        assert main([*args, "--scheduler", address]) == 0
    assert calls == [address]  # the flag reached the sweep
    doc = json.loads((out / "results.json").read_text())
    assert doc["problem"]["study"]["scheduler"] == address  # echoed as the key is
    mine = json.loads((local / "results.json").read_text())
    assert mine["problem"]["study"]["scheduler"] is None
    assert doc["extra"] == mine["extra"] and doc["status"] == mine["status"] == "ok"
    assert (out / "roa.csv").read_text() == (local / "roa.csv").read_text()


SWEEP = '\n[sweep]\nscheduler = "tcp://127.0.0.1:1"\n'


def test_the_sweep_table_sets_the_studys_scheduler_and_round_trips():
    p = loads(ROA + SWEEP)
    assert p.sweep is not None and p.sweep.scheduler == "tcp://127.0.0.1:1"
    assert p.spec().options.scheduler == "tcp://127.0.0.1:1"  # what the study runs with
    assert loads(p.to_toml()) == p
    assert loads(ROA).spec().options.scheduler is None


def test_the_sweep_table_is_refused_where_it_cannot_apply():
    deadbeat = (ROOT / "problems" / "running_deadbeat.toml").read_text()
    with pytest.raises(ProblemFileError, match="does not run its grid on a Dask") as e:
        loads(deadbeat + SWEEP, "deadbeat.toml")
    assert e.value.key_path == "sweep.scheduler"
    assert (
        e.value.line == (deadbeat + SWEEP).splitlines().index('scheduler = "tcp://127.0.0.1:1"') + 1
    )
    both = ROA.replace("[study]\n", '[study]\nscheduler = "tcp://127.0.0.1:2"\n', 1) + SWEEP
    with pytest.raises(ProblemFileError, match="not both"):
        loads(both)
    with pytest.raises(ProblemFileError, match="unknown key"):
        loads(ROA + "\n[sweep]\nworkers = 2\n")


def test_the_flag_overrides_the_sweep_table(tmp_path):
    p = loads(ROA + SWEEP).with_option("scheduler", "tcp://127.0.0.1:3", "--scheduler")
    assert p.spec().options.scheduler == "tcp://127.0.0.1:3" and p.sweep is None


def test_a_malformed_address_in_the_file_is_refused_at_load():
    for table in ("[sweep]\n", ""):  # the [sweep] table, or the viability study's own key
        text = (
            ROA + f'\n{table}scheduler = "localhost:8786"\n'
            if table
            else ROA.replace("[study]\n", '[study]\nscheduler = "localhost:8786"\n', 1)
        )
        with pytest.raises(ProblemFileError, match="Dask scheduler address") as e:
            loads(text, "roa.toml")
        assert e.value.key_path.endswith("scheduler") and e.value.line is not None
