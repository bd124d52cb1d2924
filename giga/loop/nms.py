"""Non-maximum suppression of loops: one loop per place pair, not one per keyframe that sees it."""

from __future__ import annotations

from collections.abc import Iterable

from giga.types import LoopCandidate


def suppressed(accepted: Iterable[LoopCandidate], query_id: int, match_id: int, radius: int) -> bool:
    """True when an accepted loop lies within ``radius`` keyframes of both ends of (query, match)."""
    return any(abs(a.query_id - query_id) <= radius and abs(a.match_id - match_id) <= radius for a in accepted)
