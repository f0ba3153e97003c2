"""dpend.dask.map on a real two-process Dask cluster: bit for bit the
single-process dpend.map, also when a worker process dies mid-shard."""

from __future__ import annotations

import os
import signal
import sys
import threading
import time

import numpy as np
import pytest

import dpend

distributed = pytest.importorskip("dask.distributed")
cloudpickle = pytest.importorskip("cloudpickle")

# The worker plugin below travels by value (the workers need not import this file).
cloudpickle.register_pickle_by_value(sys.modules[__name__])


@pytest.fixture(scope="module")
def client():
    import dask

    # A task survives this many deaths of the worker running it (Dask's
    # default, pinned here against a site configuration): one kill is retried.
    with dask.config.set({"distributed.scheduler.allowed-failures": 3}), distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        # Workers find dpend through PYTHONPATH, as this process does.
        env={"PYTHONPATH": os.environ.get("PYTHONPATH", "")},
    ) as cluster, distributed.Client(cluster) as c:
        yield c


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.dtype == b.dtype == np.float64 and a.shape == b.shape and a.tobytes() == b.tobytes()


@pytest.mark.parametrize(
    "kind,x,y,kw,shards",
    [
        ("flip", ("theta1", -3.0, 3.0, 10), ("theta2", -3.0, 3.0, 7), dict(t_end=2.0), 3),
        ("final", ("theta1", -1.0, 2.0, 5), ("g", 1.0, 20.0, 9), dict(t_end=1.0, theta2=0.5), 4),
        ("ftle", ("theta1", -3.0, 3.0, 6), ("theta2", -3.0, 3.0, 5), dict(t_end=1.0, method="dopri5"), 5),
        ("poincare", ("theta1", -1.0, 1.0, 4), ("omega1", -2.0, 2.0, 5), dict(energy=-5.0, crossings=5, t_end=10.0), 2),
    ],
)
def test_dask_map_is_the_local_map_bit_for_bit(client, kind, x, y, kw, shards):
    local = dpend.map(kind, x=x, y=y, **kw)
    r = dpend.dask.map(kind, x=x, y=y, client=client, shards=shards, **kw)
    assert isinstance(r, dpend.MapResult)
    assert same_bits(r.values, local.values)
    assert same_bits(r.x, local.x) and same_bits(r.y, local.y)
    assert r.meta == local.meta  # npy_sha256 included: the assembled array's
    assert r == local


def test_default_shards_and_a_pendulum_object(client):
    p = dpend.Pendulum.rigid(m1=1.5, m2=0.7, l1=1.2, l2=0.9, c1=0.5, c2=0.4, i1=0.1, i2=0.05)
    kw = dict(x=("theta1", -3.0, 3.0, 8), y=("theta2", -3.0, 3.0, 6), t_end=1.0, pendulum=p)
    assert dpend.dask.map("energy-error", client=client, **kw) == dpend.map("energy-error", **kw)
    # Without client=, the current client.
    assert dpend.dask.map("energy-error", shards=6, **kw) == dpend.map("energy-error", **kw)


@pytest.mark.parametrize(
    "kw,exc,words",
    [
        (dict(shards=0), ValueError, ["`shards`", "1..=6"]),
        (dict(shards=7), ValueError, ["`shards`", "1..=6"]),
        (dict(shards=2.0), TypeError, ["`shards`"]),
        (dict(shard=(1, 2)), TypeError, ["`shard`", "shards"]),
        (dict(retries=-1), ValueError, ["`retries`"]),
        (dict(t_end=-1.0), ValueError, ["t_end"]),
        (dict(energy=1.0), ValueError, ["energy"]),
    ],
)
def test_bad_arguments_are_refused_before_submitting(client, kw, exc, words):
    # The keys before (an earlier test's results may still be being
    # released, so the set can shrink, but it must not grow).
    before = set(client.who_has())
    with pytest.raises(exc) as e:
        dpend.dask.map("flip", x=("theta1", -3, 3, 4), y=("theta2", -3, 3, 6), client=client, **kw)
    for w in words:
        assert w in str(e.value), f"{w!r} not in {e.value!s}"
    assert set(client.who_has()) <= before


def test_the_whole_map_must_fit_in_memory(client):
    with pytest.raises(ValueError, match="GiB"):
        dpend.dask.map("final", x=("theta1", -3, 3, 8192), y=("theta2", -3, 3, 8192), client=client, shards=64)


class KillOnce(distributed.WorkerPlugin):
    """Kill this worker's process `delay` s after it starts a shard, once
    in the cluster (the marker file): the shard dies mid-computation."""

    def __init__(self, marker: str, delay: float):
        self.marker, self.delay = marker, delay

    def setup(self, worker):
        self.worker = worker

    def transition(self, key, start, finish, **kwargs):
        if finish != "executing" or "_shard" not in str(key):
            return
        try:
            fd = os.open(self.marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            return

        def kill():
            ts = self.worker.state.tasks.get(key)
            still = ts is not None and ts.state == "executing"
            os.write(fd, f"{key} executing={still} pid={os.getpid()}".encode())
            os.close(fd)
            os.kill(os.getpid(), signal.SIGKILL)

        threading.Timer(self.delay, kill).start()


def test_a_worker_dying_mid_shard_changes_nothing(client, tmp_path):
    x, y = ("theta1", -3.0, 3.0, 24), ("theta2", -3.0, 3.0, 24)
    shards = 4
    # A shard long enough (about 1 s) that the kill at 0.2 s lands inside it.
    t_end = 1.0
    while True:
        start = time.perf_counter()
        local = dpend.map("ftle", x=x, y=y, t_end=t_end)
        per_shard = (time.perf_counter() - start) / shards
        if per_shard > 0.6:
            break
        t_end *= min(8.0, 1.2 / max(per_shard, 1e-3))
    marker = tmp_path / "killed"
    workers_before = set(client.scheduler_info()["workers"])
    name = "dpend-kill-once"
    client.register_plugin(KillOnce(str(marker), delay=0.2), name=name)
    try:
        r = dpend.dask.map("ftle", x=x, y=y, t_end=t_end, client=client, shards=shards)
    finally:
        client.unregister_worker_plugin(name)
    note = marker.read_text()
    assert "executing=True" in note, f"the worker was not killed mid-shard: {note!r}"
    # The killed worker is gone (its nanny started a new one at a new address).
    client.wait_for_workers(2, timeout=60)
    workers_after = set(client.scheduler_info()["workers"])
    assert workers_after != workers_before
    assert same_bits(r.values, local.values)
    assert r == local


def test_import_dpend_does_not_import_dask():
    import subprocess

    code = "import sys, dpend; assert 'dask' not in sys.modules, 'dask imported'; assert callable(dpend.dask.map)"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=dict(os.environ))
    assert r.returncode == 0, r.stderr
