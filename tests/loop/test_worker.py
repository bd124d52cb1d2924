"""The background worker of the loop detector: results in order, failures surface, clean stop."""

from __future__ import annotations

import threading

import pytest

from giga.loop.worker import BackgroundWorker


def test_results_come_back_in_order_and_drain_waits_for_all():
    gate = threading.Event()

    def job(item):
        gate.wait(5)
        return [item * 10]

    worker = BackgroundWorker(job)
    assert worker.submit(1) == []  # never an item's own result: it was queued after the take
    assert worker.submit(2) == []  # the job is still waiting
    gate.set()
    assert worker.drain() == [10, 20]
    assert worker.submit(3) == [] and worker.drain() == [30]
    worker.close()
    worker.close()


def test_a_failure_in_the_thread_is_raised_in_the_caller():
    def job(item):
        if item == 2:
            raise ValueError("bad keyframe")
        return [item]

    worker = BackgroundWorker(job)
    worker.submit(1)
    worker.submit(2)
    with pytest.raises(RuntimeError, match="bad keyframe"):  # at the next call, whichever it is
        worker.submit(3)
        worker.drain()
    worker.close()
