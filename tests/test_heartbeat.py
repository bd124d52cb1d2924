"""A long loop after the frames says how far it is and how long is left."""

from __future__ import annotations

import logging

from giga.heartbeat import Heartbeat


def test_a_heartbeat_says_steps_done_and_time_left(caplog):
    beat = Heartbeat("final refinement", 100, every_s=0.0)
    with caplog.at_level(logging.INFO, logger="giga"):
        beat.tick(0)  # nothing done yet: no rate to tell the time left by
        beat.tick(25)
    (line,) = [r.getMessage() for r in caplog.records]
    assert line.startswith("final refinement: 25/100, ") and "s left" in line
    quiet = Heartbeat("evaluation", 10, every_s=3600.0)
    with caplog.at_level(logging.INFO, logger="giga"):
        quiet.tick(5)
    assert len(caplog.records) == 1  # not due yet
