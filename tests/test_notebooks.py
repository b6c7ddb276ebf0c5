"""Every notebook in notebooks/ runs top to bottom at small settings (SLIPOC_SMALL=1)."""

from __future__ import annotations

from pathlib import Path

import pytest

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))
TIMEOUT = 600  # seconds per cell; each notebook takes well under a minute at small settings


@pytest.mark.slow  # 10-60 s each: the default run skips them, .ci/run runs them
@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_executes(path, monkeypatch):
    # The test extra installs both: a missing one is a broken environment, not a skip.
    import nbclient
    import nbformat

    monkeypatch.setenv("SLIPOC_SMALL", "1")  # the kernel inherits the environment
    nb = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(
        nb,
        timeout=TIMEOUT,
        kernel_name="python3",
        resources={"metadata": {"path": str(path.parent)}},
    )
    client.execute()
    errors = [
        o
        for c in nb.cells
        if c.cell_type == "code"
        for o in c.get("outputs", [])
        if o.get("output_type") == "error"
    ]
    assert not errors


def test_there_are_notebooks():
    assert {"running_control.ipynb", "ocp.ipynb", "gait_ocp.ipynb"} <= {p.name for p in NOTEBOOKS}
