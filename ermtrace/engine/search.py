"""ERM's pair search spread over worker processes or a Dask cluster.

One ERM run evaluates the k(k-1)/2 pairs of its first round, then the new object's
pairs after each merge; every evaluation is independent of the others, and only the
choice of the next merge needs them all. :class:`PairWorkers` evaluates one round's
pairs on several workers and hands them back in order, so ``ermtrace/engine/erm.py``
makes the same choices as with one worker, bit for bit (each pair's numbers are a
deterministic function of its two objects' examples).

What is sent where:

- **Once per worker**: the learning sets of the whole log (encoded) and the learner,
  as one :class:`Shipment` (local processes: the pool's initializer; Dask: scattered
  with ``broadcast=True``, each task naming it by its future). A worker derives each
  slice's sets itself (``sets.upto(actions)``, the cut the analysis made) and keeps
  what it computes for the slice (each object's LOO vector and model) across rounds.
- **Per task**: the slice (its action count and examples per object, checked), n, the
  GLOO mode, a run of consecutive pairs (the objects they hold, each once with its
  original members, and each pair as two positions among them) and the ids of the
  current objects (the worker forgets the others).
- **Back**: the pairs' numbers as a few arrays (:class:`~ermtrace.engine.pairs.PairNumbers`:
  the nine ē's, ER, p-values, failed criterion; no error vectors unless the run keeps
  them), not one record per pair: the main process knows each pair's sides and makes a
  record only for the pairs that need one (``ermtrace/engine/erm.py``).

A round's pairs are cut into consecutive runs of about equal cost (merged examples),
a few per worker, so a slow run does not hold the others up; the runs come back in
order whatever worker took them.
"""

from __future__ import annotations

import itertools
import os
import pickle
import threading
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ermtrace.engine.gloo import KFoldCV, concat_rows
from ermtrace.engine.pairs import Block, PairBatch, PairEstimate, PairEstimator, PairNumbers
from ermtrace.learningsets import LearningSets

#: Consecutive runs of pairs per worker and round (balance against round trips).
RUNS_PER_WORKER = 4
#: Least cost of a run (merged examples, about 0.1 s of nbc's leave-one-out): a round
#: of small pairs goes to fewer runs, as a task's round trip (a few ms on Dask) would
#: cost more than the work.
MIN_RUN_COST = 20_000

TRANSFERS = 0
"""Shipments this process has received (unpickled): one per worker and analysis."""
_INSTALLED: dict[str, Shipment] = {}
_STATE: dict[str, _SliceState] = {}
_LOCK = threading.Lock()


class Shipment:
    """The learning sets and the learner of one analysis, as a worker receives them;
    unpickling one counts a transfer (:data:`TRANSFERS`)."""

    def __init__(self, token: str, sets: LearningSets, learner: Any) -> None:
        self.token = token
        self.sets = sets
        self.learner = learner

    def __getstate__(self) -> dict[str, Any]:
        return {"token": self.token, "sets": self.sets, "learner": self.learner}

    def __setstate__(self, state: dict[str, Any]) -> None:
        global TRANSFERS
        self.__dict__.update(state)
        with _LOCK:
            TRANSFERS += 1


@dataclass(frozen=True)
class Task:
    """One run of consecutive pairs of one round (module doc: what a task carries)."""

    token: str
    actions: int | None
    sizes: tuple[int, ...]
    n: int
    cv: KFoldCV | None
    keep_vectors: bool
    blocks: tuple[tuple[str, tuple[str, ...]], ...]
    """The objects the pairs hold: (id, original members), each once."""
    pairs: np.ndarray
    """(P, 2) positions in ``blocks`` of each pair's two sides, in order."""
    alive: frozenset[str]


class _SliceState:
    """A worker's estimator for one slice and the merged objects it has built."""

    def __init__(self, key: tuple[Any, ...], est: PairEstimator) -> None:
        self.key = key
        self.est = est
        self.blocks: dict[str, Block] = dict(est.originals)

    def block(self, block_id: str, members: tuple[str, ...]) -> Block:
        b = self.blocks.get(block_id)
        if b is not None and b.members == members:
            return b
        parts = [self.est.originals[m] for m in members]
        folds = None
        if self.est.cv is not None:
            folds = np.concatenate([p.folds for p in parts if p.folds is not None])
        b = Block(
            block_id,
            members,
            concat_rows([p.Z for p in parts]),
            np.concatenate([p.y for p in parts]),
            np.concatenate([p.yi for p in parts]),
            folds,
        )
        self.blocks[block_id] = b
        return b

    def forget_all_but(self, alive: frozenset[str]) -> None:
        """Drop what no later pair of the slice uses: merged-away objects and the
        cached errors of every model no longer current (an original's too)."""
        for block_id in [b for b in self.blocks if b not in alive]:
            if block_id in self.est.originals:
                self.est.forget(self.blocks[block_id])
            else:
                self.est.forget(self.blocks.pop(block_id))


def _install(shipment: Shipment) -> None:
    _INSTALLED[shipment.token] = shipment


