import numpy as np
import pytest

from giga.map.hash_lod.spatial_hash import VoxelHashTable, pack, spatial_hash, unpack


def test_pack_round_trip_and_range():
    rng = np.random.default_rng(0)
    coords = rng.integers(-(1 << 20), 1 << 20, size=(1000, 3))
    assert np.array_equal(unpack(pack(coords)), coords)
    with pytest.raises(ValueError, match="too large"):
        pack(np.array([[1 << 20, 0, 0]]))
    with pytest.raises(ValueError, match=r"\[N, 3\]"):
        pack(np.zeros((4, 2), dtype=int))


def test_spatial_hash_is_the_papers_formula():
    x, y, z = 3, -7, 11
    expected = ((x * 1) ^ ((y * 2654435761) % 2**64) ^ (z * 805459861)) % 2**64 % 2**63
    assert int(spatial_hash(np.array([[x, y, z]]))[0]) == expected


def test_insert_deduplicates_within_and_across_batches():
    table = VoxelHashTable(capacity=16)
    ids, new = table.insert(np.array([[0, 0, 0], [1, 2, 3], [0, 0, 0]]))
    assert ids[0] == ids[2] != ids[1] and list(new) == [True, True, False] and len(table) == 2
    ids2, new2 = table.insert(np.array([[1, 2, 3], [5, 5, 5]]))
    assert ids2[0] == ids[1] and list(new2) == [False, True] and len(table) == 3
    assert list(table.lookup(np.array([[5, 5, 5], [9, 9, 9]]))) == [2, -1]


def test_matches_a_python_set_through_many_rehashes():
    rng = np.random.default_rng(1)
    table, reference = VoxelHashTable(capacity=16), {}
    for _ in range(20):
        batch = rng.integers(-50, 50, size=(500, 3))
        ids, new = table.insert(batch)
        for row, i, n in zip(map(tuple, batch), ids, new, strict=True):
            if row not in reference:
                assert n
                reference[row] = len(reference)
            else:
                assert not n or reference[row] == i
            assert reference[row] == i
    assert len(table) == len(reference)
    probe = np.array(list(reference))
    assert np.array_equal(table.lookup(probe), np.array(list(reference.values())))


def test_colliding_slots_stay_distinct():
    table = VoxelHashTable(capacity=16)
    coords = np.stack([np.arange(200), np.zeros(200, int), np.zeros(200, int)], 1)  # all one row of the grid
    ids, new = table.insert(coords)
    assert new.all() and len(set(ids.tolist())) == 200
