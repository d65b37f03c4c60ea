"""How the Monte Carlo domain check is split into tasks and where the tasks run.

The work is cut into :class:`Block` tasks: a block of samples of one policy, drawn from a
random stream seeded from ``(seed, policy id, block index)`` alone. A block's result therefore
depends on nothing but its own fields: not on how many workers there are, the order the
blocks finish in, which other policies are checked, or whether a worker died and the block
was run again. An engine takes tasks at any time (:meth:`Engine.submit`) and yields each
``(task, result)`` as it finishes (:meth:`Engine.completed`), so a caller can submit more
work, such as one policy's next look, while other tasks still run:

- :class:`InProcessEngine` (the default) runs them one after the other in this process; it
  does not import dask.
- :class:`DaskEngine` runs them on a ``dask.distributed`` cluster: a ``LocalCluster`` of N
  worker processes (``--workers N``) or an existing cluster (``--scheduler ADDR``). Tasks are
  pure functions of their inputs, so when a worker dies the scheduler reruns its tasks
  elsewhere and the results are the same. ``distributed`` is imported only here, when a
  cluster is asked for (the ``cluster`` extra).
"""

from __future__ import annotations

import asyncio
import hashlib
import itertools
import logging
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from types import TracebackType
from typing import Any, Protocol, TypeVar

import numpy as np

from ballbotnav.dynamics.params import RobotParams
from ballbotnav.errors import BallbotnavError
from ballbotnav.execution.executor import ExecutionOptions
from ballbotnav.geometry.domains import Domain
from ballbotnav.planning.store import ResultStore

__all__ = [
    "BLOCK_SIZE",
    "Block",
    "BlockResult",
    "DaskEngine",
    "Engine",
    "InProcessEngine",
    "ResultStore",
    "block_bounds",
]

log = logging.getLogger(__name__)

BLOCK_SIZE = 400
"""Most samples per task. Blocks are also cut at every look of the sequential rule (100, 200,
400, 800, ...), so a look's new samples run as one ``execute`` batch where they fit: the
executor's per-step overhead is shared by the whole batch (200 samples of a paper policy run
in about 0.6 of the time as one batch as in blocks of 50), while a 2000-sample check of one
policy still makes several tasks for the workers to share."""

T = TypeVar("T")
R = TypeVar("R")


def _policy_key(policy_id: str) -> int:
    """A stable 64-bit integer from a policy id (Python's ``hash`` of a str is salted)."""
    return int.from_bytes(hashlib.sha256(policy_id.encode("utf-8")).digest()[:8], "little")


@dataclass(frozen=True, eq=False)
class Block:
    """One task: ``count`` samples of ``domain``'s policy, block ``index`` of its stream.

    Attributes
    ----------
    domain : Domain
        The policy's domain (its resolved fields decide the result).
    index : int
        Which block of the policy's samples (0, 1, ...).
    count : int
        Samples in the block.
    seed : int
        The run's seed.
    lean : tuple of float or None
        Half-widths ``(lean [rad], lean rate [rad/s])`` of the uniform box the body's lean
        and lean rate are drawn from, per axis; None: upright and not rotating.
    params : RobotParams
    options : ExecutionOptions
    """

    domain: Domain
    index: int
    count: int
    seed: int
    lean: tuple[float, float] | None
    params: RobotParams
    options: ExecutionOptions

    def rng(self) -> np.random.Generator:
        """The block's own stream, seeded from ``(seed, policy id, block index)``."""
        return np.random.default_rng([self.seed % 2**64, _policy_key(self.domain.id), self.index])

    def key_fields(self) -> dict[str, Any]:
        """Everything that decides the block's result (for the cache key)."""
        d = self.domain
        return {
            "policy": {
                "id": d.id,
                "kind": d.kind,
                "goal_position": d.goal_position.tolist(),
                "heading": d.heading,
                "speed": d.speed,
                "semi_axes": d.semi_axes.tolist(),
                "cone_length": d.cone_length,
                "outer_scale": d.outer_scale,
                "goal_set": list(d.goal_set),
            },
            "block": [self.index, self.count],
            "seed": self.seed,
            "lean": None if self.lean is None else list(self.lean),
            "robot": self.params,
            "options": self.options,
        }


@dataclass(frozen=True)
class BlockResult:
    """Outcome counts of one block; ``worst_time`` the longest time to reach G [s]."""

    count: int
    converged: int
    left_outer: int
    fell: int
    worst_time: float | None

    def to_document(self) -> dict[str, Any]:
        return {
            "count": self.count,
            "converged": self.converged,
            "left_outer": self.left_outer,
            "fell": self.fell,
            "worst_time": self.worst_time,
        }

    @classmethod
    def from_document(cls, doc: dict[str, Any]) -> BlockResult:
        """The inverse of :meth:`to_document` (KeyError/TypeError/ValueError when malformed)."""
        worst = doc["worst_time"]
        counts = [doc[k] for k in ("count", "converged", "left_outer", "fell")]
        if not all(type(c) is int and c >= 0 for c in counts) or sum(counts[1:]) > counts[0]:
            raise ValueError("inconsistent counts")
        if worst is not None and not isinstance(worst, float):
            raise ValueError("worst_time")
        return cls(*counts, worst_time=worst)


def block_bounds(schedule: Sequence[int], size: int = BLOCK_SIZE) -> list[tuple[int, int]]:
    """``(start, stop)`` sample ranges of the blocks up to the last look of ``schedule``:
    cut every ``size`` samples and at every look, so each look ends on a block boundary."""
    cuts = sorted({*range(0, schedule[-1], size), *schedule})
    return list(itertools.pairwise(cuts))


