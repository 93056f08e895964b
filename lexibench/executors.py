"""Executors: run work items (arm x episode key) serially or on a pool of worker processes.

Every worker builds its simulator and its policies once and then runs shards of the
plan. Only the driver (the caller iterating over :meth:`Executor.run`) writes records and
shows progress. A worker process that dies (a segfault in native code, the OOM killer)
costs only the episode it was running, recorded as ``worker_crashed``; the rest of its
shard goes back into the queue and a new worker takes over.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import multiprocessing.connection as mp_connection
import os
import time
import traceback
from typing import Any, Iterator, Sequence

from .errors import LexibenchError
from .interfaces import Policy, Simulator
from .plugins import Registry, get_registry
from .protocol import ArmConfig, RunConfig, WorkItem, make_shards
from .runner import run_episode


def build_policy(registry: Registry, arm: ArmConfig) -> Policy:
    """The policy of one arm: its backbone, wrapped (e.g. by LexiconVLA) when the arm says so."""
    policy = registry.build("backbone", arm.backbone, **arm.backbone_options)
    if arm.wrapper:
        planner = registry.build("planner", arm.planner, **arm.planner_options) if arm.planner else None
        wrapper = registry.build("wrapper", arm.wrapper)
        policy = wrapper.wrap(policy, planner, arm.wrapper_options)
        if not isinstance(policy, Policy):
            raise LexibenchError(f"wrapper {arm.wrapper!r} did not return a lexibench Policy")
    return policy


class EpisodeWorker:
    """A simulator and one policy per arm, built once, running any number of episodes."""

    def __init__(self, config: RunConfig, registry: Registry | None = None):
        registry = registry or get_registry()
        self.sim: Simulator = registry.build("simulator", config.simulator, **config.simulator_options)
        self.sim.check()
        self.tasks = {t.name: t for t in config.task_specs()}
        for task in self.tasks.values():
            self.sim.validate_task(task)
        self.policies = {arm.name: build_policy(registry, arm) for arm in config.arms}
        self.config = config

    def run(self, item: WorkItem) -> dict[str, Any]:
        """Run one work item and return its record."""
        return run_episode(self.sim, self.policies[item.arm], self.tasks[item.key.task], item.key,
                           self.config.env_seed(item.key), item.arm)

    def close(self) -> None:
        """Release the policies and the simulator; errors here cannot lose records any more."""
        for p in self.policies.values():
            with contextlib.suppress(Exception):
                p.close()
        with contextlib.suppress(Exception):
            self.sim.close()


class Executor:
    """Runs work items and yields one record per finished item, in completion order."""

    def run(self, config: RunConfig, items: Sequence[WorkItem]) -> Iterator[dict[str, Any]]:
        raise NotImplementedError


class SerialExecutor(Executor):
    """Everything in the driver process (fastest for one worker; easiest to debug)."""

    def __init__(self, registry: Registry | None = None):
        self.registry = registry

    def run(self, config: RunConfig, items: Sequence[WorkItem]) -> Iterator[dict[str, Any]]:
        if not items:
            return
        worker = EpisodeWorker(config, self.registry)
        try:
            for shard in make_shards(items, 1):
                for item in shard:
                    yield worker.run(item)
        finally:
            worker.close()


def _worker_main(wid: int, config: RunConfig, conn) -> None:
    """Body of a worker process: build once, then ask the driver for shards until told to stop.

    Messages go over a pipe with synchronous writes, so a record sent before a crash has
    reached the driver (a multiprocessing.Queue's feeder thread could still hold it).
    """
    try:
        worker = EpisodeWorker(config)
    except LexibenchError as exc:
        conn.send(("init_error", str(exc)))
        return
    except Exception as exc:
        conn.send(("init_error", f"{type(exc).__name__}: {exc}\n{traceback.format_exc()}"))
        return
    try:
        while True:
            conn.send(("idle", None))
            shard = conn.recv()
            if shard is None:
                break
            for item in shard:
                record = worker.run(item)
                record["worker"] = wid
                conn.send(("done", record))
    finally:
        worker.close()


@contextlib.contextmanager
def _thread_env(threads: int):
    """Limit BLAS/torch threads in spawned workers so N workers do not oversubscribe the cores."""
    names = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")
    old = {n: os.environ.get(n) for n in names}
    for n in names:
        os.environ.setdefault(n, str(threads))
    try:
        yield
    finally:
        for n, v in old.items():
            if v is None:
                os.environ.pop(n, None)
            else:
                os.environ[n] = v


class ProcessPoolExecutor(Executor):
    """N spawned worker processes pulling shuffled shards from a queue."""

    def __init__(self, workers: int, start_method: str = "spawn", poll_s: float = 0.2):
        if workers < 1:
            raise LexibenchError(f"--workers must be at least 1, got {workers}")
        self.workers = workers
        self.ctx = mp.get_context(start_method)
        self.poll_s = poll_s

    def run(self, config: RunConfig, items: Sequence[WorkItem]) -> Iterator[dict[str, Any]]:
        if not items:
            return
        # The driver hands each idle worker its next shard over the worker's own pipe, so it
        # always knows what a worker holds and can requeue it if the worker dies.
        pending = make_shards(items, self.workers)
        n = min(self.workers, len(pending))
        procs: dict[int, Any] = {}
        conns: dict[int, Any] = {}
        holding: dict[int, list[WorkItem]] = {}  # worker -> items of its shard not yet finished
        started: set[int] = set()  # workers that finished building
        remaining = len(items)
        next_wid = 0
        threads = max(1, (os.cpu_count() or 1) // n)

        def spawn() -> None:
            nonlocal next_wid
            parent, child = self.ctx.Pipe()
            with _thread_env(threads):
                p = self.ctx.Process(target=_worker_main, args=(next_wid, config, child), daemon=True)
                p.start()
            child.close()
            procs[next_wid], conns[next_wid] = p, parent
            next_wid += 1

        for _ in range(n):
            spawn()
        try:
            while remaining > 0:
                ready = set(mp_connection.wait(list(conns.values()), timeout=self.poll_s))
                for wid in list(conns):
                    conn = conns[wid]
                    if conn not in ready:
                        continue
                    try:
                        kind, payload = conn.recv()
                    except (EOFError, OSError):  # the worker died; everything it sent was read
                        procs[wid].join(timeout=5)
                        if wid not in started:  # dying while building would only repeat forever
                            raise LexibenchError(f"a worker process died while building the simulator and "
                                                 f"policies (exit code {procs[wid].exitcode})")
                        crashed = self._reclaim(config, wid, procs[wid], holding, pending)
                        del procs[wid], conns[wid]
                        if crashed is not None:
                            remaining -= 1
                            yield crashed
                        if remaining > 0 and len(procs) < n:
                            spawn()
                        continue
                    if kind == "init_error":
                        raise LexibenchError(payload.splitlines()[0] if payload else "a worker failed to start")
                    if kind == "idle":
                        started.add(wid)
                        shard = pending.pop(0) if pending else None
                        holding[wid] = list(shard or [])
                        conn.send(shard)
                    elif kind == "done":
                        held = holding.get(wid, [])
                        if held:
                            held.pop(0)
                        remaining -= 1
                        yield payload
        finally:
            for wid, p in procs.items():
                if p.is_alive():
                    with contextlib.suppress(Exception):
                        conns[wid].send(None)
            deadline = time.monotonic() + 10
            for p in procs.values():
                p.join(timeout=max(0.0, deadline - time.monotonic()))
                if p.is_alive():
                    p.terminate()
                    p.join(timeout=2)

    @staticmethod
    def _reclaim(config, wid, p, holding, pending):
        """A worker died: its in-flight episode becomes a crash record, the rest of its shard is requeued."""
        held = holding.pop(wid, [])
        if not held:
            return None
        item, rest = held[0], held[1:]
        if rest:
            pending.insert(0, rest)
        return {
            "arm": item.arm, "key": str(item.key), "task": item.key.task, "seed": item.key.seed,
            "episode": item.key.episode, "split": config.suite.task(item.key.task).split,
            "env_seed": config.env_seed(item.key), "success": False, "reason": "worker_crashed",
            "error": f"worker process exited with code {p.exitcode}", "keyframes": 0, "sim_steps": 0,
            "steps": [], "wall_time_s": 0.0, "policy_time_s": 0.0, "sim_time_s": 0.0, "worker": wid,
        }


def make_executor(workers: int) -> Executor:
    """Serial for one worker, a process pool otherwise."""
    return SerialExecutor() if workers == 1 else ProcessPoolExecutor(workers)
