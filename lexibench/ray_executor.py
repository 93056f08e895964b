"""Distributed execution on Ray (``--executor ray [--address ADDR]``; ``pip install lexibench[ray]``).

Each Ray actor builds its simulator and policies once (an :class:`EpisodeWorker`) and
runs the items of the shards the driver hands it, one call per episode, so records
stream back as episodes finish. The driver alone appends to ``episodes.jsonl`` and shows
progress: records, resume and tables are exactly those of the local executors.

An actor that is lost (its process killed, its node gone) loses nothing: the episode it
was running is retried on another actor (a record is only ever written once, by the
driver, when a result arrives), and the rest of its shard is handed on. An episode that
takes down ``max_retries + 1`` actors in a row is recorded as ``worker_crashed``, as the
local pool does at once. Ray's usage statistics are off unless the user turns them on.
The episode time limit (``--episode-timeout``) is armed in each actor as in a local
worker; an actor stuck in native code is not killed by the driver (the local pool's
backstop), Ray's own task cancellation would be the way to add it.
"""

from __future__ import annotations

import os
from typing import Any, Iterator, Sequence

from .errors import LexibenchError
from .executors import EpisodeWorker, Executor, crash_record
from .protocol import RunConfig, WorkItem, make_shards


def _import_ray():
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    try:
        import ray
    except ImportError:
        raise LexibenchError("--executor ray needs Ray: pip install 'lexibench[ray]'") from None
    return ray


class _Actor:
    """The body of a Ray actor: one EpisodeWorker for its whole life."""

    def __init__(self, config: RunConfig, worker_id: int, time_limit_s: float | None = None):
        self.worker_id = worker_id
        try:
            self.worker = EpisodeWorker(config, time_limit_s=time_limit_s)
            self.error = None
        except Exception as exc:  # reported by ready(), so the driver fails with one line
            self.worker = None
            self.error = str(exc) if isinstance(exc, LexibenchError) else f"{type(exc).__name__}: {exc}"

    def ready(self) -> tuple[int, str | None]:
        return os.getpid(), self.error

    def run(self, item: WorkItem) -> dict[str, Any]:
        record = self.worker.run(item)
        record["worker"] = self.worker_id
        return record

    def close(self) -> None:
        if self.worker is not None:
            self.worker.close()


class RayExecutor(Executor):
    """Episodes on Ray actors; a local cluster on loopback unless ``address`` is given."""

    def __init__(self, workers: int, address: str | None = None, num_cpus: float = 1.0, num_gpus: float = 0.0,
                 max_retries: int = 2, time_limit_s: float | None = None):
        if workers < 1:
            raise LexibenchError(f"--workers must be at least 1, got {workers}")
        if num_cpus <= 0 or num_gpus < 0:
            raise LexibenchError("--ray-num-cpus must be > 0 and --ray-num-gpus >= 0")
        self.workers, self.address, self.num_cpus, self.num_gpus = workers, address, num_cpus, num_gpus
        self.max_retries = max_retries
        self.time_limit_s = time_limit_s or None
        self.ray = _import_ray()
        self.actors: dict[int, Any] = {}
        self.pids: dict[int, int] = {}
        self._next = 0
        self._owns_cluster = False

    def _init(self) -> None:
        ray = self.ray
        if ray.is_initialized():
            return
        env_vars = {k: v for k, v in os.environ.items()
                    if k.startswith("LEXIBENCH_") or k in ("PYTHONPATH", "RAY_USAGE_STATS_ENABLED")}
        kwargs: dict[str, Any] = dict(include_dashboard=False, log_to_driver=False, configure_logging=False,
                                      runtime_env={"env_vars": env_vars})
        if self.address:
            kwargs["address"] = self.address
        else:
            # a private cluster for this run, on loopback only
            kwargs.update(num_cpus=max(1, int(round(self.workers * self.num_cpus))),
                          num_gpus=None if self.num_gpus else 0,
                          _node_ip_address="127.0.0.1", object_store_memory=200 * 1024 * 1024)
        try:
            ray.init(**kwargs)
        except Exception as exc:
            raise LexibenchError(f"cannot start or reach a Ray cluster ({self.address or 'local'}): "
                                 f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}") from None
        self._owns_cluster = True

    def _spawn(self) -> int:
        remote = self.ray.remote(num_cpus=self.num_cpus, num_gpus=self.num_gpus, max_restarts=0,
                                 max_task_retries=0)(_Actor)
        wid = self._next
        self._next += 1
        self.actors[wid] = remote.remote(self.config, wid, self.time_limit_s)
        return wid

    def _await_ready(self, wids: list[int]) -> None:
        for wid in wids:
            try:
                pid, error = self.ray.get(self.actors[wid].ready.remote())
            except self.ray.exceptions.RayActorError as exc:
                raise LexibenchError(f"a Ray worker died while building the simulator and policies: "
                                     f"{str(exc).splitlines()[0]}") from None
            if error:
                raise LexibenchError(error.splitlines()[0])
            self.pids[wid] = pid

    def start(self, config: RunConfig, n_items: int) -> None:
        self.config = config
        self._init()
        self.n = max(1, min(self.workers, n_items))
        self._await_ready([self._spawn() for _ in range(self.n)])

    def worker_pids(self) -> dict[int, int]:
        """Process id of each live actor (tests kill one to check that nothing is lost)."""
        return dict(self.pids)

    def run(self, items: Sequence[WorkItem]) -> Iterator[dict[str, Any]]:
        ray = self.ray
        pending = make_shards(items, self.workers)
        queue: dict[int, list[WorkItem]] = {wid: [] for wid in self.actors}  # items held by each actor
        in_flight: dict[Any, tuple[int, WorkItem]] = {}
        failures: dict[tuple[str, str], int] = {}
        remaining = len(items)

        def feed(wid: int) -> None:
            if not queue[wid] and pending:
                queue[wid] = list(pending.pop(0))
            if queue[wid]:
                item = queue[wid][0]
                in_flight[self.actors[wid].run.remote(item)] = (wid, item)

        for wid in list(self.actors):
            feed(wid)
        while remaining > 0:
            if not in_flight:  # every actor is idle but work is left: the requeued rest of a shard
                for wid in list(self.actors):
                    feed(wid)
                if not in_flight:
                    raise LexibenchError("the Ray executor has work left but no worker to run it")
            ready, _ = ray.wait(list(in_flight), num_returns=1)
            ref = ready[0]
            wid, item = in_flight.pop(ref)
            try:
                record = ray.get(ref)
            except ray.exceptions.RayActorError:
                # the actor is gone: hand its items on to a new actor; nothing was recorded for them
                held = queue.pop(wid)
                self.actors.pop(wid, None)
                self.pids.pop(wid, None)
                ident = (item.arm, str(item.key))
                failures[ident] = failures.get(ident, 0) + 1
                if failures[ident] > self.max_retries:
                    held = held[1:]
                    remaining -= 1
                    yield crash_record(self.config, item, wid, f"the episode took down {self.max_retries + 1} Ray workers")
                if held:
                    pending.insert(0, held)
                new = self._spawn()
                self._await_ready([new])
                queue[new] = []
                feed(new)
                continue
            queue[wid].pop(0)
            remaining -= 1
            yield record
            feed(wid)

    def shutdown(self) -> None:
        ray = self.ray
        for actor in self.actors.values():
            try:
                ray.get(actor.close.remote(), timeout=10)
            except Exception:
                pass
            try:
                ray.kill(actor)
            except Exception:
                pass
        self.actors.clear()
        self.pids.clear()
        if self._owns_cluster and ray.is_initialized():
            ray.shutdown()
            self._owns_cluster = False
