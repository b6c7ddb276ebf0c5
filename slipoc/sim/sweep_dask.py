"""The Dask backend of :func:`slipoc.sim.sweep.sweep`: chunks as tasks, results kept by the driver.

``sweep(..., scheduler="tcp://host:8786")`` (or a ``distributed.Client``)
submits every chunk not yet committed as one task. The workers only compute:
each returns its chunk's columns, and the driver commits them through the same
checkpoint folder, manifest and sha256 records as the local backend, in the
order they finish. So the integrity contract is the local one: an interrupted
driver resumes from the committed chunks, and the first result of a chunk is
the one kept (a chunk is stored once; a duplicate result of a retried task is
ignored).

A worker that dies mid-sweep costs only the chunks it held: the scheduler
hands them to another worker. A chunk whose task the scheduler gives up on
(``distributed.KilledWorker``, after its ``allowed-failures`` retries) is
reported by name (:class:`ChunkLostWarning`) and the sweep goes on with the
others; once they are committed the sweep raises :class:`SweepIncompleteError`
naming the lost chunks, and running it again computes only those.

Before it computes, each task compares the worker's code fingerprint
(:func:`slipoc.transaction.code_fingerprint`) with the driver's, so that a
cluster running another version of slipoc cannot mix its results into the
sweep (:class:`CodeMismatchError`).
"""

from __future__ import annotations

import functools
import re
import threading
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np

from ..errors import InvalidParameterError, SlipocError
from ..transaction import code_fingerprint


class CodeMismatchError(SlipocError):
    """A Dask worker runs another version of slipoc's code than the driver."""


class SweepIncompleteError(SlipocError):
    """Chunks the cluster gave up on; every other chunk is committed and a re-run resumes.

    ``chunks`` are the lost chunk files' names (``chunk_NNNNNN.parquet``).
    """

    def __init__(self, chunks: list[str]) -> None:
        self.chunks = list(chunks)
        super().__init__(
            f"{len(chunks)} sweep chunk(s) were lost after the cluster gave up on their "
            f"workers ({', '.join(chunks)}); the others are committed: run the sweep again "
            f"to compute only these"
        )


class ChunkLostWarning(UserWarning):
    """A chunk's task was given up by the cluster (KilledWorker); the sweep goes on."""


@functools.lru_cache(maxsize=1)
def _worker_code() -> str:
    # Once per worker process: the code a process runs does not change under it.
    return code_fingerprint()


#: A Dask scheduler address, as :func:`compute_on_dask` connects to it: tcp, tls, ws, wss or
#: ucx with host:port, or an in-process inproc:// address (the [sweep] scheduler key and
#: ``slipoc solve --scheduler`` both check it).
SCHEDULER_ADDRESS = re.compile(
    r"(?:(?:tcp|tls|wss?|ucx)://(?:\[[0-9a-fA-F:.]+\]|[^\s:/\[\]]+):\d{1,5}|inproc://\S+)"
)
#: How the address is described in messages and docs.
SCHEDULER_FORM = (
    "a Dask scheduler address (tcp://host:port, tls://, ws://, wss://, ucx:// or inproc://)"
)


#: One chunk at a time in a worker process. The compiled simulators reuse per-process work
#: buffers and the controller caches hand out per-process objects, so two threads of one
#: worker computing rows at once give wrong rows (different apexes, false failures) without
#: an error; parallelism comes from worker processes (``dask worker --nthreads 1``).
_ONE_CHUNK_AT_A_TIME = threading.Lock()


def run_chunk_checked(run_chunk: Callable, row_fn: Callable, cases: dict, code: str) -> dict:
    """A chunk on a worker, after checking that the worker runs the driver's code; the
    chunks of one worker process run one after the other (:data:`_ONE_CHUNK_AT_A_TIME`)."""
    mine = _worker_code()
    if mine != code:
        raise CodeMismatchError(
            f"this Dask worker runs slipoc code {mine[:12]}, the driver {code[:12]}: "
            f"install the same version of slipoc on the cluster"
        )
    n = len(next(iter(cases.values())))
    with _ONE_CHUNK_AT_A_TIME:
        return run_chunk(row_fn, cases, 0, n)


def check_scheduler(scheduler: object) -> None:
    """Refuse a ``scheduler`` that is neither a Client nor an address (without connecting)."""
    try:
        from distributed import Client
    except ImportError:  # the extra is not installed
        raise InvalidParameterError(
            "scheduler",
            scheduler,
            "a Dask scheduler address with dask.distributed installed (pip install 'slipoc[dask]')",
        ) from None
    if not isinstance(scheduler, Client) and (
        not isinstance(scheduler, str) or "://" not in scheduler
    ):
        raise InvalidParameterError(
            "scheduler", scheduler, "an address like 'tcp://host:8786' or a distributed.Client"
        )


def client_for(scheduler: object) -> tuple[Any, bool]:  # (a Client: dask is an optional extra)
    """A ``distributed.Client`` for ``scheduler`` (an address or a Client) and whether we own it."""
    from distributed import Client

    check_scheduler(scheduler)
    if isinstance(scheduler, Client):
        return scheduler, False
    try:
        return Client(scheduler, timeout="10s"), True
    except (OSError, TimeoutError) as e:
        raise InvalidParameterError(
            "scheduler", scheduler, f"a reachable Dask scheduler ({type(e).__name__}: {e})"
        ) from None


def compute_on_dask(
    scheduler: object,
    run_chunk: Callable,
    row_fn: Callable,
    cases: dict[str, np.ndarray],
    bounds: list[tuple[int, int]],
    todo: list[int],
    done: Callable[[int, dict], None],
    name: Callable[[int], str],
    tag: str,
) -> None:
    """Run chunks ``todo`` as tasks on ``scheduler``; ``done(i, cols)`` commits each on the driver.

    Raises :class:`SweepIncompleteError` after the other chunks are committed if the
    cluster gave up on some.
    """
    from distributed import as_completed

    try:
        from distributed import KilledWorker
    except ImportError:  # older distributed
        from distributed.scheduler import KilledWorker

    client, owned = client_for(scheduler)
    code = code_fingerprint()
    futures = {}
    try:
        for i in todo:
            lo, hi = bounds[i]
            part = {k: v[lo:hi] for k, v in cases.items()}
            fut = client.submit(
                run_chunk_checked,
                run_chunk,
                row_fn,
                part,
                code,
                key=f"slipoc-sweep-{tag[:12]}-{name(i)}",
                pure=False,
            )
            futures[fut] = i
        lost: list[str] = []
        kept: set[int] = set()
        for fut in as_completed(futures):
            i = futures[fut]
            try:
                cols = fut.result()
            except KilledWorker as e:
                lost.append(name(i))
                warnings.warn(
                    f"sweep chunk {name(i)} (cases {bounds[i][0]} to {bounds[i][1] - 1}) "
                    f"was given up by the cluster ({e}); going on with the others",
                    ChunkLostWarning,
                    stacklevel=4,
                )
                continue
            fut.release()  # committed on the driver: the worker need not hold it any more
            if i in kept:  # first writer wins
                continue
            kept.add(i)
            done(i, cols)
        if lost:
            raise SweepIncompleteError(sorted(lost))
    except BaseException:
        client.cancel(list(futures))
        raise
    finally:
        if owned:
            client.close()


__all__ = ["CodeMismatchError", "SweepIncompleteError", "ChunkLostWarning", "compute_on_dask"]
