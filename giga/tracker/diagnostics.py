"""What a tracker reports about one frame, typed: the tracker's columns of frames.jsonl.

Each built-in tracker fills a dataclass of its own, a subclass of ``Diagnostics`` with a field per
figure, so that a misspelt figure fails where it is set instead of becoming a stray column.
``TrackResult.diagnostics`` carries ``as_row()``, the plain mapping that the pipeline, the journal
and the loggers read; a plugin's tracker may hand over a mapping of its own.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any


@dataclass(slots=True)
class Diagnostics:
    """The figures every tracker reports. A field left None was not measured for the frame."""

    model: str = ""  # what gave the pose: "init", "lost", or one of the tracker's models
    reason: str | None = None  # why the frame is lost, or why a measurement was not taken
    predicted: bool = False  # the pose is a prediction (constant velocity), not a measurement
    ms: float | None = None  # the tracker's time on the frame

    def as_row(self) -> dict[str, Any]:
        """The fields that hold a value, by name (frames.jsonl leaves out what was not measured)."""
        row = ((f.name, getattr(self, f.name)) for f in fields(self))
        return {name: value for name, value in row if value is not None}
