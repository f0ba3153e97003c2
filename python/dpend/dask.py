"""`dpend.dask.map`: a `dpend.map` split into row shards over a Dask cluster.

Needs the `dask` extra (`pip install dpend[dask]`); dask is imported only
when `dpend.dask.map` is called, so `import dpend` works without it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from . import _native
from ._map import MapResult

__all__ = ["map"]

# Options that name the model: a Pendulum given as `pendulum` goes to the
# workers as these (floats travel exactly; the workers rebuild it bit for bit).
_MODEL_KEYS = ("model", "m1", "m2", "l1", "l2", "g", "c1", "c2", "i1", "i2")


def _shard(kind: str, x, y, options: dict[str, Any], k: int, n: int) -> np.ndarray:
    """One shard, on a worker: rows `shard_rows(ny, k - 1, n)` of the map
    (a pure function of its arguments, so Dask may run it again)."""
    return _native.map(kind, x, y, shard=(k, n), **options)["values"]


def _pendulum_options(p) -> dict[str, Any]:
    o: dict[str, Any] = {"model": p.kind, "m1": p.m1, "m2": p.m2, "l1": p.l1, "l2": p.l2, "g": p.g}
    if p.kind == "rigid":
        o.update(c1=p.c1, c2=p.c2, i1=p.i1, i2=p.i2)
    return o


def map(
    kind: str,
    x=("theta1", -3.14, 3.14, 512),
    y=("theta2", -3.14, 3.14, 512),
    *,
    client=None,
    shards: int | None = None,
    retries: int = 1,
    **options,
) -> MapResult:
    """`dpend.map` computed on a Dask cluster: the map's rows split into
    `shards` blocks (`dpend map --shard K/N`'s blocks: contiguous, the first
    ny % N one row longer), one task each, gathered and stacked. The result
    is bit for bit `dpend.map(kind, x, y, **options)`, `meta` included
    (its `npy_sha256` is the assembled array's).

    Args:
        kind, x, y, **options: as `dpend.map` (but `shard`).
        client: a `dask.distributed.Client` (default: the current one,
            `distributed.get_client()`).
        shards: the number of row blocks, 1..=ny (default: the cluster's
            worker threads, at most ny). Each task computes its rows with
            every core of its worker (the dpend engine is multithreaded), so
            one worker per machine with `threads_per_worker=1` suits it.
        retries: how often a shard whose task raised is run again (Dask's
            `retries`). A worker that dies mid-shard is not a failure of the
            task: the scheduler runs it again elsewhere, up to
            `distributed.scheduler.allowed-failures` (default 3) deaths. The
            tasks are pure (`pure=True`): a rerun gives the same bits.

    The arguments are checked here, before anything is submitted (the same
    ValueError/TypeError as `dpend.map`); a `config` file must be readable
    at the same path on the workers. Ctrl-C (KeyboardInterrupt) cancels the
    submitted shards.

    Returns:
        A dpend.MapResult, as `dpend.map`.

    Example:
        >>> from dask.distributed import Client, LocalCluster
        >>> client = Client(LocalCluster(n_workers=2, threads_per_worker=1))
        >>> r = dpend.dask.map("flip", x=("theta1", -3, 3, 256), y=("theta2", -3, 3, 256),
        ...                    t_end=10, client=client, shards=8)
        >>> r == dpend.map("flip", x=("theta1", -3, 3, 256), y=("theta2", -3, 3, 256), t_end=10)
        True
    """
    if "shard" in options:
        raise TypeError("`shard` does not apply to dpend.dask.map: it splits the map itself (set `shards`)")
    if "plan_only" in options:
        raise TypeError("dpend.dask.map() got an unexpected keyword argument 'plan_only'")
    # Check everything here (the whole map's size too), before any task runs.
    plan = _native.map(kind, x, y, plan_only=True, **options)
    full_shape = tuple(plan["full_shape"])
    ny = full_shape[0]
    try:
        from dask.distributed import get_client
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError(
            "dpend.dask.map needs dask.distributed: pip install 'dpend[dask]'"
        ) from e
    if client is None:
        try:
            client = get_client()
        except ValueError as e:
            raise ValueError(
                "`client`: no Dask client: pass client=dask.distributed.Client(...) or create one first"
            ) from e
    if shards is None:
        threads = sum(client.nthreads().values()) or 1
        shards = min(ny, threads)
    if isinstance(shards, bool) or not isinstance(shards, (int, np.integer)):
        raise TypeError(f"`shards` must be an integer, not {type(shards).__name__}")
    shards = int(shards)
    if not 1 <= shards <= ny:
        raise ValueError(f"`shards` = {shards}: must be in 1..={ny} (the map's rows)")
    if isinstance(retries, bool) or not isinstance(retries, (int, np.integer)) or retries < 0:
        raise ValueError(f"`retries` = {retries!r}: must be an integer >= 0")

    worker_options = dict(options)
    p = worker_options.pop("pendulum", None)
    if p is not None:
        worker_options.update(_pendulum_options(p))
    futures = [
        client.submit(_shard, kind, x, y, worker_options, k, shards, pure=True, retries=int(retries))
        for k in range(1, shards + 1)
    ]
    try:
        parts = client.gather(futures)
    except BaseException:
        client.cancel(futures)
        raise
    values = np.empty(full_shape, dtype=np.float64)
    q, r = divmod(ny, shards)
    start = 0
    for k, part in enumerate(parts):
        end = start + q + (1 if k < r else 0)
        expect = (end - start,) + full_shape[1:]
        if part.shape != expect or part.dtype != np.float64:
            raise RuntimeError(
                f"dpend internal error (please report it): shard {k + 1}/{shards} has shape "
                f"{part.shape} {part.dtype}, expected {expect} float64"
            )
        values[start:end] = part
        start = end
    meta = plan["meta"]
    meta["npy_sha256"] = _native.npy_sha256(values)
    return MapResult(values, plan["x"], plan["y"], meta)
