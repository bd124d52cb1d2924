"""The insertion strategy's own decisions, on points and renders made by hand (the map's use of it:
test_map_init.py's coverage and patch tests)."""

from __future__ import annotations

import numpy as np

from giga.map.expansion import Points
from giga.map.hash_lod.insertion import COVERAGE_DEPTH, AnchorStart, Insertion
from giga.testing.contracts import keyframes_from, synthetic_frames
from giga.types import Intrinsics


def points_at(depths: list[float]) -> Points:
    n = len(depths)
    return Points(world=np.zeros((n, 3)), pixels=np.stack([np.arange(n), np.zeros(n, int)], axis=1),
                  depth=np.asarray(depths), intrinsics=Intrinsics(100.0, 100.0, 2.0, 0.5, 4, 1),
                  spacing=np.full(n, 0.1), depth_map=None)


def test_a_point_is_new_where_the_map_draws_thin_or_behind_it():
    strategy = Insertion(coverage_alpha=0.5)
    points = points_at([10.0, 10.0, 10.0, 10.0])
    alpha = np.array([[1.0, 0.3, 1.0, 1.0]])  # drawn, thin, drawn, drawn
    surface = np.array([[10.0, 10.0, 10.0 / (1 - COVERAGE_DEPTH) + 1.0, 10.5]])  # the map's depth per pixel
    covered = strategy.uncovered(points, alpha, alpha * surface)  # the renderer's depth is alpha-weighted
    assert covered.tolist() == [False, True, True, False]  # the third lies well in front of what is drawn


def test_coverage_is_asked_only_when_on():
    assert not Insertion().tests_coverage and Insertion(coverage_alpha=0.2).tests_coverage


def test_anchors_start_as_the_reference_does_unless_on_patches():
    keyframe = keyframes_from(synthetic_frames(2, 80, 24))[0]
    strategy = Insertion(patch_offsets=True)
    points = strategy.propose(keyframe, 80, seed=0)
    new = np.arange(3)
    centres = points.world[new]
    assert Insertion().start(points, new, centres, 0.1, 9, keyframe, None) == AnchorStart()
    image = np.full((24, 80, 3), 0.25)
    start = strategy.start(points, new, centres, 0.1, 9, keyframe, image)
    assert start.log_scale.shape == (3, 6) and start.offsets.shape == (3, 9, 3)
    assert np.allclose(start.colors, 0.25)  # the patches' pixels, coloured like them
    assert np.isfinite(start.offsets).all()
