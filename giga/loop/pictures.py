"""A picture per accepted loop: query and match keyframe side by side, inlier matches drawn.

Files are ``loops/loop_NNNN_qQQQQ_mMMMM.png`` with the loop's number and the frame indices of the
query and match keyframes. Matches come from the detector when it kept them (``dbow``); an oracle
loop (``gt_proximity``) gets the two images alone.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from pathlib import Path

import cv2
import numpy as np

from giga.types import Keyframe, LoopCandidate

log = logging.getLogger(__name__)
MAX_WIDTH = 1600  # the two images side by side are shrunk to this width


def loop_picture(query: Keyframe, match: Keyframe, pixels: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """[H, W, 3] uint8 RGB: query left, match right, lines between matched pixels."""
    a, b = query.frame.image, match.frame.image
    h = max(a.shape[0], b.shape[0])
    pad = [np.pad(x, ((0, h - x.shape[0]), (0, 0), (0, 0))) for x in (a, b)]
    canvas = np.ascontiguousarray(np.concatenate(pad, axis=1))
    scale = min(1.0, MAX_WIDTH / canvas.shape[1])
    if scale < 1:
        canvas = cv2.resize(canvas, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    if pixels is not None:
        rng = np.random.default_rng(0)
        for (xq, yq), (xm, ym) in zip(pixels[0], pixels[1], strict=True):
            colour = tuple(int(c) for c in rng.integers(64, 256, 3))
            p, q = (round(xq * scale), round(yq * scale)), (round((xm + a.shape[1]) * scale), round(ym * scale))
            cv2.line(canvas, p, q, colour, 1, cv2.LINE_AA)
            cv2.circle(canvas, p, 2, colour, -1, cv2.LINE_AA)
            cv2.circle(canvas, q, 2, colour, -1, cv2.LINE_AA)
    label = f"query kf {query.id} (frame {query.frame.index})   |   match kf {match.id} (frame {match.frame.index})"
    cv2.putText(canvas, label, (5, 15), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 0), 1, cv2.LINE_AA)
    return canvas


def write_loop_pictures(folder: Path, keyframes: Sequence[Keyframe], loops: Sequence[LoopCandidate],
                        matched_pixels: Callable[[int, int], tuple[np.ndarray, np.ndarray] | None] | None = None,
                        ) -> list[Path]:
    """One PNG per loop in ``folder`` (with the verifying matches ``matched_pixels(query, match)``
    gives); returns the files written."""
    written = []
    for n, loop in enumerate(loops):
        if not (0 <= loop.query_id < len(keyframes) and 0 <= loop.match_id < len(keyframes)):
            continue
        q, m = keyframes[loop.query_id], keyframes[loop.match_id]
        image = loop_picture(q, m, matched_pixels(loop.query_id, loop.match_id) if matched_pixels else None)
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / f"loop_{n:04d}_q{q.frame.index:04d}_m{m.frame.index:04d}.png"
        cv2.imwrite(str(path), cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
        written.append(path)
    return written
