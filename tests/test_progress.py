"""The progress line: a rate a user can read, however slow the run."""

from __future__ import annotations

from giga.callbacks.progress import _rate


def test_a_slow_run_says_seconds_per_frame_rather_than_zero_fps():
    assert _rate(3, 30.0) == "10.0 s/frame"  # mapping on a CPU: was "0.1 fps", and "0.0 fps" below 0.05
    assert _rate(60, 4.0) == "15.0 fps"
    assert _rate(0, 4.0) == "0 frames"
