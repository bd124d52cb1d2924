"""DBoW2's text vocabulary format (ORB-SLAM's ``ORBvoc.txt``): read it into a giga vocabulary, write one out.

The format: a header line ``k L scoring weighting``, then one line per node after the root, in
node-id order: ``parent is_leaf b0 ... b31 weight``, the 32 bytes of the node's ORB descriptor as
integers and the node's weight (the IDF for a leaf, 0 for inner nodes). A leaf's word id is its
rank among the leaves in file order. giga scores as DBoW2 with L1 scoring and TF-IDF weighting
(scoring 0, weighting 0), the only combination it reads.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from giga.atomic import replacing
from giga.loop.vocabulary import DESCRIPTOR_BYTES, Vocabulary, VocabularyError

L1_NORM, TF_IDF = 0, 0
FIELDS = 3 + DESCRIPTOR_BYTES  # parent, is_leaf, descriptor bytes, weight


def read_dbow2_text(path: str | Path) -> Vocabulary:
    """A DBoW2 text vocabulary (``ORBvoc.txt``) as a :class:`Vocabulary`; VocabularyError names what is wrong."""
    path = Path(path).expanduser()
    if not path.is_file():
        raise VocabularyError(f"{path} does not exist: pass an ORB-SLAM ORBvoc.txt (DBoW2 text) vocabulary")
    with open(path, encoding="ascii", errors="replace") as f:
        header = f.readline().split()
        body = f.read()
    if len(header) != 4 or not all(h.lstrip("-").isdigit() for h in header):
        raise VocabularyError(f"{path}: the first line must be 'k L scoring weighting' (a DBoW2 text vocabulary), "
                              f"got {' '.join(header)[:60]!r}")
    k, depth, scoring, weighting = (int(h) for h in header)
    if (scoring, weighting) != (L1_NORM, TF_IDF):
        raise VocabularyError(f"{path}: scoring {scoring} and weighting {weighting}; giga reads only L1 scoring with "
                              "TF-IDF weights (0 0), as ORB-SLAM's vocabularies are")
    values = np.fromstring(body, dtype=np.float64, sep=" ")  # parsed in C: ORBvoc.txt holds 38 million numbers
    if values.size % FIELDS:
        raise VocabularyError(f"{path}: node lines must hold {FIELDS} numbers each (parent, is_leaf, "
                              f"{DESCRIPTOR_BYTES} descriptor bytes, weight); the file is cut short or malformed")
    rows = values.reshape(-1, FIELDS)
    parents = rows[:, 0].astype(np.int64)
    ids = np.arange(1, len(rows) + 1)
    if len(rows) == 0 or (parents < 0).any() or (parents >= ids).any():
        raise VocabularyError(f"{path}: every node's parent must come before it in the file")
    return _breadth_first(k, depth, parents, rows[:, 1] > 0, rows[:, 2:-1], rows[:, -1],
                          {"source": str(path), "format": "DBoW2 text"})


def _breadth_first(k, depth, parents, is_leaf, descriptors, weights, info) -> Vocabulary:
    """Renumber DBoW2's nodes (root 0 implicit, file node i is id i + 1) breadth first, children contiguous."""
    n = len(parents) + 1
    children: list[list[int]] = [[] for _ in range(n)]
    for node, parent in enumerate(parents, start=1):
        children[parent].append(node)
    leaf = np.concatenate([[False], is_leaf])
    word_of_file_node = np.full(n, -1, np.int64)
    word_of_file_node[leaf] = np.arange(int(leaf.sum()))  # DBoW2's word ids: leaves in file order
    order, first_child, n_children = [0], np.full(n, -1, np.int32), np.zeros(n, np.int32)
    position = 0
    while position < len(order):  # nodes are visited in the order they are numbered
        below = children[order[position]]
        if below:
            first_child[position], n_children[position] = len(order), len(below)
            order.extend(below)
        position += 1
    order = np.array(order)
    centers = np.zeros((n, DESCRIPTOR_BYTES), np.uint8)
    centers[1:] = np.clip(descriptors, 0, 255).astype(np.uint8)
    idf = np.zeros(int(leaf.sum()))
    idf[word_of_file_node[leaf]] = np.concatenate([[0.0], weights])[leaf]
    return Vocabulary(k, depth, centers[order], first_child, n_children, word_of_file_node[order].astype(np.int32),
                      idf, info)


def write_dbow2_text(vocab: Vocabulary, path: str | Path) -> Path:
    """Write ``vocab`` as a DBoW2 text vocabulary that ORB-SLAM2/3 load as their ``ORBvoc.txt``."""
    path = Path(path).expanduser()
    path.parent.mkdir(parents=True, exist_ok=True)
    parent = np.zeros(len(vocab.centers), np.int64)
    for node in np.flatnonzero(vocab.first_child >= 0):
        first = vocab.first_child[node]
        parent[first:first + vocab.n_children[node]] = node
    is_leaf = vocab.first_child < 0
    weight = np.where(is_leaf, vocab.idf[np.maximum(vocab.word_of_node, 0)], 0.0)
    with replacing(path) as tmp, open(tmp, "w", encoding="ascii") as f:
        f.write(f"{vocab.k} {vocab.depth} {L1_NORM} {TF_IDF}\n")
        for node in range(1, len(vocab.centers)):  # breadth first: a parent always precedes its children
            descriptor = " ".join(map(str, vocab.centers[node].tolist()))
            f.write(f"{parent[node]} {int(is_leaf[node])} {descriptor} {weight[node]:.17g}\n")
    return path
