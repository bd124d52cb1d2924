"""Callbacks: what watches a run (progress, logs, experiment trackers) without steering it.

They receive the live ``RunResult`` and the newest record; they must not modify either. Every event
gets the ``RunResult`` first. A callback that raises is switched off for the rest of the run.
"""

from __future__ import annotations


class Callback:
    """Override the events you need; each is called on the main thread in pipeline order."""

    def on_run_start(self, result) -> None: ...

    def watch_map(self, result, render, gaussians) -> None:
        """Right after ``on_run_start``, when the run has a map and a renderer: its read hooks
        (``render(pose, intrinsics)``, ``gaussians(pose, intrinsics)``, as trackers get them). Each takes
        the map's lock, so call them from the callback's own thread: tracking never waits on a viewer."""

    def on_frame(self, result, record) -> None: ...

    def on_frames_revised(self, result, records) -> None:
        """Earlier ``records`` replaced (lost frames re-placed once tracking returned, frames the
        tracker revised)."""

    def on_keyframe(self, result, keyframe) -> None: ...

    def on_loop(self, result, candidate) -> None: ...

    def on_pose_updates(self, result, updates) -> None: ...

    def on_run_end(self, result) -> None: ...

    def on_metrics(self, metrics: dict) -> None:
        """The final ``metrics.json`` content, after evaluation."""

    def close(self) -> None: ...

    def linger(self) -> None:
        """Once every callback is closed and the outputs are written: a callback that serves the
        run's final state (a viewer) waits here until the user stops it (Ctrl-C)."""
