"""An inverted index over bag-of-words vectors: word -> (keyframe, weight) postings, top-k queries.

A query touches only the postings of its own words, so its cost grows with the number of
keyframes sharing words with it rather than with the database size times the vector length.
"""

from __future__ import annotations

from array import array

import numpy as np

from giga.checkpoint import Stateful
from giga.loop.vocabulary import BowVector


class InvertedIndex(Stateful):
    def __init__(self, n_words: int):
        self._ids = [array("i") for _ in range(n_words)]
        self._weights = [array("d") for _ in range(n_words)]
        self.size = 0  # entries are keyframe numbers 0 .. size-1, in the order added

    def add(self, bow: BowVector) -> int:
        """Add a vector; returns its entry number."""
        entry = self.size
        for w, x in zip(bow.words.tolist(), bow.weights.tolist(), strict=True):
            self._ids[w].append(entry)
            self._weights[w].append(x)
        self.size += 1
        return entry

    def state_dict(self) -> dict:
        """The postings as three flat arrays (one entry per word would be thousands of tiny ones)."""
        counts = np.array([len(ids) for ids in self._ids], np.int64)
        ids = np.concatenate([np.frombuffer(a, np.int32) for a in self._ids]) if self.size else np.zeros(0, np.int32)
        weights = (np.concatenate([np.frombuffer(a, np.float64) for a in self._weights]) if self.size
                   else np.zeros(0, np.float64))
        return {"size": self.size, "counts": counts, "ids": ids, "weights": weights}

    def load_state_dict(self, state: dict) -> None:
        bounds = np.concatenate([[0], np.cumsum(state["counts"])])
        ids, weights = state["ids"].astype(np.int32), state["weights"].astype(np.float64)
        self._ids = [array("i", ids[a:b].tobytes()) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]
        self._weights = [array("d", weights[a:b].tobytes()) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]
        self.size = int(state["size"])

    def scores(self, bow: BowVector) -> np.ndarray:
        """[size] L1 score of ``bow`` against every entry (0 where no word is shared)."""
        out = np.zeros(self.size)
        if not len(bow) or not self.size:
            return out
        ids = [np.frombuffer(self._ids[w], np.int32) for w in bow.words.tolist()]
        lengths = np.fromiter((len(i) for i in ids), np.int64, len(ids))
        if not lengths.sum():
            return out
        entries = np.concatenate(ids)
        weights = np.concatenate([np.frombuffer(self._weights[w], np.float64) for w in bow.words.tolist()])
        query = np.repeat(bow.weights, lengths)
        return np.bincount(entries, weights=np.minimum(query, weights), minlength=self.size)

    def query(self, bow: BowVector, top_k: int, below: int | None = None) -> list[tuple[int, float]]:
        """The ``top_k`` best (entry, score) pairs among entries ``< below`` (all when None), best first."""
        s = self.scores(bow)[: self.size if below is None else max(0, below)]
        if not len(s) or top_k <= 0:
            return []
        best = np.argsort(-s, kind="stable")[:top_k]
        return [(int(i), float(s[i])) for i in best if s[i] > 0]
