"""Loop-closure retrieval: giga's vocabulary tree + inverted index against the pure-Python ``pydbow``.

Both get the same ORB descriptors (OpenCV's default 500 per image) of the synthetic street and a
vocabulary with the same branching factor and depth trained on the same images. A query is: the
image's descriptors to a bag-of-words vector, then scores against a database of N keyframes
(giga: inverted index, top-4; pydbow: its ``Database.query``, which scores every entry). Also
timed: giga's own scores by brute force (one L1 score per entry), and training both vocabularies.
``pydbow`` is a benchmark-only dependency (``pip install pydbow``; it needs only numpy).

    python experiments/bench/bench_vocabulary.py [--database 100] [--queries 10] [--k 10] [--depth 3]
"""

from __future__ import annotations

import argparse
import time

import cv2
import numpy as np
from _common import best_of, report

from giga.data.synthetic import SyntheticStreet
from giga.loop.database import InvertedIndex
from giga.loop.training import train_vocabulary
from giga.loop.vocabulary import l1_score


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--database", type=int, default=100, help="keyframes in the database")
    p.add_argument("--queries", type=int, default=10)
    p.add_argument("--train-images", type=int, default=10)
    p.add_argument("--k", type=int, default=10)
    p.add_argument("--depth", type=int, default=3)
    args = p.parse_args()
    try:
        import dbow  # pydbow
    except ImportError:
        raise SystemExit("pip install pydbow (benchmark only; it needs only numpy)") from None

    n = args.database + args.queries
    street = SyntheticStreet(n_frames=n, seed=2)
    grey = [cv2.cvtColor(street.frame(i).image, cv2.COLOR_RGB2GRAY) for i in range(n)]
    orb = cv2.ORB_create()  # pydbow's own extractor: both libraries see the same descriptors
    descriptors = [orb.detectAndCompute(g, None)[1] for g in grey]
    train = list(np.linspace(0, args.database - 1, args.train_images).astype(int))

    np.random.seed(0)  # pydbow draws from numpy's global generator
    t0 = time.perf_counter()
    py_vocab = dbow.Vocabulary([grey[i] for i in train], args.k, args.depth)
    py_train = time.perf_counter() - t0
    t0 = time.perf_counter()
    vocab = train_vocabulary([descriptors[i] for i in train], k=args.k, depth=args.depth)
    giga_train = time.perf_counter() - t0

    py_descs = [[dbow.ORB.from_cv_descriptor(d) for d in ds] for ds in descriptors]
    py_db = dbow.Database(py_vocab)
    index = InvertedIndex(vocab.n_words)
    bows = []
    for i in range(args.database):
        py_db.add(py_descs[i])
        bows.append(vocab.bow(descriptors[i]))
        index.add(bows[-1])
    queries = range(args.database, n)

    def giga_queries():
        return [index.query(vocab.bow(descriptors[q]), top_k=4) for q in queries]

    def giga_brute():
        out = []
        for q in queries:
            bow = vocab.bow(descriptors[q])
            out.append(np.array([l1_score(bow, b) for b in bows]))
        return out

    def giga_bow_only():
        return [vocab.bow(descriptors[q]) for q in queries]

    def py_queries():
        return [py_db.query(py_descs[q]) for q in queries]

    def py_bow_only():
        return [py_vocab.descs_to_bow(py_descs[q]) for q in queries]

    nq = len(queries)
    t_giga, t_brute, t_giga_bow = (best_of(f) / nq for f in (giga_queries, giga_brute, giga_bow_only))
    t_py, t_py_bow = (best_of(f, repeat=1) / nq for f in (py_queries, py_bow_only))
    report("vocabulary", {
        "database_keyframes": args.database, "queries": nq, "k": args.k, "depth": args.depth,
        "words": {"giga": vocab.n_words, "pydbow": len(py_vocab.words)},
        "train_s": {"giga": round(giga_train, 3), "pydbow": round(py_train, 3),
                    "images": args.train_images, "ratio_pydbow_over_giga": round(py_train / giga_train, 1)},
        "query_ms": {"giga_inverted_index": round(1e3 * t_giga, 3), "giga_brute_force": round(1e3 * t_brute, 3),
                     "pydbow": round(1e3 * t_py, 3)},
        "of_which_bow_ms": {"giga": round(1e3 * t_giga_bow, 3), "pydbow": round(1e3 * t_py_bow, 3)},
        "scoring_ms": {"giga_inverted_index": round(1e3 * (t_giga - t_giga_bow), 3),
                       "giga_brute_force": round(1e3 * (t_brute - t_giga_bow), 3),
                       "pydbow": round(1e3 * (t_py - t_py_bow), 3)},
        "query_ratio_pydbow_over_giga": round(t_py / t_giga, 1),
    })


if __name__ == "__main__":
    main()
