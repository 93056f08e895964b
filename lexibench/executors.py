"""Executors: run work items (arm x episode key) serially or on a pool of worker processes.

Every worker builds its simulator and its policies once and then runs shards of the
plan. :meth:`Executor.start` builds everything before the driver writes anything, so a
bad option or a missing checkpoint fails with one line and leaves no run directory
behind. Only the driver (the caller iterating over :meth:`Executor.run`) writes records
and shows progress. A worker process that dies (a segfault in native code, the OOM
killer) costs nothing but time: a new worker takes its place, the rest of its shard goes to
another worker, and the episode it was running is tried again, alone, on a fresh worker, up
to :data:`CRASH_RETRIES` times; only an episode that keeps killing its workers is recorded
as ``worker_crashed``, and ``--resume`` runs those again.

An episode's wall clock is bounded by ``--episode-timeout`` (:data:`DEFAULT_EPISODE_TIMEOUT_S`):
the worker interrupts it (:func:`lexibench.runner.wall_clock_limit`) and records it as
``wall_timeout``. A pool worker that does not answer even then (stuck in native code) is
killed by the driver :func:`hang_grace_s` later; its episode is recorded as
``wall_timeout`` too (not tried again: a hang is rarely transient) and the rest of its
shard goes to a fresh worker.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import multiprocessing.connection as mp_connection
import os
import time
from typing import Any, Iterator, Sequence

from .errors import LexibenchError
from .interfaces import Policy, Simulator
from .limits import DEFAULT_EPISODE_TIMEOUT_S
from .plugins import Registry, get_registry
from .protocol import ArmConfig, RunConfig, WorkItem, make_shards
from .runner import run_episode, run_episode_batch
from .video import EpisodeRecorder, RecordedItem, finish_recording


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


def hang_grace_s(time_limit_s: float) -> float:
    """How long after an episode's limit the pool driver waits for a worker before killing it."""
    return max(5.0, 0.5 * time_limit_s)


class EpisodeWorker:
    """A simulator and one policy per arm, built once, running any number of episodes."""

    def __init__(self, config: RunConfig, registry: Registry | None = None, time_limit_s: float | None = None):
        from . import thirdparty

        registry = registry or get_registry()
        self.config = config
        self.time_limit_s = time_limit_s or None
        self.policies: dict[str, Policy] = {}
        self._log = thirdparty.capture()  # the run's third-party log (set by the driver), if any
        try:
            self.sim: Simulator = registry.build("simulator", config.simulator, **config.simulator_options)
            self.sim.check()
            self.tasks = {t.name: t for t in config.task_specs()}
            for task in self.tasks.values():
                self.sim.validate_task(task)
            spec = self.sim.spec()
            for arm in config.arms:
                self.policies[arm.name] = build_policy(registry, arm)
                self.policies[arm.name].bind_spec(spec)
            thirdparty.capture()  # again: handlers of the modules the simulator and policies imported
        except BaseException:
            self.close()
            raise

    def run(self, item: WorkItem) -> dict[str, Any]:
        """Run one work item and return its record (with its video, for a recorded item)."""
        recorder = EpisodeRecorder(item.fps) if isinstance(item, RecordedItem) else None
        record = run_episode(self.sim, self.policies[item.arm], self.tasks[item.key.task], item.key,
                             self.config.env_seed(item.key), item.arm, recorder=recorder,
                             time_limit_s=self.time_limit_s)
        if recorder is not None:
            finish_recording(recorder, item, record)
        return record

    def _capacity(self, item: WorkItem) -> int:
        if isinstance(item, RecordedItem):  # recorded episodes run alone: one scene, one video camera
            return 1
        policy = self.policies[item.arm]
        return self.sim.batch_capacity(self.tasks[item.key.task]) if policy.supports_batch else 1

    def run_many(self, items: Sequence[WorkItem]) -> Iterator[dict[str, Any]]:
        """Run items, side by side in batched scenes where the simulator and the policy can.

        Batching needs consecutive items of one arm and task, so a shard is grouped by
        (arm, task) first; records are the same as when run one by one.
        """
        if not any(self._capacity(it) > 1 for it in items):
            for item in items:
                yield self.run(item)
            return
        ordered = sorted(items, key=lambda it: (it.arm, it.key.task))
        i = 0
        while i < len(ordered):
            first = ordered[i]
            cap = self._capacity(first)
            j = i + 1
            while (j < len(ordered) and j - i < cap and self._capacity(ordered[j]) > 1
                   and (ordered[j].arm, ordered[j].key.task) == (first.arm, first.key.task)):
                j += 1
            group = ordered[i:j]
            if len(group) == 1:
                yield self.run(first)
            else:
                yield from run_episode_batch(self.sim, self.policies[first.arm], self.tasks[first.key.task],
                                             [it.key for it in group], [self.config.env_seed(it.key) for it in group],
                                             first.arm, time_limit_s=self.time_limit_s)
            i = j

    def close(self) -> None:
        """Release the policies and the simulator; errors here cannot lose records any more."""
        from . import thirdparty

        for p in self.policies.values():
            with contextlib.suppress(Exception):
                p.close()
        with contextlib.suppress(Exception):
            self.sim.close()
        thirdparty.release(getattr(self, "_log", None))


