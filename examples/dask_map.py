"""A flip-time map on a Dask cluster, bit for bit the single-process map.

    .venv/bin/python examples/dask_map.py            # a LocalCluster of 2 worker processes

On a batch system, replace the LocalCluster by dask-jobqueue's, e.g.

    from dask_jobqueue import SLURMCluster
    cluster = SLURMCluster(cores=32, processes=1, memory="8GB", walltime="01:00:00")
    cluster.scale(jobs=16)            # 16 nodes, one worker each (dpend uses every core)

or dask-kubernetes' KubeCluster; the rest is unchanged. Each worker needs
the dpend package (`pip install './python[dask]'`).
"""

import sys
import time

import numpy as np
from dask.distributed import Client, LocalCluster

import dpend

N = int(sys.argv[1]) if len(sys.argv) > 1 else 96


def main() -> None:
    grid = dict(x=("theta1", -np.pi, np.pi, N), y=("theta2", -np.pi, np.pi, N), t_end=10.0, method="rk4", step=0.01)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True) as cluster, Client(cluster) as client:
        t = time.perf_counter()
        r = dpend.dask.map("flip", **grid, client=client, shards=8)
        dt = time.perf_counter() - t
    local = dpend.map("flip", **grid)
    assert r == local  # every bit, and the metadata
    flipped = np.mean(r.values < 10.0)
    print(f"{N} x {N} flip map on 2 Dask workers, 8 shards: {dt:.2f} s; "
          f"{flipped:.1%} of the starts flip within 10 s; identical to the local map: {r == local}")
    print("sha256 of the NPY:", r.meta["npy_sha256"])


if __name__ == "__main__":
    main()
