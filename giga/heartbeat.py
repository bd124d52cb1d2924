"""A line every so often from a long loop that runs after the frames (no progress bar watches it):
how far it is, and the time left at its pace so far."""

from __future__ import annotations

import logging
import time

log = logging.getLogger("giga")

EVERY_S = 30.0


class Heartbeat:
    def __init__(self, label: str, total: int, every_s: float = EVERY_S):
        self.label, self.total, self.every_s = label, total, every_s
        self._start = self._said = time.perf_counter()

    def tick(self, done: int) -> None:
        """``done`` of ``total`` steps are finished; say so when ``every_s`` has passed since the last line."""
        now = time.perf_counter()
        if now - self._said < self.every_s or done <= 0:
            return
        self._said = now
        elapsed = now - self._start
        log.info("%s: %d/%d, %.0f s so far, about %.0f s left", self.label, done, self.total, elapsed,
                 elapsed / done * (self.total - done))
