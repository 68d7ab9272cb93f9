"""Running many independent fits: in this process, on local cores (joblib) or on a Dask cluster.

``parallel_map(fn, items, jobs=1, scheduler=None)`` returns ``[fn(x) for x in items]`` in order, with a
progress bar. ``jobs > 1`` uses joblib's process pool on this machine; ``scheduler="tcp://host:8786"``
(or a ``dask.distributed.Client``) sends the same work to a Dask distributed cluster
(``pip install elmap_cvx[distributed]``). ``fn`` must be a module-level function (picklable), and each
item should be a small description of the work (a shape name and settings), not large arrays.
Worker processes pin BLAS to one thread, as the benchmarks do.
"""

from __future__ import annotations

from typing import Any, Callable, Iterable, Sequence

from tqdm import tqdm

from ..baselines.base import single_threaded_blas


def _one_thread(fn: Callable, item: Any) -> Any:
    """fn(item) with BLAS pinned to one thread (:func:`~elmap_cvx.baselines.base.single_threaded_blas`:
    one threadpoolctl controller per process, reused)."""
    with single_threaded_blas():
        return fn(item)


def _dask_map(fn: Callable, items: Sequence, scheduler: Any, desc: str, progress: bool) -> list:
    try:
        from dask.distributed import Client, as_completed
    except ImportError:
        raise ImportError("scheduler= needs dask.distributed: pip install 'elmap_cvx[distributed]'") from None
    own = not isinstance(scheduler, Client)
    client = Client(scheduler) if own else scheduler
    try:
        futures = client.map(_one_thread, [fn] * len(items), items, pure=False)
        index = {f.key: k for k, f in enumerate(futures)}
        results: list = [None] * len(items)
        for fut in tqdm(as_completed(futures), total=len(futures), desc=desc, disable=not progress):
            results[index[fut.key]] = fut.result()
        return results
    finally:
        if own:
            client.close()


def parallel_map(
    fn: Callable, items: Iterable, jobs: int = 1, scheduler: Any = None, desc: str = "fits", progress: bool = True
) -> list:
    """``[fn(x) for x in items]`` locally (``jobs`` processes) or on a Dask cluster (``scheduler``).

    Parameters
    ----------
    fn : callable
        A module-level (picklable) function of one item.
    items : iterable
        Small descriptions of the work (a shape name and settings), not large arrays.
    jobs : int
        Processes on this machine (1: in this process; -1: all cores).
    scheduler : str or dask.distributed.Client, optional
        A Dask scheduler address (``"tcp://host:8786"``) or client; needs ``elmap_cvx[distributed]``.
    desc : str
        Label of the progress bar.
    progress : bool
        Show the progress bar (tqdm).

    Returns
    -------
    list
        ``fn(x)`` for every item, in the order of ``items``.
    """
    items = list(items)
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs == 0 or jobs < -1:
        raise ValueError(f"jobs must be a positive integer or -1 (all cores), got {jobs!r}")
    if jobs != 1 or scheduler is not None:
        # compile the kernels here first: workers then load them from Numba's cache instead of each
        # compiling them at the same time in a fresh install (seconds each)
        from ..core import compiled

        compiled.warm_up()
    if scheduler is not None:
        return _dask_map(fn, items, scheduler, desc, progress)
    bar = tqdm(total=len(items), desc=desc, disable=not progress)
    if jobs == 1:
        out = []
        for x in items:
            out.append(_one_thread(fn, x))
            bar.update()
        bar.close()
        return out
    from joblib import Parallel, delayed

    out = []
    for r in Parallel(n_jobs=jobs, return_as="generator")(delayed(_one_thread)(fn, x) for x in items):
        out.append(r)
        bar.update()
    bar.close()
    return out