#: How often an episode whose worker died is tried again on a fresh worker before it is
#: recorded as ``worker_crashed`` (which ``--resume`` then runs again).
CRASH_RETRIES = 2


def crash_record(config: RunConfig, item: WorkItem, worker: int, error: str, attempts: int = 1,
                 reason: str = "worker_crashed") -> dict[str, Any]:
    """The record of an episode whose worker died under it (reason ``worker_crashed``, or
    ``wall_timeout`` for one the driver killed as hung), with the fields every record has
    (instruction and variation as the episode would have had)."""
    from .protocol import variation_index

    task = config.suite.task(item.key.task)
    env_seed = config.env_seed(item.key)
    variation = variation_index(env_seed, 1 + len(task.variations))
    return {
        "arm": item.arm, "key": str(item.key), "task": item.key.task, "seed": item.key.seed,
        "episode": item.key.episode, "split": task.split, "env_seed": env_seed, "variation": variation,
        "instruction": task.instruction_for(variation), "success": False, "reason": reason,
        "error": error, "attempts": int(attempts), "keyframes": 0, "sim_steps": 0, "steps": [],
        "wall_time_s": 0.0, "policy_time_s": 0.0, "sim_time_s": 0.0, "worker": worker,
    }


class Executor:
    """Builds workers (:meth:`start`), runs items (:meth:`run`), releases them (:meth:`shutdown`)."""

    #: each episode's wall-clock limit in seconds (None: none), noted in the run's manifest
    time_limit_s: float | None = None

    def start(self, config: RunConfig, n_items: int) -> None:
        """Build every worker; raise :class:`LexibenchError` if one cannot be built."""
        raise NotImplementedError

    def run(self, items: Sequence[WorkItem]) -> Iterator[dict[str, Any]]:
        """Yield one record per item, in completion order."""
        raise NotImplementedError

    def shutdown(self) -> None:
        """Stop the workers and release their resources."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.shutdown()
        return False


class SerialExecutor(Executor):
    """Everything in the driver process (fastest for one worker; easiest to debug)."""

    def __init__(self, registry: Registry | None = None, time_limit_s: float | None = DEFAULT_EPISODE_TIMEOUT_S):
        self.registry = registry
        self.time_limit_s = time_limit_s or None
        self.worker: EpisodeWorker | None = None

    def start(self, config: RunConfig, n_items: int) -> None:
        self.worker = EpisodeWorker(config, self.registry, self.time_limit_s)

    def run(self, items: Sequence[WorkItem]) -> Iterator[dict[str, Any]]:
        for shard in make_shards(items, 1):
            yield from self.worker.run_many(shard)

    def shutdown(self) -> None:
        if self.worker is not None:
            self.worker.close()
            self.worker = None


def _worker_main(wid: int, config: RunConfig, conn, time_limit_s: float | None = None) -> None:
    """Body of a worker process: build once, then ask the driver for shards until told to stop.

    Messages go over a pipe with synchronous writes, so a record sent before a crash has
    reached the driver (a multiprocessing.Queue's feeder thread could still hold it).
    """
    try:
        worker = EpisodeWorker(config, time_limit_s=time_limit_s)
    except Exception as exc:
        conn.send(("init_error", str(exc) if isinstance(exc, LexibenchError) else f"{type(exc).__name__}: {exc}"))
        return
    try:
        while True:
            conn.send(("idle", None))
            shard = conn.recv()
            if shard is None:
                break
            for record in worker.run_many(shard):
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


#: Fresh workers tried in place of a lost one before the run gives up.
REPLACEMENT_TRIES = 3


class _WorkerDied(LexibenchError):
    """A worker process ended before it was ready (killed, out of memory)."""

    exit_code = 1  # not the user's input


class ProcessPoolExecutor(Executor):
    """N spawned worker processes; the driver hands each idle worker its next shard.

    Each worker has its own pipe, so the driver always knows which items a worker holds
    and can give them to another worker if it dies.
    """

    def __init__(self, workers: int, start_method: str = "spawn", poll_s: float = 0.5,
                 time_limit_s: float | None = DEFAULT_EPISODE_TIMEOUT_S):
        if workers < 1:
            raise LexibenchError(f"--workers must be at least 1, got {workers}")
        self.workers = workers
        self.time_limit_s = time_limit_s or None
        self.since: dict[int, float] = {}  # worker -> when it last started work or finished an episode
        self.ctx = mp.get_context(start_method)
        self.poll_s = poll_s
        self.procs: dict[int, Any] = {}
        self.conns: dict[int, Any] = {}
        self.idle: list[int] = []
        self._next_wid = 0
        self.crashes: dict[tuple[str, str], int] = {}  # (arm, key) -> workers it took down

    def _spawn(self) -> int:
        parent, child = self.ctx.Pipe()
        threads = max(1, (os.cpu_count() or 1) // self.n)
        with _thread_env(threads):
            p = self.ctx.Process(target=_worker_main, args=(self._next_wid, self.config, child, self.time_limit_s),
                                 daemon=True)
            p.start()
        child.close()
        wid = self._next_wid
        self.procs[wid], self.conns[wid] = p, parent
        self._next_wid += 1
        return wid

    def _await_ready(self, wid: int) -> None:
        """Wait until worker ``wid`` has built everything; its failure is the run's failure."""
        try:
            kind, payload = self.conns[wid].recv()
        except (EOFError, OSError):
            self.procs[wid].join(timeout=5)
            raise _WorkerDied(f"a worker process died while building the simulator and policies "
                              f"(exit code {self.procs[wid].exitcode})") from None
        if kind == "init_error":
            raise LexibenchError(payload.splitlines()[0] if payload else "a worker failed to start")
        self.idle.append(wid)

    def start(self, config: RunConfig, n_items: int) -> None:
        self.config = config
        self.n = max(1, min(self.workers, n_items))
        for _ in range(self.n):
            self._spawn()
        for wid in list(self.procs):
            self._await_ready(wid)

    def run(self, items: Sequence[WorkItem]) -> Iterator[dict[str, Any]]:
        pending = make_shards(items, self.workers)
        holding: dict[int, list[WorkItem]] = {}  # worker -> items of its shard not yet finished
        remaining = len(items)

        def dispatch(wid: int) -> None:
            shard = pending.pop(0) if pending else None
            holding[wid] = list(shard or [])
            self.since[wid] = time.monotonic()
            if shard is not None:
                self.conns[wid].send(shard)
            else:
                self.idle.append(wid)

        for wid in self.idle[:]:
            self.idle.remove(wid)
            dispatch(wid)
        while remaining > 0:
            busy = [c for w, c in self.conns.items() if w not in self.idle]
            for conn in mp_connection.wait(busy, timeout=self.poll_s):
                wid = next(w for w, c in self.conns.items() if c is conn)
                try:
                    kind, payload = conn.recv()
                except (EOFError, OSError):  # the worker died; everything it sent has been read
                    crashed = self._reclaim(wid, holding, pending)
                    if crashed is not None:
                        remaining -= 1
                        yield crashed
                    if remaining > 0:
                        self._replace(dispatch)
                    continue
                if kind == "idle":
                    dispatch(wid)
                elif kind == "done":
                    held = holding.get(wid, [])
                    ident = (payload["arm"], payload["key"])
                    for k, it in enumerate(held):  # batched shards finish out of shard order
                        if (it.arm, str(it.key)) == ident:
                            del held[k]
                            break
                    self.since[wid] = time.monotonic()
                    remaining -= 1
                    yield payload
            for wid in self._hung(holding):  # no answer long past the episode limit: killed
                record = self._reclaim(wid, holding, pending, hung=True)
                if record is not None:
                    remaining -= 1
                    yield record
                if remaining > 0:
                    self._replace(dispatch)
            # a worker left idle for lack of work picks up shards requeued after a crash
            while pending and self.idle:
                dispatch(self.idle.pop(0))

    def _replace(self, dispatch) -> None:
        """A fresh worker in place of a lost one, handed the next shard. A replacement that dies
        while starting (killed like the one it replaces) is replaced again, up to
        :data:`REPLACEMENT_TRIES` times; a worker that reports a build error fails the run."""
        for attempt in range(REPLACEMENT_TRIES):
            new = self._spawn()
            try:
                self._await_ready(new)
            except _WorkerDied:
                self.procs.pop(new, None)
                self.conns.pop(new).close()
                if attempt == REPLACEMENT_TRIES - 1:
                    raise
                continue
            self.idle.remove(new)
            dispatch(new)
            return

    def _hung(self, holding: dict[int, list[WorkItem]]) -> list[int]:
        """Workers holding an episode that have not answered for the limit plus its grace."""
        if not self.time_limit_s:
            return []
        limit = self.time_limit_s + hang_grace_s(self.time_limit_s)
        now = time.monotonic()
        return [w for w in list(self.procs) if w not in self.idle and holding.get(w)
                and now - self.since.get(w, now) > limit]

    def _reclaim(self, wid: int, holding: dict[int, list[WorkItem]], pending: list,
                 hung: bool = False) -> dict[str, Any] | None:
        """A worker died (or hung and is killed now): its in-flight episode becomes a crash
        (or ``wall_timeout``) record, the rest of its shard is requeued."""
        p = self.procs.pop(wid)
        if hung:
            p.kill()
        self.conns.pop(wid).close()
        p.join(timeout=5)
        self.since.pop(wid, None)
        held = holding.pop(wid, [])
        if not held:
            return None
        item, rest = held[0], held[1:]
        if hung:
            if rest:
                pending.insert(0, rest)
            waited = self.time_limit_s + hang_grace_s(self.time_limit_s)
            return crash_record(self.config, item, wid, f"the worker did not answer for {waited:g} s "
                                f"(episode limit {self.time_limit_s:g} s) and was killed", reason="wall_timeout")
        ident = (item.arm, str(item.key))
        self.crashes[ident] = self.crashes.get(ident, 0) + 1
        if self.crashes[ident] <= CRASH_RETRIES:  # tried again on a fresh worker, alone
            if rest:
                pending.insert(0, rest)
            pending.insert(0, [item])
            return None
        if rest:
            pending.insert(0, rest)
        return crash_record(self.config, item, wid, f"worker process exited with code {p.exitcode}",
                            attempts=self.crashes[ident])

    def shutdown(self) -> None:
        for wid, p in self.procs.items():
            if p.is_alive():
                with contextlib.suppress(Exception):
                    self.conns[wid].send(None)
        deadline = time.monotonic() + 10
        for p in self.procs.values():
            p.join(timeout=max(0.0, deadline - time.monotonic()))
            if p.is_alive():
                p.terminate()
                p.join(timeout=2)
        for c in self.conns.values():
            with contextlib.suppress(Exception):
                c.close()
        self.procs.clear()
        self.conns.clear()
        self.idle.clear()


#: Memory budgeted per episode worker (a simulator, its renderer and a policy; measured
#: resident sizes of a ManiSkill worker with a trained backbone are 1.2-1.8 GiB).
WORKER_MEMORY_GIB = 2.0


def auto_workers() -> int:
    """Worker processes this machine can run: its usable cores, capped by the available
    memory at :data:`WORKER_MEMORY_GIB` each (``$LEXIBENCH_WORKERS`` overrides)."""
    import os

    env = os.environ.get("LEXIBENCH_WORKERS", "auto").strip().lower()
    if env != "auto":
        try:
            n = int(env)
        except ValueError:
            raise LexibenchError(f"LEXIBENCH_WORKERS must be a positive integer or auto, not {env!r}") from None
        if n < 1:
            raise LexibenchError(f"LEXIBENCH_WORKERS must be a positive integer or auto, not {env!r}")
        return n
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cores = os.cpu_count() or 1
    try:
        with open("/proc/meminfo") as f:
            avail_kib = next(int(line.split()[1]) for line in f if line.startswith("MemAvailable:"))
        by_memory = int(avail_kib / 2**20 // WORKER_MEMORY_GIB)
    except (OSError, StopIteration, ValueError):
        by_memory = cores
    return max(1, min(cores, by_memory))


def parse_workers(value: str | int | None) -> int:
    """``--workers``: a positive integer, or ``auto`` (:func:`auto_workers`)."""
    if value is None or str(value).strip().lower() == "auto":
        return auto_workers()
    try:
        n = int(value)
    except (TypeError, ValueError):
        raise LexibenchError(f"--workers must be a positive integer or auto, not {value!r}") from None
    if n < 1:
        raise LexibenchError(f"--workers must be a positive integer or auto, not {value!r}")
    return n


def make_executor(workers: int, kind: str = "local", address: str | None = None, num_cpus: float = 1.0,
                  num_gpus: float = 0.0, time_limit_s: float | None = DEFAULT_EPISODE_TIMEOUT_S) -> Executor:
    """``local``: serial for one worker, a process pool otherwise; ``ray``: Ray actors.

    ``time_limit_s`` is each episode's wall-clock limit (``None`` or 0: none).
    """
    if kind == "ray":
        from .ray_executor import RayExecutor

        return RayExecutor(workers, address=address, num_cpus=num_cpus, num_gpus=num_gpus,
                           time_limit_s=time_limit_s)
    if kind != "local":
        raise LexibenchError(f"unknown executor {kind!r} (local, ray)")
    if address:
        raise LexibenchError("--address is only used with --executor ray")
    if workers == 1:
        return SerialExecutor(time_limit_s=time_limit_s)
    return ProcessPoolExecutor(workers, time_limit_s=time_limit_s)
