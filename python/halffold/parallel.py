"""Runs independent tasks in parallel, for ``halffold bench`` and ``halffold collect`` alike.

One job only: call ``fn(item)`` for each item, in this process, in a process pool of one-thread
workers (``--jobs``), or as Ray tasks, one CPU each (``--ray``), and hand the results back to the
driver, which writes them (records, HDF5) the same way whichever ran them. :func:`imap` picks the
way; Ray does its own scheduling and nothing here decides where a task runs. Without an address :func:`session` starts a
local Ray instance (``ray.init()``) and shuts it down afterwards; with one it joins that cluster
(``ray.init(address=...)``, e.g. ``auto`` or ``ray://head:10001``), whose nodes must have the same
``halffold`` installed. Ray is imported only here and only when used (``pip install halffold[ray]``).
"""

from __future__ import annotations

import multiprocessing
import os
import sys
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from typing import Any, TypeVar

__all__ = [
    "MISSING",
    "available",
    "add_argument",
    "check_installed",
    "one_thread",
    "session",
    "imap",
    "ray_imap_unordered",
    "ray_imap",
]

T = TypeVar("T")
R = TypeVar("R")

#: What ``--ray`` says when Ray is not installed.
MISSING = "Ray is not installed: pip install halffold[ray] (or pip install 'ray>=2.9')"


def available() -> str | None:
    """None if Ray can be imported, else why not (:data:`MISSING`)."""
    try:
        import ray  # noqa: F401
    except ImportError:
        return MISSING
    return None


def add_argument(parser: Any, help: str) -> None:
    """Adds ``--ray [ADDRESS]`` to a command: None when not given, ``""`` for a local instance."""
    parser.add_argument(
        "--ray", nargs="?", const="", default=None, metavar="ADDRESS", help=f"{help}; needs pip install halffold[ray]"
    )


def check_installed(command: str) -> bool:
    """False, having said why on stderr, when ``command --ray`` cannot run (Ray is missing)."""
    missing = available()
    if missing:
        print(f"{command}: --ray: {missing}", file=sys.stderr)
    return missing is None


def one_thread() -> None:
    """One core per worker (a Ray task, a process of the pool): the tasks themselves are the
    parallelism. Read by rayon and torch when they first start their thread pools in the worker."""
    os.environ["RAYON_NUM_THREADS"] = "1"
    os.environ["OMP_NUM_THREADS"] = "1"


def _call(fn: Callable[[Any], Any], item: Any) -> Any:
    one_thread()
    return fn(item)


@contextmanager
def session(address: str | None = None, num_cpus: int | None = None) -> Iterator[None]:
    """Ray for the duration of the block: joins ``address`` (or ``RAY_ADDRESS``), or starts a local
    instance with ``num_cpus`` CPUs (None: all cores); a Ray already initialised by the caller is
    used as is and left running."""
    import ray

    if ray.is_initialized():
        yield
        return
    if address or os.environ.get("RAY_ADDRESS"):  # Ray's own way to name a cluster counts as an address
        ray.init(address=address or None)
    else:
        ray.init(num_cpus=num_cpus, include_dashboard=False)
    try:
        yield
    finally:
        ray.shutdown()


def _submit(fn: Callable[[T], R], items: Iterable[T]) -> list[Any]:
    import ray

    remote = ray.remote(num_cpus=1, max_retries=0)(_call)
    return [remote.remote(fn, item) for item in items]


def ray_imap_unordered(fn: Callable[[T], R], items: Iterable[T]) -> Iterator[R]:
    """``fn(item)`` for each item as Ray tasks, yielded as they finish (inside :func:`session`).
    Tasks not yet finished are cancelled when the caller stops early (an error, Ctrl-C)."""
    import ray

    left = _submit(fn, items)
    try:
        while left:
            done, left = ray.wait(left, num_returns=1)
            yield ray.get(done[0])
    finally:
        for ref in left:
            ray.cancel(ref, force=True)


def ray_imap(fn: Callable[[T], R], items: Iterable[T]) -> Iterator[R]:
    """``fn(item)`` for each item as Ray tasks, yielded in the items' order (inside :func:`session`)."""
    import ray

    refs = _submit(fn, items)
    try:
        for i, ref in enumerate(refs):
            yield ray.get(ref)
            refs[i] = None  # the driver drops each result once handed over
    finally:
        for ref in refs:
            if ref is not None:
                ray.cancel(ref, force=True)


def imap(
    fn: Callable[[T], R], items: Iterable[T], *, jobs: int = 1, ray: str | None = None, ordered: bool = True
) -> Iterator[R]:
    """``fn(item)`` for each item: here (``jobs`` 1), in a spawn process pool of ``jobs`` one-thread
    workers, or as Ray tasks (``ray``: ``""`` for a local instance of ``jobs`` CPUs, all cores if
    ``jobs`` is 1, else a cluster address). Results come in the items' order, or as they finish
    when ``ordered`` is False. ``fn`` must be picklable (a module-level function) unless ``jobs`` is 1."""
    items = list(items)
    if not items:
        return
    if ray is not None:
        with session(ray or None, num_cpus=jobs if jobs > 1 else None):
            yield from (ray_imap if ordered else ray_imap_unordered)(fn, items)
    elif jobs <= 1:
        yield from map(fn, items)
    else:
        ctx = multiprocessing.get_context("spawn")  # no fork of a process holding rayon's threads
        with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, initializer=one_thread) as pool:
            futures = [pool.submit(fn, item) for item in items]
            for future in futures if ordered else as_completed(futures):
                yield future.result()
