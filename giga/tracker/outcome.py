"""A tracker's estimate for one frame that found no pose: ``Lost``, with the reason every tracker
reports the same way (the frame's ``reason`` in frames.jsonl)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Lost:
    """No pose could be measured for a frame, and why."""

    reason: str