def _initializer(token: str, payload: bytes) -> None:
    """A local worker's start: the analysis's sets, unpickled once."""
    _install(pickle.loads(payload))


@dataclass(frozen=True)
class Call:
    """A task of :meth:`PairWorkers.map`: ``fn(sets, learner, item)`` on a worker."""

    token: str
    fn: Callable[[LearningSets, Any, Any], Any]
    item: Any


def evaluate(shipment: Shipment | None, task: Task | Call) -> tuple[Any, int, int]:
    """Evaluate one task's pairs on this worker (or run a :class:`Call`): (estimates,
    pid, transfers so far)."""
    with _LOCK:
        if shipment is not None and task.token not in _INSTALLED:
            _install(shipment)
        source = _INSTALLED[task.token]
        if isinstance(task, Call):
            return task.fn(source.sets, source.learner, task.item), os.getpid(), TRANSFERS
        key = (task.token, task.actions, task.sizes, task.n, task.cv, task.keep_vectors)
        state = _STATE.get(task.token)
        if state is None or state.key != key:
            sets = source.sets if task.actions is None else source.sets.upto(task.actions)
            if tuple(len(s) for s in sets.sets) != task.sizes:
                raise RuntimeError("a worker's slice differs from the analysis's")
            est = PairEstimator(sets, source.learner, n=task.n, cv=task.cv)
            est.keep_vectors = task.keep_vectors
            state = _STATE[task.token] = _SliceState(key, est)
        state.forget_all_but(task.alive)
        blocks = [state.block(b, members) for b, members in task.blocks]
        pairs = [(blocks[x], blocks[z]) for x, z in task.pairs.tolist()]
        found = state.est.estimate_numbers(pairs)
        if not task.keep_vectors:
            found.vectors = None  # the per-pair path makes them anyway
    return found, os.getpid(), TRANSFERS


def _evaluate_local(task: Task | Call) -> tuple[Any, int, int]:
    return evaluate(None, task)


