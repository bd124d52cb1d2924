"""The ORB vocabulary file ORB-SLAM3 loads: a given DBoW2 text file, a giga ``.npz`` converted, or giga's own.

ORB-SLAM3 groups features by the vocabulary node four levels above the leaves when it matches
frames, so it needs a deep tree: giga's built-in vocabulary is trained here with 6 levels (as
ORB-SLAM's own ``ORBvoc.txt``), on full-size ORB features of the synthetic street. Conversions are
cached beside giga's vocabulary cache, keyed by the source file's content.
"""

from __future__ import annotations

import logging
from pathlib import Path

from giga.errors import ConfigError
from giga.frame_cache import file_digest
from giga.loop.dbow2_text import write_dbow2_text
from giga.loop.default_vocabulary import cache_dir, default_vocabulary, default_vocabulary_path
from giga.loop.features import OrbSettings
from giga.loop.vocabulary import Vocabulary, VocabularyError

log = logging.getLogger(__name__)

#: The built-in tree: 10 children per node, 6 levels, on ORB-SLAM-like features (full size, 8 levels).
BUILT_IN = dict(k=10, depth=6, orb=OrbSettings(n_features=2000, scale=1.0, n_levels=8))
#: ORB-SLAM3 matches within nodes 4 levels above the leaves: shallower trees make those groups coarse.
MIN_DEPTH = 6


def vocabulary_file(source: str | None) -> Path:
    """The DBoW2 text file to give ORB-SLAM3 for ``tracker.vocabulary`` (None: giga's built-in one)."""
    if source is None:
        text = default_vocabulary_path(**BUILT_IN).with_suffix(".orbvoc.txt")
        if not text.is_file():
            write_dbow2_text(default_vocabulary(**BUILT_IN), text)
        return text
    path = Path(source).expanduser()
    if not path.is_file():
        raise ConfigError(f"tracker.vocabulary: {path} does not exist: give ORB-SLAM's ORBvoc.txt, a vocabulary "
                          "from `giga-vocab FOLDER -o FILE.npz -L 6`, or null for the built-in one")
    if path.suffix == ".txt":
        with path.open(encoding="ascii", errors="replace") as f:
            header = f.readline().split()
        if len(header) != 4 or not header[1].isdigit():
            raise ConfigError(f"tracker.vocabulary: {path} is not a DBoW2 text vocabulary (its first line must be "
                              "'k L scoring weighting', as in ORB-SLAM's ORBvoc.txt)")
        _check_depth(path, int(header[1]))
        return path
    if path.suffix != ".npz":
        raise ConfigError(f"tracker.vocabulary: {path} must be a DBoW2 text vocabulary (.txt) or a giga one (.npz)")
    text = cache_dir() / f"converted_{file_digest(path)}.orbvoc.txt"
    if not text.is_file():
        try:
            vocab = Vocabulary.load(path)
        except VocabularyError as exc:
            raise ConfigError(str(exc).replace("loop.vocabulary", "tracker.vocabulary")) from None
        _check_depth(path, vocab.depth)
        write_dbow2_text(vocab, text)
    return text


def _check_depth(path: Path, depth: int) -> None:
    if depth < MIN_DEPTH:
        log.warning("tracker.vocabulary: %s has %d levels; ORB-SLAM3 matches features 4 levels above the leaves "
                    "and tracks poorly with fewer than %d (train one with giga-vocab -L 6)", path, depth, MIN_DEPTH)
