"""DBoW2's text vocabulary format (ORB-SLAM's ORBvoc.txt): read, write, and through giga-vocab."""

from __future__ import annotations

import numpy as np
import pytest
from cli_helpers import run_cli

from giga.loop.dbow2_text import read_dbow2_text, write_dbow2_text
from giga.loop.features import extract_orb
from giga.loop.vocabulary import Vocabulary, VocabularyError

#: A tree written depth first, as DBoW2's k-means writes it: node 3 (under 1) comes before node 4's
#: siblings under 2, node 5 is a leaf one level above the others. Lines: parent, is_leaf, byte, weight.
TREE = [(0, 0, 0x00, 0.0), (0, 0, 0xFF, 0.0), (1, 1, 0x01, 0.5), (1, 1, 0x03, 0.25),
        (2, 1, 0xF0, 2.0), (2, 0, 0xFE, 0.0), (6, 1, 0xFC, 1.5), (6, 1, 0x7F, 0.75)]
#: Leaves in file order are words 0..4: nodes 3, 4, 5, 7, 8.
WEIGHTS = [0.5, 0.25, 2.0, 1.5, 0.75]


def _write_tree(path, header="2 3 0 0"):
    lines = [header] + [" ".join([str(p), str(leaf)] + [str(byte)] * 32 + [repr(w)]) for p, leaf, byte, w in TREE]
    path.write_text("\n".join(lines) + "\n")
    return path


def _brute_force_word(descriptor: np.ndarray) -> int:
    """Descend TREE the way DBoW2 does (nearest child by Hamming distance, first on ties)."""
    bits = np.unpackbits(descriptor)
    nodes = {i + 1: row for i, row in enumerate(TREE)}
    node = 0
    while True:
        children = [i for i, row in nodes.items() if row[0] == node]
        if not children:
            break
        dist = [np.count_nonzero(bits != np.unpackbits(np.full(32, nodes[c][2], np.uint8))) for c in children]
        node = children[int(np.argmin(dist))]
    leaves = [i for i, row in nodes.items() if row[1]]
    return leaves.index(node)


def test_a_depth_first_dbow2_file_reads_as_dbow2_descends_it(tmp_path):
    vocab = read_dbow2_text(_write_tree(tmp_path / "ORBvoc.txt"))
    assert (vocab.k, vocab.depth, vocab.n_words) == (2, 3, 5)
    assert np.allclose(vocab.idf, WEIGHTS)
    rng = np.random.default_rng(0)
    descriptors = np.concatenate([rng.integers(0, 256, (200, 32), dtype=np.uint8),
                                  np.array([np.full(32, row[2], np.uint8) for row in TREE])])
    assert vocab.words(descriptors).tolist() == [_brute_force_word(d) for d in descriptors]


def test_write_then_read_gives_the_same_vocabulary(vocab, street, tmp_path):
    loaded = read_dbow2_text(write_dbow2_text(vocab, tmp_path / "voc.txt"))
    for name in ("centers", "first_child", "n_children", "word_of_node"):
        assert np.array_equal(getattr(loaded, name), getattr(vocab, name)), name
    assert np.allclose(loaded.idf, vocab.idf, rtol=0, atol=1e-15)
    descriptors = extract_orb(street[1][7].image).descriptors
    a, b = loaded.bow(descriptors), vocab.bow(descriptors)
    assert np.array_equal(a.words, b.words) and np.allclose(a.weights, b.weights)
    assert Vocabulary.load(tmp_path / "voc.txt").n_words == vocab.n_words  # loop.vocabulary=FILE.txt


@pytest.mark.parametrize("content, message", [
    ("10 6\n", "first line must be 'k L scoring weighting'"),
    ("10 6 1 0\n", "scoring 1 and weighting 0; giga reads only L1 scoring"),
    ("10 6 0 0\n0 1 5 5 5\n", "cut short or malformed"),
    ("10 6 0 0\n" + " ".join(["3", "1"] + ["0"] * 33) + "\n", "parent must come before it"),
])
def test_malformed_files_name_the_file_and_what_is_wrong(tmp_path, content, message):
    path = tmp_path / "ORBvoc.txt"
    path.write_text(content)
    with pytest.raises(VocabularyError, match=f"ORBvoc.txt.*{message}"):
        read_dbow2_text(path)
    with pytest.raises(VocabularyError, match="^loop.vocabulary: "):
        Vocabulary.load(path)


def test_giga_vocab_converts_both_ways(tmp_path):
    text = _write_tree(tmp_path / "ORBvoc.txt")
    done = run_cli("giga-vocab", "--from", str(text), "-o", str(tmp_path / "v.npz"), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "5 words (2 per node, 3 levels)" in done.stdout
    done = run_cli("giga-vocab", "--from", str(tmp_path / "v.npz"), "-o", str(tmp_path / "back.txt"), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    again = read_dbow2_text(tmp_path / "back.txt")
    assert np.allclose(again.idf, WEIGHTS) and again.n_words == 5


@pytest.mark.parametrize("args, message", [
    (["--from", "nope.txt", "-o", "v.npz"], "--from nope.txt does not exist"),
    (["-o", "v.npz"], "pass either image folders to train on or --from VOCABULARY"),
    (["--from", "ORBvoc.txt", "-o", "v.bin"], "must end in .npz (giga) or .txt"),
])
def test_giga_vocab_conversion_errors_are_one_sentence(tmp_path, args, message):
    _write_tree(tmp_path / "ORBvoc.txt")
    done = run_cli("giga-vocab", *args, cwd=tmp_path)
    assert done.returncode == 2 and message in done.stderr and "Traceback" not in done.stderr
