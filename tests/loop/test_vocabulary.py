"""The vocabulary tree: training, files, scores and the inverted index."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from giga.loop.database import InvertedIndex
from giga.loop.features import OrbSettings, extract_orb
from giga.loop.training import train_vocabulary
from giga.loop.vocabulary import Vocabulary, VocabularyError, l1_score


@pytest.fixture(scope="module")
def street_features(street):
    _, frames = street
    return [extract_orb(f.image) for f in frames[::3]]


def test_training_is_deterministic_with_a_seed(street_features):
    sets = [f.descriptors for f in street_features[:12]]
    a = train_vocabulary(sets, k=6, depth=3, seed=3)
    b = train_vocabulary(sets, k=6, depth=3, seed=3)
    c = train_vocabulary(sets, k=6, depth=3, seed=4)
    assert np.array_equal(a.centers, b.centers) and np.array_equal(a.idf, b.idf)
    assert not np.array_equal(a.centers, c.centers)
    assert 6 < a.n_words <= 6**3
    words = a.words(sets[0])
    assert words.min() >= 0 and words.max() < a.n_words


def test_save_load_round_trip(vocab, tmp_path, street_features):
    path = vocab.save(tmp_path / "v.npz")
    loaded = Vocabulary.load(path)
    assert (loaded.k, loaded.depth, loaded.n_words) == (vocab.k, vocab.depth, vocab.n_words)
    d = street_features[5].descriptors
    assert np.array_equal(loaded.words(d), vocab.words(d))
    a, b = loaded.bow(d), vocab.bow(d)
    assert np.array_equal(a.words, b.words) and np.allclose(a.weights, b.weights)


def test_bad_files_name_the_file_and_the_fix(tmp_path):
    missing = tmp_path / "nope.npz"
    with pytest.raises(VocabularyError, match="nope.npz does not exist.*giga-vocab"):
        Vocabulary.load(missing)
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"not a zip file")
    with pytest.raises(VocabularyError, match="garbage.npz is not a giga vocabulary.*giga-vocab"):
        Vocabulary.load(garbage)
    other = tmp_path / "other.npz"
    np.savez(other, weights=np.zeros(3))
    with pytest.raises(VocabularyError, match="other.npz is not a giga vocabulary"):
        Vocabulary.load(other)


def test_l1_score_is_one_for_the_same_image_and_lower_for_others(vocab, street_features):
    bows = [vocab.bow(f.descriptors) for f in street_features]
    assert l1_score(bows[0], bows[0]) == pytest.approx(1.0)
    assert np.isclose(bows[0].weights.sum(), 1.0)
    others = [l1_score(bows[0], b) for b in bows[5:40]]  # 15-120 m further along: other places
    assert max(others) < 0.5
    assert l1_score(bows[0], bows[1]) > np.median(others)  # 3 m on: the same street seen again
    assert l1_score(bows[3], bows[10]) == pytest.approx(l1_score(bows[10], bows[3]))


def test_inverted_index_top_k_equals_brute_force(vocab, street_features):
    bows = [vocab.bow(f.descriptors) for f in street_features]
    index = InvertedIndex(vocab.n_words)
    for b in bows[:-3]:
        index.add(b)
    for query in bows[-3:]:
        brute = np.array([l1_score(query, b) for b in bows[:-3]])
        assert np.allclose(index.scores(query), brute)
        top = index.query(query, top_k=4)
        assert [i for i, _ in top] == list(np.argsort(-brute, kind="stable")[:4])
        below = index.query(query, top_k=4, below=20)
        assert all(i < 20 for i, _ in below) and len(below) == 4


def test_the_built_in_vocabulary_is_trained_once_into_the_user_cache(vocab, loop_cache):
    from giga.loop.default_vocabulary import TRAIN_SEED, default_vocabulary, default_vocabulary_path

    path = default_vocabulary_path(10, 4, OrbSettings())
    assert path.parent == Path(loop_cache) / "giga" / "vocab" and path.is_file()
    assert vocab.info["source"] == f"giga synthetic street seed {TRAIN_SEED}" and TRAIN_SEED != 0  # not the test street
    again = default_vocabulary()  # read back from the cache
    assert np.array_equal(again.centers, vocab.centers) and np.array_equal(again.idf, vocab.idf)
