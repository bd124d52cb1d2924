"""Runs a per-keyframe job on a background thread so that the front end does not wait for it (the
loop detector's and the map's).

OpenCV, numpy and torch release the GIL, so a thread overlaps tracking. Results are collected as
they come; ``drain`` waits for the queue to empty. An exception in the job is raised again in the
caller at its next call, never lost. ``close(cancel=True)`` drops what is queued and waits only
for the item in hand (a run stopped by Ctrl-C, SIGTERM or an error).
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable
from typing import Any

_STOP = object()


class BackgroundWorker:
    def __init__(self, job: Callable[[Any], list], name: str = "giga-loop", max_pending: int = 8):
        if max_pending < 1:
            raise ValueError(f"max_pending must be >= 1, got {max_pending}")
        self._job, self._name = job, name
        # bounded: a caller far ahead of the job waits, rather than queueing whole keyframes without end
        self._queue: queue.Queue = queue.Queue(maxsize=max_pending)
        self._done: list = []
        self._lock = threading.Lock()
        self._error: BaseException | None = None
        self._thread: threading.Thread | None = None
        self._cancelled = False

    def submit(self, item: Any) -> list:
        """Queue ``item`` (waiting while ``max_pending`` are queued); return the results finished
        before it was queued (never its own)."""
        self._raise()
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name=self._name, daemon=True)
            self._thread.start()
        done = self.take()
        self._queue.put(item)
        return done

    def drain(self) -> list:
        """Wait until every queued item is processed; return the remaining results."""
        if self._thread is not None:
            self._queue.join()
        self._raise()
        return self.take()

    def settled(self) -> list:
        """Wait until every queued item is processed; return the results not yet collected, leaving
        them for the next ``submit`` or ``drain``."""
        if self._thread is not None:
            self._queue.join()
        self._raise()
        with self._lock:
            return list(self._done)

    def give_back(self, results: list) -> None:
        """Results to hand out with the next ``submit`` or ``drain`` (a checkpoint's)."""
        with self._lock:
            self._done.extend(results)

    def close(self, cancel: bool = False) -> None:
        """Stop the thread once the queue is done, or with ``cancel`` once the item in hand is: the
        queued ones are dropped. Results finished before stay for ``take``."""
        if self._thread is not None:
            self._cancelled = cancel
            self._queue.put(_STOP)  # never waits long when cancelled: the thread skips what is queued
            self._thread.join()
            self._thread = None
            self._cancelled = False

    def take(self) -> list:
        """The results finished and not yet collected, without waiting (after ``close``)."""
        with self._lock:
            out, self._done = self._done, []
        return out

    def _raise(self) -> None:
        if self._error is not None:
            error, self._error = self._error, None
            raise RuntimeError(f"the {self._name} thread failed: {error}") from error

    def _run(self) -> None:
        while True:
            item = self._queue.get()
            try:
                if item is _STOP:
                    return
                if self._error is None and not self._cancelled:  # after a failure, skip the rest until seen
                    results = self._job(item)
                    with self._lock:
                        self._done.extend(results)
            except BaseException as exc:
                self._error = exc
            finally:
                self._queue.task_done()
