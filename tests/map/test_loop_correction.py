"""A correct loop correction keeps what the map learnt of the place it closes on.

One lap of the embedded street at small size: the last keyframes come back to where the first
ones were, but as if tracking had drifted (a metre aside and turned a little), so the map learns the
revisited place twice, apart. The correction a loop brings moves the drifted keyframes' anchors back
onto the first ones, where anchors of the same voxel meet and only the better-observed one stays.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from test_hash_lod import available_renderer, one_torch_thread, photometric, with_additions  # noqa: F401 (autouse)

from giga.geometry import make_pose, so3_exp
from giga.map.hash_lod.map import HashLoDMap
from giga.testing.contracts import keyframes_from
from giga.types import PoseUpdates

WIDTH, HEIGHT, LAP = 120, 36, 150
DRIFT = make_pose(so3_exp(np.array([0.0, np.deg2rad(2.0), 0.0])), [1.0, 0.0, 0.3])
REVISIT = 3  # keyframes at the end of the lap that see its start again


def lap_keyframes():
    from giga.data.synthetic import SyntheticStreet

    frames = tuple(SyntheticStreet(n_frames=LAP, width=WIDTH, height=HEIGHT))
    kfs = keyframes_from(frames, step=6)
    truth = kfs[-REVISIT:]
    drifted = [dataclasses.replace(kf, pose=DRIFT @ kf.pose) for kf in truth]
    return kfs[:-REVISIT] + drifted, truth


def mapped(kfs):
    renderer = available_renderer()
    m = HashLoDMap(device="cpu", iterations=6, render_width=WIDTH, refine_iterations=0, **with_additions())
    for i, kf in enumerate(kfs):
        m.insert(kf)
        m.optimize(kfs[max(0, i - 2): i + 1], renderer)
    return m, renderer


def test_a_correct_loop_keeps_the_revisited_views_and_beats_the_uncorrected_map():
    kfs, truth = lap_keyframes()
    m, renderer = mapped(kfs)
    drifted = kfs[-REVISIT:]
    _, as_learnt = photometric(m, renderer, drifted, WIDTH)  # the revisit where the map put it
    _, uncorrected = photometric(m, renderer, truth, WIDTH)  # the true views, the map left as it was
    m.apply_pose_updates(PoseUpdates(tuple(kf.id for kf in drifted), np.stack([kf.pose for kf in drifted]),
                                     np.stack([kf.pose for kf in truth])))
    _, corrected = photometric(m, renderer, truth, WIDTH)
    print(f"\nrevisited views: as learnt {as_learnt:.2f} dB, true poses uncorrected {uncorrected:.2f} dB, "
          f"corrected {corrected:.2f} dB ({m.stats()['n_anchors']} anchors)")
    assert corrected >= as_learnt - 0.5, (corrected, as_learnt)
    assert corrected > uncorrected + 1.0, (corrected, uncorrected)
