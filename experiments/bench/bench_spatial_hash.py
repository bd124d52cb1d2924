"""Voxel hash insertion: 100k points into a level holding 10M anchors vs one holding 100k.

Constant-time deduplication means the two insertions cost about the same. Half of each batch
repeats voxels already in the table (as consecutive keyframes overlap), half is new.

    python experiments/bench/bench_spatial_hash.py [--big 10000000]
"""

from __future__ import annotations

import argparse

import numpy as np
from _common import best_of, report

from giga.map.hash_lod.spatial_hash import VoxelHashTable

BATCH = 100_000


def filled(n: int, rng) -> tuple[VoxelHashTable, np.ndarray]:
    """A table with ``n`` distinct voxels of a street-like slab, and those voxels."""
    side = int(np.ceil(np.sqrt(n / 4)))
    grid = np.stack(np.meshgrid(np.arange(side), np.arange(4), np.arange(side), indexing="ij"), -1).reshape(-1, 3)
    voxels = grid[rng.permutation(len(grid))[:n]] - side // 2
    table = VoxelHashTable()
    table.reserve(n + 4 * BATCH)  # the timed insert must not include a rehash
    for chunk in np.array_split(voxels, max(1, n // 1_000_000)):
        table.insert(chunk)
    return table, voxels


def batch(voxels: np.ndarray, rng) -> np.ndarray:
    old = voxels[rng.integers(0, len(voxels), BATCH // 2)]
    new = rng.integers(-(1 << 19), 1 << 19, size=(BATCH - BATCH // 2, 3))
    return np.concatenate([old, new])


def timed_insert(table_and_voxels, rng) -> float:
    table, voxels = table_and_voxels
    points = [batch(voxels, rng) for _ in range(3)]
    it = iter(points)
    return best_of(lambda: table.insert(next(it)), repeat=3)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--big", type=int, default=10_000_000)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    t_small = timed_insert(filled(BATCH, rng), rng)
    t_big = timed_insert(filled(args.big, rng), rng)
    report("spatial_hash", {
        "batch": BATCH, "small_table": BATCH, "big_table": args.big,
        "insert_ms_small": round(1e3 * t_small, 2), "insert_ms_big": round(1e3 * t_big, 2),
        "ratio_big_over_small": round(t_big / t_small, 2), "target_ms": 50, "target_ratio": 1.5,
    })


if __name__ == "__main__":
    main()
