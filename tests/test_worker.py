"""The background worker (loop detector, map): results in order, failures surface, clean stop, cancel."""

from __future__ import annotations

import threading

import pytest

from giga.worker import BackgroundWorker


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


def test_a_caller_far_ahead_waits_for_the_job():
    gate = threading.Event()
    worker = BackgroundWorker(lambda item: gate.wait(5) and [item], max_pending=2)
    worker.submit(1)  # taken by the thread, which waits at the gate
    threading.Event().wait(0.1)
    worker.submit(2)
    worker.submit(3)  # two queued: the limit
    fourth = threading.Thread(target=worker.submit, args=(4,))
    fourth.start()
    fourth.join(0.3)
    assert fourth.is_alive(), "a fourth keyframe was queued beyond max_pending"
    gate.set()
    fourth.join(5)
    assert not fourth.is_alive() and worker.drain() == [1, 2, 3, 4]
    worker.close()


def test_cancel_drops_what_is_queued_and_keeps_what_was_done():
    gate, started, ran = threading.Event(), threading.Event(), []

    def job(item):
        started.set()
        gate.wait(5)
        ran.append(item)
        return [item]

    worker = BackgroundWorker(job, max_pending=4)
    for item in (1, 2, 3):
        worker.submit(item)
    assert started.wait(5)
    threading.Timer(0.2, gate.set).start()  # the item in hand finishes after close was called
    worker.close(cancel=True)
    assert ran == [1] and worker.take() == [1]
    assert worker.submit(4) == [] and worker.drain() == [4]  # a closed worker starts again when used
    worker.close()


def test_max_pending_must_be_positive():
    with pytest.raises(ValueError, match="max_pending must be >= 1"):
        BackgroundWorker(lambda item: [item], max_pending=0)
