"""The vocabulary giga uses when ``loop.vocabulary`` is null: trained from its own synthetic street.

Nothing is downloaded. The street is rendered with a seed other than the default sequence's, so
the vocabulary never saw the images it is tested on, and the result is cached under the user cache
directory (``$XDG_CACHE_HOME/giga/vocab``, else ``~/.cache/giga/vocab``), keyed by every parameter
that changes it. Training takes a few seconds.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

from giga.loop.features import OrbSettings, extract_orb
from giga.loop.training import train_vocabulary
from giga.loop.vocabulary import FORMAT_VERSION, Vocabulary, VocabularyError

log = logging.getLogger(__name__)

TRAIN_SEED = 1  # the default sequence is seed 0
TRAIN_FRAMES = 150
TRAIN_EVERY = 3  # every third frame: 50 images


def cache_dir() -> Path:
    root = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(root) / "giga" / "vocab"


def default_vocabulary_path(k: int, depth: int, orb: OrbSettings) -> Path:
    key = (f"synthetic_s{TRAIN_SEED}_n{TRAIN_FRAMES}e{TRAIN_EVERY}_k{k}_L{depth}_orb{orb.n_features}"
           f"_f{orb.fast_threshold}_l{orb.n_levels}_x{orb.scale:g}w{orb.min_width}_v{FORMAT_VERSION}")
    return cache_dir() / f"{key}.npz"


def default_vocabulary(k: int = 10, depth: int = 4, orb: OrbSettings = OrbSettings()) -> Vocabulary:
    """The cached built-in vocabulary, trained on first use."""
    path = default_vocabulary_path(k, depth, orb)
    if path.is_file():
        try:
            return Vocabulary.load(path)
        except VocabularyError:  # a damaged cache entry is rebuilt, not fatal
            log.warning("rebuilding the damaged cached vocabulary %s", path)
    from giga.data.synthetic import SyntheticStreet

    street = SyntheticStreet(n_frames=TRAIN_FRAMES, seed=TRAIN_SEED)
    descriptors = [extract_orb(street.frame(i).image, orb).descriptors for i in range(0, TRAIN_FRAMES, TRAIN_EVERY)]
    vocab = train_vocabulary(descriptors, k=k, depth=depth, seed=0,
                             info={"source": f"giga synthetic street seed {TRAIN_SEED}"})
    try:
        vocab.save(path)
        log.info("trained the built-in loop vocabulary (%d words, %.1f s) -> %s", vocab.n_words,
                 vocab.info["train_s"], path)
    except OSError as exc:  # a read-only home still runs, it just trains again next time
        log.warning("could not cache the loop vocabulary at %s: %s", path, exc)
    return vocab
