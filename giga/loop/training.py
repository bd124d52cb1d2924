"""Training a vocabulary tree: hierarchical k-majority (k-medians on bits) with k-means++ seeding.

As in DBoW2: the root's descriptors are split into ``k`` clusters under Hamming distance, each
cluster's centre is the bitwise majority of its members, and every cluster is split again until
``depth`` levels or until it holds no more than ``k`` descriptors. IDF weights are
``log(N / n_w)`` over the ``N`` training images, ``n_w`` of which contain word ``w``.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Sequence

import numpy as np

from giga.loop.vocabulary import Vocabulary, as_words64, hamming_to_each


def _seed_centres(d64: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """k-means++: each new centre drawn with probability proportional to its squared distance."""
    chosen = [int(rng.integers(len(d64)))]
    nearest = hamming_to_each(d64, d64[chosen]).min(1).astype(np.float64)
    while len(chosen) < k:
        weights = nearest**2
        total = weights.sum()
        if total == 0:  # every remaining descriptor equals a centre
            break
        pick = int(rng.choice(len(d64), p=weights / total))
        chosen.append(pick)
        nearest = np.minimum(nearest, hamming_to_each(d64, d64[[pick]])[:, 0])
    return d64[chosen].copy()


def _majority(bits: np.ndarray) -> np.ndarray:
    """[32] uint8: the bitwise majority of [n, 256] unpacked bits (ties set the bit, as DBoW2)."""
    return np.packbits(2 * bits.sum(0, dtype=np.int64) >= len(bits))


def kmajority(descriptors: np.ndarray, k: int, rng: np.random.Generator,
              iterations: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """Cluster [n, 32] uint8 descriptors: (assignment [n], centres [c, 32] uint8), c <= k."""
    d64 = as_words64(descriptors)
    centres = _seed_centres(d64, k, rng)
    bits = np.unpackbits(descriptors, axis=1)
    assign = None
    for _ in range(iterations):
        new = hamming_to_each(d64, centres).argmin(1)
        if assign is not None and np.array_equal(new, assign):
            break
        assign = new
        packed = np.stack([_majority(bits[assign == c]) if np.any(assign == c) else centres[c].view(np.uint8)
                           for c in range(len(centres))])
        centres = np.ascontiguousarray(packed).view(np.uint64)
    assign = hamming_to_each(d64, centres).argmin(1)  # consistent with the final centres
    return assign, np.ascontiguousarray(centres).view(np.uint8).reshape(-1, 32)


def train_vocabulary(descriptor_sets: Sequence[np.ndarray], k: int = 10, depth: int = 4, seed: int = 0,
                     iterations: int = 10, info: dict | None = None) -> Vocabulary:
    """A vocabulary from the descriptors of each training image ([n_i, 32] uint8 each)."""
    if k < 2 or depth < 1:
        raise ValueError(f"a vocabulary needs k >= 2 and depth >= 1, got k={k}, depth={depth}")
    sets = [np.asarray(d, np.uint8).reshape(-1, 32) for d in descriptor_sets]
    sets = [d for d in sets if len(d)]
    if not sets or sum(len(d) for d in sets) < k:
        raise ValueError(f"too few descriptors to train a vocabulary with k={k}: "
                         f"{sum(len(d) for d in sets)} from {len(sets)} images")
    start = time.perf_counter()
    rng = np.random.default_rng(seed)
    data = np.concatenate(sets)
    centres, first_child, n_children = [np.zeros(32, np.uint8)], [-1], [0]
    queue = deque([(0, np.arange(len(data)), 0)])  # breadth first: children of a node get contiguous ids
    while queue:
        node, members, level = queue.popleft()
        if level == depth or len(members) <= k:
            continue
        assign, child_centres = kmajority(data[members], k, rng, iterations)
        used = [c for c in range(len(child_centres)) if np.any(assign == c)]
        if len(used) < 2:  # cannot split (identical descriptors)
            continue
        first_child[node], n_children[node] = len(centres), len(used)
        for c in used:
            queue.append((len(centres), members[assign == c], level + 1))
            centres.append(child_centres[c])
            first_child.append(-1)
            n_children.append(0)
    first = np.array(first_child, np.int32)
    word_of_node = np.full(len(first), -1, np.int32)
    leaves = np.flatnonzero(first < 0)
    word_of_node[leaves] = np.arange(len(leaves), dtype=np.int32)
    tree = Vocabulary(k, depth, np.stack(centres), first, np.array(n_children, np.int32), word_of_node,
                      np.zeros(len(leaves)))
    images_with = np.zeros(len(leaves))
    for d in sets:
        images_with[np.unique(tree.words(d))] += 1
    idf = np.log(len(sets) / np.maximum(images_with, 1))
    meta = {"k": k, "depth": depth, "seed": seed, "images": len(sets), "descriptors": int(len(data)),
            "words": int(len(leaves)), "train_s": round(time.perf_counter() - start, 3), **(info or {})}
    return Vocabulary(k, depth, tree.centers, first, tree.n_children, word_of_node, idf, meta)
