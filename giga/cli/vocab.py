"""``giga-vocab``: train a loop-closure vocabulary from image folders, or convert one.

    giga-vocab FOLDER [FOLDER ...] -o vocab.npz [-k 10] [-L 5] [--max-images 2000] [--max-features 500]
    giga-vocab --from ORBvoc.txt -o vocab.npz      (or --from vocab.npz -o ORBvoc.txt)

Images (*.png, *.jpg, *.jpeg, searched recursively) are spread evenly over the folders' sorted
files when there are more than ``--max-images``; ORB features are extracted as ``loop=dbow`` does
(half size, not below 480 px wide). The output's suffix picks its format: ``.npz`` is giga's,
``.txt`` is DBoW2's text format, which ORB-SLAM2/3 load as their ``ORBvoc.txt``. Use either with
``giga loop=dbow loop.vocabulary=FILE``. User errors: one line on stderr, exit status 2.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import cv2
import numpy as np

SUFFIXES = (".png", ".jpg", ".jpeg")


def find_images(folders: list[str]) -> list[Path]:
    """Every image under ``folders``, sorted; a ValueError naming the folder that is missing or empty."""
    found = []
    for name in folders:
        folder = Path(name).expanduser()
        if not folder.is_dir():
            raise ValueError(f"{folder} is not a folder: pass folders of training images")
        images = sorted(p for p in folder.rglob("*") if p.suffix.lower() in SUFFIXES and p.is_file())
        if not images:
            raise ValueError(f"{folder} holds no {', '.join(SUFFIXES)} images (searched recursively)")
        found.extend(images)
    return found


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="giga-vocab", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("folders", nargs="*", help="folders of training images (searched recursively)")
    p.add_argument("--from", dest="source", help="convert this vocabulary (.npz or DBoW2 .txt) instead of training")
    p.add_argument("-o", "--output", required=True, help="vocabulary file to write: .npz (giga) or .txt (DBoW2 text)")
    p.add_argument("-k", type=int, default=10, help="branching factor of the tree (default 10)")
    p.add_argument("-L", "--depth", type=int, default=5, help="levels of the tree (default 5: up to k^5 words)")
    p.add_argument("--max-images", type=int, default=2000, help="use at most this many images, evenly spread")
    p.add_argument("--max-features", type=int, default=500, help="ORB features per image (default 500)")
    p.add_argument("--seed", type=int, default=0, help="k-means++ seed")
    return p


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    from giga.loop.vocabulary import VocabularyError

    try:
        output = Path(args.output).expanduser()
        if output.suffix not in (".npz", ".txt"):
            raise ValueError(f"--output {output} must end in .npz (giga) or .txt (DBoW2 text, ORB-SLAM's ORBvoc.txt)")
        if bool(args.source) == bool(args.folders):
            raise ValueError("pass either image folders to train on or --from VOCABULARY to convert")
        vocab = _convert(args.source) if args.source else _train(args)
    except (ValueError, VocabularyError) as exc:
        print(f"giga-vocab: error: {exc}", file=sys.stderr)
        return 2
    if output.suffix == ".txt":
        from giga.loop.dbow2_text import write_dbow2_text

        write_dbow2_text(vocab, output)
    else:
        vocab.save(output)
    print(f"giga-vocab: {vocab.n_words} words ({vocab.k} per node, {vocab.depth} levels) -> {output}")
    return 0


def _convert(source: str):
    from giga.loop.vocabulary import Vocabulary

    if not Path(source).expanduser().is_file():
        raise ValueError(f"--from {source} does not exist: pass a .npz from giga-vocab or a DBoW2 text ORBvoc.txt")
    return Vocabulary.load(source)


def _train(args):
    from giga.loop.features import OrbSettings, extract_orb
    from giga.loop.training import train_vocabulary

    if args.k < 2 or args.depth < 1 or args.max_images < 1 or args.max_features < 10:
        raise ValueError("need -k >= 2, -L >= 1, --max-images >= 1 and --max-features >= 10")
    images = find_images(args.folders)
    if len(images) > args.max_images:
        images = [images[i] for i in np.linspace(0, len(images) - 1, args.max_images).round().astype(int)]
    orb = OrbSettings(n_features=args.max_features)
    start = time.perf_counter()
    descriptors = []
    for path in images:
        image = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        if image is None:
            print(f"giga-vocab: skipping {path}: not a readable image", file=sys.stderr)
            continue
        descriptors.append(extract_orb(image, orb).descriptors)
    vocab = train_vocabulary(descriptors, k=args.k, depth=args.depth, seed=args.seed,
                             info={"source": [str(Path(f).expanduser()) for f in args.folders],
                                   "max_features": args.max_features})
    print(f"giga-vocab: trained on {len(descriptors)} images ({vocab.info['descriptors']} descriptors) in "
          f"{time.perf_counter() - start:.1f} s")
    return vocab


if __name__ == "__main__":
    raise SystemExit(main())