class Engine(Protocol):
    """Runs tasks submitted at any time and yields ``(task, result)`` in completion order."""

    def submit(self, fn: Callable[[T], R], tasks: Sequence[T]) -> None:
        """Queue ``fn(task)`` for each of ``tasks``."""

    def completed(self) -> Iterator[tuple[T, R]]:
        """Each submitted task with its result as it finishes, until none is left (tasks
        submitted meanwhile included)."""

    def cancel(self) -> None:
        """Drop every task not yet yielded (after an interrupted run)."""


class InProcessEngine:
    """Run every task here, in the order submitted."""

    def __init__(self) -> None:
        self._queue: deque[tuple[Callable[[Any], Any], Any]] = deque()

    def submit(self, fn: Callable[[T], R], tasks: Sequence[T]) -> None:
        self._queue.extend((fn, task) for task in tasks)

    def completed(self) -> Iterator[tuple[T, R]]:
        while self._queue:
            fn, task = self._queue.popleft()
            yield task, fn(task)

    def cancel(self) -> None:
        self._queue.clear()

    def __enter__(self) -> InProcessEngine:
        return self

    def __exit__(self, *exc: object) -> None:
        return None


CONNECT_TIMEOUT = 3.0
"""Seconds to wait for a running scheduler to answer (a scheduler that is up answers in
milliseconds; an address where none listens is retried until then)."""


class ClusterError(BallbotnavError):
    """The Dask cluster could not be started or reached, or ``distributed`` is missing.

    ``address`` is the scheduler's address when one that was given could not be reached
    (an address to correct), None otherwise; ``missing`` says that ``distributed`` is not
    installed.
    """

    def __init__(self, message: str, *, address: str | None = None, missing: bool = False):
        super().__init__(message)
        self.address = address
        self.missing = missing


class DaskEngine:
    """Run tasks on a ``dask.distributed`` cluster.

    Parameters
    ----------
    workers : int, optional
        Start a ``LocalCluster`` of this many single-threaded worker processes.
    scheduler : str, optional
        Address of a running scheduler (``tcp://host:8786``) instead.
    connect_timeout : float
        Seconds to wait for the scheduler to answer (:data:`CONNECT_TIMEOUT`).

    Use as a context manager; the local cluster is shut down on exit.
    """

    def __init__(
        self,
        *,
        workers: int | None = None,
        scheduler: str | None = None,
        connect_timeout: float = CONNECT_TIMEOUT,
    ) -> None:
        if (workers is None) == (scheduler is None):
            raise ValueError("give exactly one of workers and scheduler")
        self.workers = workers
        self.scheduler = scheduler
        self.connect_timeout = connect_timeout
        self.client: Any = None
        self.cluster: Any = None
        self._tasks: dict[str, Any] = {}
        self._pending: Any = None  # the as_completed iterator of the submitted futures

    def __enter__(self) -> DaskEngine:
        try:
            from distributed import Client, LocalCluster
        except ImportError as exc:
            raise ClusterError(
                "a cluster needs dask's 'distributed' (pip install 'ballbotnav[cluster]')",
                missing=True,
            ) from exc
        # The scheduler of a LocalCluster runs here and logs every start at INFO.
        logging.getLogger("distributed").setLevel(logging.WARNING)
        if self.scheduler is not None:
            self.client = self._connect(Client, self.scheduler)
            return self
        try:
            self.cluster = LocalCluster(
                n_workers=self.workers,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
            )
            self.client = Client(self.cluster)
        except (OSError, TimeoutError) as exc:
            self.__exit__(None, None, None)
            raise ClusterError(f"cannot start a local Dask cluster: {exc}") from exc
        return self

    def _connect(self, client: Callable[..., Any], address: str) -> Any:
        """A client of the scheduler at ``address`` (ClusterError naming it if there is
        none, or the address is not one)."""
        try:
            return client(address, timeout=f"{self.connect_timeout:g}s")
        except ValueError as exc:  # no port, an unknown scheme
            why = f"not a scheduler address ({exc}): give tcp://HOST:PORT"
        except (OSError, TimeoutError, asyncio.CancelledError):
            why = (
                f"no answer within {self.connect_timeout:g} s (is 'dask scheduler' running "
                "there, and the port open?)"
            )
        except Exception as exc:  # whatever else the client met on its way there
            why = f"{type(exc).__name__}: {exc}"
        raise ClusterError(
            f"cannot reach the Dask scheduler at {address}: {why}", address=address
        ) from None

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if self.client is not None:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()
        self.client = self.cluster = None

    def submit(self, fn: Callable[[T], R], tasks: Sequence[T]) -> None:
        from distributed import as_completed

        if self.client is None:
            raise RuntimeError("use DaskEngine as a context manager")
        futures = self.client.map(fn, list(tasks), pure=False)
        self._tasks.update((f.key, task) for f, task in zip(futures, tasks, strict=True))
        if self._pending is None:
            self._pending = as_completed(futures)
        else:
            self._pending.update(futures)

    def completed(self) -> Iterator[tuple[T, R]]:
        if self._pending is None:
            return
        # as_completed also yields the futures added to it while it is iterated.
        for future in self._pending:
            yield self._tasks.pop(future.key), future.result()
        self._pending = None

    def cancel(self) -> None:
        if self._pending is not None and self.client is not None:
            self.client.cancel(list(self._pending.futures))
        self._tasks, self._pending = {}, None
