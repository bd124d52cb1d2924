"""A tracker's figures are typed: a misspelt one fails where it is set, and a row holds what was measured."""

from __future__ import annotations

import pytest

from giga.tracker.dfvo.diagnostics import DFVODiagnostics
from giga.tracker.photometric.diagnostics import PhotometricDiagnostics


def test_a_misspelt_figure_fails_where_it_is_set():
    diag = DFVODiagnostics()
    with pytest.raises(AttributeError):
        diag.parallax = 3.0  # the field is parallax_px


def test_a_row_holds_what_was_measured_and_every_trackers_common_figures():
    row = DFVODiagnostics(model="E", n_keypoints=800, parallax_px=5.5).as_row()
    assert row == {"model": "E", "predicted": False, "n_keypoints": 800, "n_matches": 0, "n_inliers": 0,
                   "parallax_px": 5.5}
    lost = PhotometricDiagnostics("lost", "the map is empty", predicted=True).as_row()
    assert lost == {"model": "lost", "reason": "the map is empty", "predicted": True}
