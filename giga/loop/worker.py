"""Runs a per-keyframe job on a background thread so that the front end does not wait for it.

OpenCV and numpy release the GIL, so a thread overlaps tracking. Results are collected as they
come; ``drain`` waits for the queue to empty. An exception in the job is raised again in the
caller at its next call, never lost.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable
from typing import Any

_STOP = object()


class BackgroundWorker:
    def __init__(self, job: Callable[[Any], list], name: str = "giga-loop", max_pending: int = 8):
        self._job, self._name = job, name
        # bounded: a caller far ahead of the job waits, rather than queueing whole keyframes without end
        self._queue: queue.Queue = queue.Queue(maxsize=max_pending)
        self._done: list = []
        self._lock = threading.Lock()
        self._error: BaseException | None = None
        self._thread: threading.Thread | None = None

    def submit(self, item: Any) -> list:
        """Queue ``item`` (waiting while ``max_pending`` are queued); return the results finished
        before it was queued (never its own)."""
        self._raise()
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name=self._name, daemon=True)
            self._thread.start()
        done = self._take()
        self._queue.put(item)
        return done

    def drain(self) -> list:
        """Wait until every queued item is processed; return the remaining results."""
        if self._thread is not None:
            self._queue.join()
        self._raise()
        return self._take()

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

    def close(self) -> None:
        if self._thread is not None:
            self._queue.put(_STOP)
            self._thread.join()
            self._thread = None

    def _take(self) -> list:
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
                if self._error is None:  # after a failure, skip the rest until the caller has seen it
                    results = self._job(item)
                    with self._lock:
                        self._done.extend(results)
            except BaseException as exc:
                self._error = exc
            finally:
                self._queue.task_done()
