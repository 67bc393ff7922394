"""The one parallel executor of sebic's sweeps: joblib on local processes, or a Dask cluster.

:class:`Executor` opens the workers once and maps tasks over them as often as a study needs (the
passive-design sweep maps one stage after another); :func:`parallel_map` is the one-shot form.
Results always come back in task order, whatever order the workers finish in, so a study's result
does not depend on ``n_jobs`` or on the backend.

- ``n_jobs`` (non-zero int): local joblib processes (``1``: in this process; negative: joblib's
  count from the CPUs, ``-1`` all of them).
- ``scheduler``: a Dask scheduler address (``"tcp://10.0.0.5:8786"``); the tasks then run on that
  cluster's workers through joblib's Dask backend and ``n_jobs`` is ignored.

Tasks and their results must pickle (they travel to worker processes).
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Sequence
from types import TracebackType
from typing import Any

from joblib import Parallel, delayed, parallel_config
from tqdm.auto import tqdm


def check_jobs(n_jobs: object, scheduler: object = None, *, owner: str = "n_jobs") -> tuple[int, str | None]:
    """``(n_jobs, scheduler)`` validated; ``ValueError`` naming ``owner`` otherwise."""
    if isinstance(n_jobs, bool) or not isinstance(n_jobs, int) or n_jobs == 0:
        raise ValueError(f"{owner} must be a non-zero integer (negative: joblib's count from the CPUs), got {n_jobs!r}")
    if scheduler is not None and (not isinstance(scheduler, str) or not scheduler.strip()):
        what = "--scheduler" if owner.startswith("--") else "scheduler"
        raise ValueError(f"{what} must be an address such as tcp://host:8786, got {scheduler!r}")
    return int(n_jobs), scheduler


def _indexed(index: int, fn: Callable[..., Any], args: tuple) -> tuple[int, Any]:
    return index, fn(*args)


class Executor:
    """A pool of workers for ``with Executor(n_jobs, scheduler) as ex: ex.map(fn, tasks)``.

    ``progress`` shows a tqdm bar per :meth:`map` (stderr) titled by its ``desc``.
    """

    def __init__(self, n_jobs: int = 2, scheduler: str | None = None, *, progress: bool = False) -> None:
        self.n_jobs, self.scheduler = check_jobs(n_jobs, scheduler)
        self.progress = progress
        self._stack: contextlib.ExitStack | None = None
        self._parallel: Parallel | None = None

    def __enter__(self) -> Executor:
        stack = contextlib.ExitStack()
        if self.scheduler is None:
            self._parallel = stack.enter_context(Parallel(n_jobs=self.n_jobs, return_as="generator_unordered"))
        else:
            from dask.distributed import Client  # heavy; only for a cluster

            client = stack.enter_context(Client(self.scheduler))
            stack.enter_context(parallel_config(backend="dask", client=client))
            self._parallel = stack.enter_context(Parallel(n_jobs=-1, return_as="generator_unordered"))
        self._stack = stack
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        if self._stack is not None:
            self._stack.close()
        self._stack = self._parallel = None

    @property
    def workers(self) -> str:
        """Where the tasks run, for progress lines."""
        return f"Dask scheduler {self.scheduler}" if self.scheduler else f"{self.n_jobs} local job(s)"

    def map(self, fn: Callable[..., Any], tasks: Sequence[tuple], *, desc: str = "tasks") -> list[Any]:
        """``[fn(*args) for args in tasks]``, in task order."""
        if self._parallel is None:
            raise RuntimeError("Executor.map needs the executor open: use it in a with block")
        out: list[Any] = [None] * len(tasks)
        if not tasks:
            return out
        calls = [delayed(_indexed)(i, fn, tuple(args)) for i, args in enumerate(tasks)]
        with tqdm(total=len(calls), desc=desc, unit="task", disable=not self.progress, leave=False) as bar:
            for i, value in self._parallel(calls):
                out[i] = value
                bar.update()
        return out


def parallel_map(
    fn: Callable[..., Any],
    tasks: Sequence[tuple],
    *,
    n_jobs: int = 2,
    scheduler: str | None = None,
    progress: bool = False,
    desc: str = "tasks",
) -> list[Any]:
    """``[fn(*args) for args in tasks]`` in task order, on an :class:`Executor` opened for this call."""
    with Executor(n_jobs, scheduler, progress=progress) as ex:
        return ex.map(fn, tasks, desc=desc)
