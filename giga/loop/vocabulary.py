"""A DBoW2-style vocabulary tree over 256-bit binary descriptors, and bag-of-words vectors.

The tree is stored as flat arrays in breadth-first order (children of a node are contiguous), so
descending it is a few vectorised steps over all descriptors of an image at once. A leaf is a
word; each word carries an IDF weight, and an image becomes an L1-normalised TF-IDF vector.
Scores are DBoW2's L1 score, ``1 - 0.5 * |a - b|_1`` of the normalised vectors, which for
non-negative vectors equals the sum over shared words of ``min(a_w, b_w)``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from giga.errors import ConfigError

FORMAT = "giga-vocabulary"
FORMAT_VERSION = 1
DESCRIPTOR_BYTES = 32  # ORB: 256 bits


class VocabularyError(ConfigError):
    """A vocabulary file is missing or is not a giga vocabulary."""


def as_words64(descriptors: np.ndarray) -> np.ndarray:
    """[N, 4] uint64 view of [N, 32] uint8 descriptors."""
    d = np.ascontiguousarray(descriptors, dtype=np.uint8)
    if d.ndim != 2 or d.shape[1] != DESCRIPTOR_BYTES:
        raise ValueError(f"expected [N, {DESCRIPTOR_BYTES}] uint8 binary descriptors, got shape {d.shape}")
    return d.view(np.uint64)


def hamming_to_each(a64: np.ndarray, b64: np.ndarray) -> np.ndarray:
    """[N, K] Hamming distances between rows of ``a64`` [N, 4] and a few rows ``b64`` [K, 4] (uint64)."""
    return np.bitwise_count(a64[:, None, :] ^ b64[None, :, :]).sum(-1, dtype=np.int32)


@dataclass(frozen=True)
class BowVector:
    """A sparse bag-of-words vector: sorted word ids and their L1-normalised weights."""

    words: np.ndarray  # [W] int32, sorted, unique
    weights: np.ndarray  # [W] float64, >= 0, sums to 1 (or empty)

    def __len__(self) -> int:
        return int(self.words.shape[0])


def l1_score(a: BowVector, b: BowVector) -> float:
    """DBoW2's L1 score in [0, 1]: 1 for identical vectors, 0 for no shared word."""
    _, ia, ib = np.intersect1d(a.words, b.words, assume_unique=True, return_indices=True)
    return float(np.minimum(a.weights[ia], b.weights[ib]).sum())


@dataclass(frozen=True)
class Vocabulary:
    """A trained tree: ``k`` children per node, at most ``depth`` levels below the root."""

    k: int
    depth: int
    centers: np.ndarray  # [n_nodes, 32] uint8; node 0 is the root
    first_child: np.ndarray  # [n_nodes] int32, -1 for leaves
    n_children: np.ndarray  # [n_nodes] int32
    word_of_node: np.ndarray  # [n_nodes] int32, -1 for inner nodes
    idf: np.ndarray  # [n_words] float64
    info: dict = field(default_factory=dict)  # how it was trained (recorded, not used)

    @property
    def n_words(self) -> int:
        return int(self.idf.shape[0])

    def words(self, descriptors: np.ndarray) -> np.ndarray:
        """[N] word id of each descriptor (greedy descent to the nearest child at each level)."""
        d64 = as_words64(descriptors)
        c64 = self.centers.view(np.uint64)
        node = np.zeros(len(d64), np.int64)
        slots = np.arange(self.k)
        for _ in range(self.depth):
            first = self.first_child[node]
            inner = np.flatnonzero(first >= 0)
            if not len(inner):
                break
            candidates = first[inner, None] + slots[None]  # [n, k]
            valid = slots[None] < self.n_children[node[inner], None]
            candidates = np.where(valid, candidates, first[inner, None])
            dist = np.bitwise_count(d64[inner, None, :] ^ c64[candidates]).sum(-1, dtype=np.int32)
            dist[~valid] = np.iinfo(np.int32).max
            node[inner] = candidates[np.arange(len(inner)), dist.argmin(1)]
        return self.word_of_node[node]

    def bow(self, descriptors: np.ndarray) -> BowVector:
        """The L1-normalised TF-IDF vector of one image's descriptors."""
        if len(descriptors) == 0:
            return BowVector(np.zeros(0, np.int32), np.zeros(0))
        ids, counts = np.unique(self.words(descriptors), return_counts=True)
        weights = counts / len(descriptors) * self.idf[ids]
        keep = weights > 0  # a word in every training image carries no information
        ids, weights = ids[keep], weights[keep]
        total = weights.sum()
        return BowVector(ids.astype(np.int32), weights / total if total > 0 else weights)

    # -- files -------------------------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".tmp.npz")  # written whole, then renamed: readers never see half a file
        np.savez_compressed(tmp, format=np.array(FORMAT), version=np.array(FORMAT_VERSION),
                            k=np.array(self.k), depth=np.array(self.depth), centers=self.centers,
                            first_child=self.first_child, n_children=self.n_children,
                            word_of_node=self.word_of_node, idf=self.idf, info=np.array(json.dumps(self.info)))
        tmp.replace(path)
        return path

    @classmethod
    def load(cls, path: str | Path) -> Vocabulary:
        """A giga vocabulary (``.npz``) or a DBoW2 text one (``.txt``, such as ORB-SLAM's ``ORBvoc.txt``)."""
        path = Path(path).expanduser()
        fix = "train one with `giga-vocab IMAGE_FOLDER -o FILE.npz`, or set loop.vocabulary=null for the built-in one"
        if not path.is_file():
            raise VocabularyError(f"loop.vocabulary: {path} does not exist: {fix}")
        if path.suffix == ".txt":
            from giga.loop.dbow2_text import read_dbow2_text

            try:
                return read_dbow2_text(path)
            except VocabularyError as exc:
                raise VocabularyError(f"loop.vocabulary: {exc}") from None
        try:
            with np.load(path, allow_pickle=False) as z:
                if "format" not in z.files or str(z["format"]) != FORMAT:
                    raise VocabularyError(f"loop.vocabulary: {path} is not a giga vocabulary: {fix}")
                version = int(z["version"])
                if version != FORMAT_VERSION:
                    raise VocabularyError(f"loop.vocabulary: {path} has format version {version}, this giga reads "
                                          f"{FORMAT_VERSION}: {fix}")
                vocab = cls(int(z["k"]), int(z["depth"]), z["centers"], z["first_child"], z["n_children"],
                            z["word_of_node"], z["idf"], json.loads(str(z["info"])))
        except VocabularyError:
            raise
        except Exception as exc:  # not a zip, truncated, missing arrays
            raise VocabularyError(f"loop.vocabulary: {path} is not a giga vocabulary ({type(exc).__name__}: "
                                  f"{exc}): {fix}") from None
        if vocab.centers.shape[1:] != (DESCRIPTOR_BYTES,) or vocab.centers.dtype != np.uint8:
            raise VocabularyError(f"loop.vocabulary: {path} holds centres of shape {vocab.centers.shape}, not 256-bit "
                                  f"binary words: {fix}")
        return vocab
