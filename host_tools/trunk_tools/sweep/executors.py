"""Where the chunks of a sweep run: a local process pool (default: one process per core), a Dask
LocalCluster, or a Dask cluster at --scheduler tcp://HOST:PORT. Every engine runs
native.run_chunk(module_dir, points) and hands the result back to the main process, which alone
writes the database. Dask workers on other machines need the same build at the same path (a shared
checkout, or the same layout): the result says which binary each worker used.
"""
from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import sys
import threading
import time
from typing import Callable, Iterable, Iterator

from .grid import SweepError
from .native import run_chunk

# Where a secured cluster's certificates go in dask's configuration (~/.config/dask/*.yaml, or the
# DASK_DISTRIBUTED__COMM__TLS__* environment variables): README "Sweeps on a secured Dask cluster".
TLS_KEYS = ("distributed.comm.tls.ca-file", "distributed.comm.tls.client.cert", "distributed.comm.tls.client.key")
TLS_FIX = ("give the client its certificates in dask's configuration: distributed.comm.tls.ca-file, "
           "distributed.comm.tls.client.cert and distributed.comm.tls.client.key (e.g. "
           "DASK_DISTRIBUTED__COMM__TLS__CA_FILE=ca.pem ...; README: a secured Dask cluster)")


def tls_configured() -> bool:
    """Whether dask's configuration gives this client a CA and a certificate for TLS."""
    import dask.config
    return all(dask.config.get(k, None) for k in (TLS_KEYS[0], TLS_KEYS[1]))


def connect(scheduler: str):
    """A distributed Client of the scheduler, with the security dask's configuration gives; SweepError (one
    line) where TLS is required and the client has no certificates, or the connection fails."""
    from distributed import Client
    from distributed.security import Security
    if scheduler.startswith("tls://") and not tls_configured():
        raise SweepError(f"the scheduler {scheduler} requires TLS and this client has no certificates: {TLS_FIX}")
    try:
        return Client(scheduler, timeout="20s", security=Security() if scheduler.startswith("tls://") else None)
    except TypeError as e:  # dask's own words for missing certificates: "TLS expects a `ssl_context` ..."
        if "ssl_context" in str(e):
            raise SweepError(f"the scheduler {scheduler} requires TLS and this client has no certificates: "
                             f"{TLS_FIX}") from None
        raise
    except (OSError, ValueError) as e:
        hint = ("; a secured scheduler's address is tls://HOST:PORT, with certificates (README: a secured Dask "
                "cluster)" if scheduler.startswith("tcp://") else "")
        first = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise SweepError(f"cannot connect to the Dask scheduler {scheduler}: {first}{hint}") from None


def _exit_with_parent(parent_pid: int) -> None:
    """Pool workers end by themselves when the sweep's main process dies (SIGKILL included):
    without this a worker blocked on the task queue would outlive it."""
    def watch() -> None:
        while True:
            if os.getppid() != parent_pid:
                os._exit(0)
            time.sleep(0.5)
    threading.Thread(target=watch, daemon=True).start()


def _init_worker(parent_pid: int, mod_dir: str) -> None:
    _exit_with_parent(parent_pid)
    from .native import load
    load(mod_dir)  # import once, before the first chunk


class LocalPool:
    name = "process pool"

    def __init__(self, mod_dir: str, workers: int):
        self.workers = workers
        self.mod_dir = mod_dir
        ctx = multiprocessing.get_context("spawn")
        self._pool = cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_init_worker,
                                            initargs=(os.getpid(), mod_dir))

    def submit(self, points: list[dict]):
        return self._pool.submit(run_chunk, self.mod_dir, points)

    def submit_call(self, fn: Callable, *args):
        """Another worker entry than run_chunk (identification's replays): fn(*args) in a worker."""
        return self._pool.submit(fn, *args)

    def wait_first(self, futures: set) -> set:
        done, _ = cf.wait(futures, return_when=cf.FIRST_COMPLETED)
        return done

    def close(self, cancel: bool = False) -> None:
        self._pool.shutdown(wait=not cancel, cancel_futures=cancel)


class DaskPool:
    def __init__(self, mod_dir: str, workers: int, scheduler: str | None):
        import logging

        from distributed import Client, LocalCluster
        logging.getLogger("distributed").setLevel(logging.ERROR)
        self.mod_dir = mod_dir
        self._cluster = None
        if scheduler:
            self.name = f"Dask scheduler {scheduler}"
            self._client = connect(scheduler)
        else:
            self.name = "Dask LocalCluster"
            # The dashboard on Dask's usual port (another free one if taken), its address on stderr.
            self._cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                         dashboard_address=":8787", silence_logs=logging.ERROR)
            self._client = Client(self._cluster)
            print(f"Dask LocalCluster: {workers} worker(s), dashboard at {self._client.dashboard_link}",
                  file=sys.stderr, flush=True)
        info = self._client.scheduler_info()
        self.workers = max(1, sum(w.get("nthreads", 1) for w in info.get("workers", {}).values()))

    def submit(self, points: list[dict]):
        return self._client.submit(run_chunk, self.mod_dir, points, pure=False)

    def submit_call(self, fn: Callable, *args):
        """Another worker entry than run_chunk (identification's replays): fn(*args) on a worker."""
        return self._client.submit(fn, *args, pure=False)

    def wait_first(self, futures: set) -> set:
        from distributed import wait
        done, _ = wait(list(futures), return_when="FIRST_COMPLETED")
        return set(done)

    def close(self, cancel: bool = False) -> None:
        try:
            self._client.close()
        finally:
            if self._cluster is not None:
                self._cluster.close()


def make_pool(mod_dir: str, workers: int, scheduler: str | None = None, dask_local: bool = False):
    if scheduler or dask_local:
        return DaskPool(mod_dir, workers, scheduler)
    return LocalPool(mod_dir, workers)


def run_chunks(pool, chunks: Iterable[list[dict]], on_done: Callable[[list[dict], dict], None],
               prepare: Callable[[dict], dict] = lambda p: p, window: int | None = None) -> None:
    """Run every chunk (its points turned into the binding's format by `prepare`), keeping `window`
    in flight (default 2 per worker), calling on_done(chunk, payload) in the main process as each
    completes. An exception in a chunk or in on_done propagates (what is in flight is abandoned)."""
    window = window or 2 * pool.workers
    it: Iterator[list[dict]] = iter(chunks)
    inflight: dict = {}

    def fill() -> None:
        while len(inflight) < window:
            chunk = next(it, None)
            if chunk is None:
                return
            inflight[pool.submit([prepare(p) for p in chunk])] = chunk

    fill()
    while inflight:
        for f in pool.wait_first(set(inflight)):
            chunk = inflight.pop(f)
            on_done(chunk, f.result())
        fill()