def runs(costs: Sequence[int], parts: int) -> list[tuple[int, int]]:
    """``[(start, end)]``: consecutive runs covering ``costs`` in order, about ``parts``
    of them of about equal total cost."""
    total = int(sum(costs))
    if not costs:
        return []
    parts = max(1, min(parts, len(costs), total // MIN_RUN_COST))
    out: list[tuple[int, int]] = []
    start, acc, goal = 0, 0, total / parts
    for k, c in enumerate(costs):
        acc += c
        if acc >= goal * (len(out) + 1) and len(out) < parts - 1:
            out.append((start, k + 1))
            start = k + 1
    out.append((start, len(costs)))
    return [r for r in out if r[0] < r[1]]


def distributed() -> Any:
    """Dask's ``distributed`` module, or an InputError saying which extra to install
    (Dask is optional: imported only when a scheduler is named)."""
    from ermtrace.errors import InputError

    try:
        import distributed as dask_distributed
    except ImportError:
        raise InputError(
            None,
            "--scheduler needs Dask distributed, an optional extra: "
            "pip install 'ermtrace[cluster]'",
        ) from None
    return dask_distributed


def dask_client(address: str) -> Any:
    """A client of the Dask scheduler at ``address``, or an InputError naming it."""
    from ermtrace.errors import InputError

    try:
        return distributed().Client(address, timeout=30, set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise InputError(None, f"cannot reach Dask scheduler {address}: {exc}") from None


class PairWorkers:
    """Evaluates ERM's rounds of pairs on several workers (module doc).

    Build with :meth:`local` (``jobs`` worker processes) or :meth:`dask` (a Dask
    scheduler's address) for the learning sets ``source`` of one analysis and its
    ``learner``; :meth:`searcher` gives what ``erm.merge(workers=...)`` calls for one
    slice's sets. Close it (or use it as a context manager) to stop its workers."""

    def __init__(
        self,
        submit: Callable[[Sequence[Task | Call]], Iterator[tuple[Any, int, int]]],
        source: LearningSets,
        workers: int,
        token: str,
        close: Callable[[], None],
        counts: Callable[[], dict[str, int]] | None = None,
    ) -> None:
        self._submit = submit
        self.source = source
        self.workers = workers
        self.token = token
        self._close = close
        self._counts = counts
        self.seen: dict[int, int] = {}
        """Worker pid -> shipments it had received, from each answer (tests, benches)."""
        self.tasks = 0

    @classmethod
    def local(cls, source: LearningSets, learner: Any, jobs: int) -> PairWorkers:
        """``jobs`` worker processes (spawned), each given the sets once at its start."""
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        token = _token()
        if _wants_encoded(learner):
            source.encode()  # the workers receive the encoded arrays, not the frames
        payload = pickle.dumps(Shipment(token, source, learner), protocol=pickle.HIGHEST_PROTOCOL)
        pool = ProcessPoolExecutor(
            max_workers=jobs,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_initializer,
            initargs=(token, payload),
        )
        del payload

        def submit(tasks: Sequence[Task | Call]) -> Iterator[tuple[Any, int, int]]:
            return pool.map(_evaluate_local, tasks)

        return cls(submit, source, jobs, token, lambda: pool.shutdown(cancel_futures=True))

    @classmethod
    def dask(cls, address: str, source: LearningSets, learner: Any) -> PairWorkers:
        """The workers of the Dask cluster at ``address``; the sets are scattered to
        every worker once (``broadcast=True``) and each task names them by their future."""
        client = dask_client(address)
        token = _token()
        if _wants_encoded(learner):
            source.encode()
        shipment = client.scatter(Shipment(token, source, learner), broadcast=True, hash=False)
        workers = max(1, len(client.scheduler_info()["workers"]))
        batch = itertools.count()

        def submit(tasks: Sequence[Task | Call]) -> Iterator[tuple[Any, int, int]]:
            b = next(batch)
            futures = [
                client.submit(
                    evaluate, shipment, t, pure=False, key=f"ermtrace-pairs-{token}-{b}-{k}"
                )
                for k, t in enumerate(tasks)
            ]
            for f in futures:  # in task order
                yield f.result()

        def close() -> None:
            client.run(_drop, token)
            client.close()

        def counts() -> dict[str, int]:
            return dict(client.run(_transfers))

        return cls(submit, source, workers, token, close, counts)

    def transfers(self) -> dict[str, int]:
        """Shipments each worker has received (Dask: asked of every worker; local:
        from the answers seen)."""
        if self._counts is not None:
            return self._counts()
        return {str(pid): n for pid, n in self.seen.items()}

    def searcher(
        self, sets: LearningSets, n: int, cv: KFoldCV | None, keep_vectors: bool
    ) -> Searcher:
        """What one ERM run on ``sets`` (the source or a cut of it) evaluates its rounds with."""
        actions = None if sets is self.source else sets.n_actions()
        return Searcher(self, actions, tuple(len(s) for s in sets.sets), n, cv, keep_vectors)

    def map(self, fn: Callable[[LearningSets, Any, Any], Any], items: Sequence[Any]) -> list[Any]:
        """``[fn(sets, learner, item) for item in items]`` on the workers (``fn`` a
        module-level function; ``sets`` the whole log's, shipped once), in order."""
        out = []
        for value, pid, transfers in self._submit([Call(self.token, fn, x) for x in items]):
            self.seen[pid] = transfers
            out.append(value)
        self.tasks += len(items)
        return out

    def close(self) -> None:
        self._close()

    def __enter__(self) -> PairWorkers:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@dataclass
class Searcher:
    """One ERM run's view of :class:`PairWorkers`: ``estimate_many`` as the
    ``PairEstimator``'s, the pairs evaluated on the workers."""

    workers: PairWorkers
    actions: int | None
    sizes: tuple[int, ...]
    n: int
    cv: KFoldCV | None
    keep_vectors: bool
    alive: frozenset[str] = frozenset()

    def estimate_many(self, pairs: Sequence[tuple[Block, Block]]) -> list[PairEstimate]:
        return self.estimate_batch(pairs).estimates()

    def estimate_batch(self, pairs: Sequence[tuple[Block, Block]]) -> PairBatch:
        """The pairs evaluated on the workers, as the ``PairEstimator``'s ``estimate_batch``."""
        if not pairs:
            return PairBatch.of_pairs(pairs, PairNumbers.blank(0))
        costs = [len(a) + len(b) for a, b in pairs]
        spans = runs(costs, self.workers.workers * RUNS_PER_WORKER)
        tasks = [self._task(pairs[lo:hi]) for lo, hi in spans]
        parts: list[PairNumbers] = []
        for found, pid, transfers in self.workers._submit(tasks):
            self.workers.seen[pid] = transfers
            parts.append(found)
        self.workers.tasks += len(tasks)
        return PairBatch.of_pairs(pairs, PairNumbers.join(parts))

    def _task(self, pairs: Sequence[tuple[Block, Block]]) -> Task:
        where: dict[int, int] = {}
        blocks: list[tuple[str, tuple[str, ...]]] = []
        positions: list[int] = []
        for pair in pairs:
            for b in pair:
                at = where.get(id(b))
                if at is None:
                    at = where[id(b)] = len(blocks)
                    blocks.append((b.id, b.members))
                positions.append(at)
        sides = np.array(positions, dtype=np.int32).reshape(-1, 2)
        return Task(
            self.workers.token,
            self.actions,
            self.sizes,
            self.n,
            self.cv,
            self.keep_vectors,
            tuple(blocks),
            sides,
            self.alive,
        )


def _token() -> str:
    return f"{os.getpid()}-{os.urandom(6).hex()}"


def _wants_encoded(learner: Any) -> bool:
    from ermtrace.learners.encoded import supports_encoded

    return supports_encoded(learner)


def _drop(token: str) -> None:
    with _LOCK:
        _INSTALLED.pop(token, None)
        _STATE.pop(token, None)


def _transfers() -> int:
    return TRANSFERS


__all__ = ["TRANSFERS", "Call", "PairWorkers", "Searcher", "Shipment", "Task", "evaluate", "runs"]
