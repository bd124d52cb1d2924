"""An inverted index over bag-of-words vectors: word -> (keyframe, weight) postings, top-k queries.

A query touches only the postings of its own words, so its cost grows with the number of
keyframes sharing words with it rather than with the database size times the vector length.
Checkpoints do not save it: it is rebuilt from the entries' vectors.
"""

from __future__ import annotations

from array import array

import numpy as np

from giga.loop.vocabulary import BowVector


class InvertedIndex:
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
