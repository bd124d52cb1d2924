"""Loop detector ``dbow``: bag-of-words retrieval (DBoW2-style), consistency checks, geometric check.

Per keyframe: ORB features, a TF-IDF vector, a top-k query of the inverted index among keyframes
at least ``min_gap`` older; candidates must score ``min_score`` (absolute, the authors' gate) and
``min_relative_score`` times the score against the previous keyframe (DBoW2/ORB-SLAM's normalised
score, which unlike an absolute score does not depend on the vocabulary's size); a candidate must
then be found by ``consecutive_hits`` consecutive queries within ``consistency_radius`` keyframes
of each other, must not repeat an accepted loop (non-maximum suppression within ``nms_radius``
keyframes of both its ends), and must pass geometric verification (``giga.loop.verify``).

With ``asynchronous`` the work runs on a background thread: ``add_keyframe`` queues the keyframe
and returns the loops verified so far, ``drain`` the rest at the end of the sequence.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from giga.checkpoint import CheckpointError, Stateful
from giga.errors import ConfigError
from giga.interfaces import LoopDetector
from giga.loop.database import InvertedIndex
from giga.loop.features import KeyframeFeatures, OrbSettings, extract_orb
from giga.loop.nms import suppressed
from giga.loop.structure import LoopView, keyframe_structure
from giga.loop.verify import Verification, VerifySettings, verify
from giga.loop.vocabulary import BowVector, Vocabulary, l1_score
from giga.settings import settings
from giga.types import Keyframe, LoopCandidate
from giga.worker import BackgroundWorker

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class _Entry:
    """A keyframe in the database: what retrieval and verification need, none of its pixels."""

    id: int
    pose: np.ndarray  # [4, 4] world_T_cam when it was added
    view: LoopView
    bow: BowVector


def _check(ok: bool, key: str, message: str) -> None:
    if not ok:
        raise ConfigError(f"loop.{key}: {message}")


class DBoWLoopDetector(LoopDetector, Stateful):
    STATE = ("_entries", "_streaks", "_accepted", "loop_matches", "rejected")
    APPENDED = ("_entries", "rejected")
    TRANSIENT = ("_worker", "index")  # its uncollected results are saved (state_dict); the index is the entries'

    def __init__(
        self,
        # a .npz from `giga-vocab` or a DBoW2 .txt (ORB-SLAM's ORBvoc.txt); null: giga's own, built once and cached
        vocabulary: str | None = None,
        vocabulary_k: int = 10,  # built-in vocabulary: branching factor of the tree (DBoW2's usual 10)
        vocabulary_depth: int = 4,  # built-in vocabulary: levels (k^depth words at most; trained in seconds)
        orb: OrbSettings = OrbSettings(),  # ORB features of a keyframe, for its words and its verification
        top_k: int = 4,  # best database entries kept per query (authors: top-4)
        min_gap: int = 50,  # a match is at least this many keyframes older than the query (authors: 50)
        # absolute L1 score gate (the authors' value, set for a ~1M-word vocabulary; inert for small ones)
        min_score: float = 0.034,
        # score / score against the previous keyframe (DBoW2's normalised score; vocabulary-independent)
        min_relative_score: float = 0.8,
        # a candidate must be found by this many consecutive queries (authors: 3). 1: dfvo's keyframes lie far
        # apart on straights, so a short revisit holds one keyframe and 3 hits can never happen; wrong places are
        # rejected by the geometric check (inliers, ratio), not by this gate (docs/benchmarks.md, "Loop
        # detection: precision and recall")
        consecutive_hits: int = 1,
        consistency_radius: int = 3,  # ... each within this many keyframes of the previous one's match
        # no second loop within this many keyframes of an accepted one, at both ends (authors: 25)
        nms_radius: int = 25,
        verify: VerifySettings = VerifySettings(),  # the geometric check of a candidate
        asynchronous: bool = True,  # detect on a background thread; false: in the caller (deterministic, for tests)
    ):
        _check(top_k >= 1, "top_k", f"must be >= 1, got {top_k}")
        _check(min_gap >= 1, "min_gap", f"must be >= 1 keyframe, got {min_gap}")
        _check(consecutive_hits >= 1, "consecutive_hits", f"must be >= 1, got {consecutive_hits}")
        _check(consistency_radius >= 0 and nms_radius >= 0, "nms_radius",
               "nms_radius and consistency_radius must be >= 0")
        _check(0 <= min_score <= 1 and min_relative_score >= 0, "min_score",
               "min_score must be in [0, 1] and min_relative_score >= 0")
        self.orb = settings(OrbSettings, orb, "loop.orb")
        self.verify_settings = settings(VerifySettings, verify, "loop.verify")
        if vocabulary:
            self.vocabulary = Vocabulary.load(vocabulary)
        else:
            from giga.loop.default_vocabulary import default_vocabulary

            self.vocabulary = default_vocabulary(vocabulary_k, vocabulary_depth, self.orb)
        self.top_k, self.min_gap, self.min_score = top_k, min_gap, min_score
        self.min_relative_score, self.consecutive_hits = min_relative_score, consecutive_hits
        self.consistency_radius, self.nms_radius = consistency_radius, nms_radius
        self.index = InvertedIndex(self.vocabulary.n_words)
        self._entries: list[_Entry] = []
        self._streaks: dict[int, int] = {}  # match id -> consecutive hits, for the previous query
        self._accepted: list[LoopCandidate] = []
        #: (query_id, match_id) -> ([n, 2] query pixels, [n, 2] match pixels) of the inliers, for the loop pictures.
        self.loop_matches: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}
        self.rejected: list[tuple[int, int, str]] = []  # (query, match, reason) of failed verifications
        self._worker = BackgroundWorker(self._process) if asynchronous else None

    def describe(self) -> str:
        return f"{super().describe()}({self.vocabulary.n_words} words)"

    # -- interface ---------------------------------------------------------------------------
    def add_keyframe(self, keyframe: Keyframe) -> list[LoopCandidate]:
        if self._worker is None:
            return self._process(keyframe)
        return self._worker.submit(keyframe)

    def drain(self) -> list[LoopCandidate]:
        return [] if self._worker is None else self._worker.drain()

    def matched_pixels(self, query_id: int, match_id: int) -> tuple[np.ndarray, np.ndarray] | None:
        return self.loop_matches.get((query_id, match_id))

    def close(self) -> None:
        if self._worker is not None:
            self._worker.close()

    def state_dict(self) -> dict:
        """The database once the background thread has caught up, with the loops it found that the
        caller has not collected yet."""
        ready = [] if self._worker is None else self._worker.settled()
        return {**super().state_dict(), "ready": ready}

    def load_state_dict(self, state: dict) -> None:
        super().load_state_dict(state)
        self.index = InvertedIndex(self.vocabulary.n_words)
        for entry in self._entries:
            self.index.add(entry.bow)
        if state["ready"]:
            if self._worker is None:
                raise CheckpointError("the checkpoint holds loops found in the background, but loop.asynchronous "
                                      "is false now: resume with the config that wrote it")
            self._worker.give_back(state["ready"])

    # -- one keyframe (on the worker thread when asynchronous) -----------------------------------
    def _process(self, kf: Keyframe) -> list[LoopCandidate]:
        if kf.id != len(self._entries):
            raise ValueError(f"keyframes must arrive in order: expected {len(self._entries)}, got {kf.id}")
        features = extract_orb(kf.frame.image, self.orb)
        entry = _Entry(kf.id, kf.pose, self._loop_view(kf, features), self.vocabulary.bow(features.descriptors))
        found = self._detect(entry)
        self._entries.append(entry)
        self.index.add(entry.bow)
        return found

    def candidates(self, entry: _Entry) -> list[tuple[int, float]]:
        """(match id, score) of the older keyframes that pass the score gates, best first."""
        below = entry.id - self.min_gap + 1
        if below <= 0:
            return []
        prev = l1_score(entry.bow, self._entries[-1].bow) if self._entries else 0.0
        floor = max(self.min_score, self.min_relative_score * prev)
        return [(m, s) for m, s in self.index.query(entry.bow, self.top_k, below=below) if s >= floor]

    def _detect(self, entry: _Entry) -> list[LoopCandidate]:
        q = entry.id
        candidates = self.candidates(entry)
        streaks = {}
        for m, _ in candidates:
            earlier = [n for pm, n in self._streaks.items() if abs(pm - m) <= self.consistency_radius]
            streaks[m] = 1 + max(earlier, default=0)
        self._streaks = streaks
        for m, score in candidates:
            if streaks[m] < self.consecutive_hits or suppressed(self._accepted, q, m, self.nms_radius):
                continue
            result = self._verify(entry, self._entries[m])
            if result.accepted:
                loop = LoopCandidate(q, m, score, result.match_T_query, result.inliers)
                self._accepted.append(loop)
                self.loop_matches[(q, m)] = result.pixels
                log.info("loop: keyframe %d sees keyframe %d (score %.3f, %d inliers, %s)", q, m, score,
                         result.inliers, result.reason)
                return [loop]
            self.rejected.append((q, m, result.reason))
            log.debug("loop candidate %d -> %d rejected: %s", q, m, result.reason)
        return []

    def _loop_view(self, kf: Keyframe, features: KeyframeFeatures) -> LoopView:
        s = self.verify_settings
        return LoopView(kf.frame.intrinsics, features,
                        keyframe_structure(kf, features, self.orb, s.max_depth_m, s.edge_depth_ratio))

    def _verify(self, query: _Entry, match: _Entry) -> Verification:
        return verify(query.view, match.view, self.verify_settings, baseline=self._spacing(match.id))

    def verify_pair(self, query: Keyframe, match: Keyframe) -> Verification:
        """Geometric verification of any two keyframes (not added to the database)."""
        views = [self._loop_view(kf, extract_orb(kf.frame.image, self.orb)) for kf in (query, match)]
        return verify(*views, self.verify_settings, baseline=self._spacing(match.id))

    def _spacing(self, kf_id: int, around: int = 5) -> float:
        """Median distance between consecutive keyframes near ``kf_id``: the essential-matrix baseline."""
        poses = [e.pose for e in self._entries[max(0, kf_id - around): kf_id + around + 1]]
        steps = [np.linalg.norm(b[:3, 3] - a[:3, 3]) for a, b in zip(poses, poses[1:], strict=False)]
        return float(np.median(steps)) if steps else 1.0
