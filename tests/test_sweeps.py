"""The N sweep and the parallel map: same numbers locally, with joblib and on a Dask LocalCluster."""

import numpy as np
import pytest

from elmap_cvx.paper.parallel import parallel_map
from elmap_cvx.paper.sweeps import n_sweep


def _square(x):
    return x * x


def test_parallel_map_keeps_order_and_rejects_bad_jobs():
    assert parallel_map(_square, range(7), progress=False) == [x * x for x in range(7)]
    assert parallel_map(_square, range(7), jobs=2, progress=False) == [x * x for x in range(7)]
    with pytest.raises(ValueError, match="jobs"):
        parallel_map(_square, range(3), jobs=0)


def _blas_threads(_):
    from threadpoolctl import threadpool_info

    return [lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"]


def test_workers_pin_blas_to_one_thread_and_the_caller_keeps_its_setting():
    from threadpoolctl import threadpool_info

    before = [lib["num_threads"] for lib in threadpool_info()]
    for jobs in (1, 2):
        for threads in parallel_map(_blas_threads, range(5), jobs=jobs, progress=False):
            assert threads and all(t == 1 for t in threads)
    assert [lib["num_threads"] for lib in threadpool_info()] == before


def test_small_sweep_is_sensible_and_equal_with_two_jobs():
    a = n_sweep(["Angle", "Worm"], [1, 2, 10, 50], progress=False)
    b = n_sweep(["Angle", "Worm"], [1, 2, 10, 50], jobs=2, progress=False)
    np.testing.assert_array_equal(a.frechet, b.frechet)
    np.testing.assert_array_equal(a.iterations, b.iterations)
    assert a.frechet.shape == (2, 4)
    # more nodes fit the demonstration better (the trend of the paper's Fig. 7)
    assert np.all(a.frechet[:, -1] < a.frechet[:, 0])
    assert np.all(a.iterations[:, 1:] >= 1) and np.all(a.iterations[:, 0] == 0)


def test_dask_local_cluster_gives_the_same_results():
    import dask.distributed as distributed  # installed by make test (extra "distributed")

    local = n_sweep(["Angle"], [2, 20], progress=False)
    with (
        distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cluster,
        distributed.Client(cluster) as client,
    ):
        remote = n_sweep(["Angle"], [2, 20], scheduler=client, progress=False)
    np.testing.assert_array_equal(local.frechet, remote.frechet)
    np.testing.assert_array_equal(local.iterations, remote.iterations)
