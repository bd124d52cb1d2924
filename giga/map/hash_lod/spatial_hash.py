"""A voxel hash table: integer grid coordinates -> anchor ids, deduplicated in constant time.

The table is open-addressed with linear probing and vectorised in numpy, so inserting a batch of
points costs a few passes over the batch, independent of how many voxels the table already holds
(the paper's "deduplicate in constant time"). Keys are the integer voxel coordinates themselves,
packed into one int64 (21 bits per axis), so two voxels never share a key; the paper's spatial
hash (primes 1, 2654435761, 805459861, mod 2^63), mixed, picks the slot. The reference hashes float
coordinates, where distinct voxels can collide.
"""

from __future__ import annotations

import numpy as np

from giga.checkpoint import Stateful

PRIMES = np.array([1, 2654435761, 805459861], dtype=np.uint64)
_AXIS_BITS = 21
_OFFSET = 1 << (_AXIS_BITS - 1)  # coordinates in [-2^20, 2^20): +-104 km at 0.1 m voxels
_EMPTY = np.int64(-1)
_MAX_LOAD = 0.5


def spatial_hash(coords: np.ndarray) -> np.ndarray:
    """The paper's hash of integer voxel coordinates [N, 3]: (x*p1 ^ y*p2 ^ z*p3) mod 2^63, [N] uint64."""
    c = coords.astype(np.int64).view(np.uint64)  # two's complement wrap, as in the C++ original
    h = (c[:, 0] * PRIMES[0]) ^ (c[:, 1] * PRIMES[1]) ^ (c[:, 2] * PRIMES[2])
    return h & np.uint64((1 << 63) - 1)


def _mix(h: np.ndarray) -> np.ndarray:
    """MurmurHash3's 64-bit finaliser. The spatial hash keeps neighbouring x in neighbouring low
    bits (x is multiplied by 1), which under linear probing piles whole grid rows into one run of
    slots; mixing before masking spreads them without changing the hash itself."""
    with np.errstate(over="ignore"):
        h = h ^ (h >> np.uint64(33))
        h = h * np.uint64(0xFF51AFD7ED558CCD)
        h = h ^ (h >> np.uint64(33))
        h = h * np.uint64(0xC4CEB9FE1A85EC53)
        return h ^ (h >> np.uint64(33))


def pack(coords: np.ndarray) -> np.ndarray:
    """[N, 3] int voxel coordinates -> [N] int64 keys, exact; ValueError when out of range."""
    c = np.asarray(coords, dtype=np.int64)
    if c.ndim != 2 or c.shape[1] != 3:
        raise ValueError(f"voxel coordinates must be [N, 3], got {c.shape}")
    if c.size and (c.min() < -_OFFSET or c.max() >= _OFFSET):
        raise ValueError(f"voxel coordinates must lie in [-{_OFFSET}, {_OFFSET}): the map is too large "
                         "for its finest voxel size")
    s = c + _OFFSET
    return (s[:, 0] << (2 * _AXIS_BITS)) | (s[:, 1] << _AXIS_BITS) | s[:, 2]


def unpack(keys: np.ndarray) -> np.ndarray:
    """Inverse of ``pack``: [N] int64 -> [N, 3] int64."""
    mask = (1 << _AXIS_BITS) - 1
    return np.stack([(keys >> (2 * _AXIS_BITS)) & mask, (keys >> _AXIS_BITS) & mask, keys & mask], 1) - _OFFSET


class VoxelHashTable(Stateful):
    """Maps voxel coordinates to dense ids 0..n-1 in insertion order."""

    STATE = ("_keys", "_ids", "_mask", "_n")

    def __init__(self, capacity: int = 1 << 12):
        self._alloc(max(16, 1 << int(np.ceil(np.log2(capacity)))))
        self._n = 0

    def _alloc(self, capacity: int) -> None:
        self._keys = np.full(capacity, _EMPTY, dtype=np.int64)
        self._ids = np.zeros(capacity, dtype=np.int64)
        self._mask = np.uint64(capacity - 1)

    def __len__(self) -> int:
        return self._n

    @property
    def capacity(self) -> int:
        return len(self._keys)

    def reserve(self, n: int) -> None:
        """Grow so that ``n`` voxels fit without a rehash during later inserts."""
        if n > _MAX_LOAD * self.capacity:
            self._rehash(1 << int(np.ceil(np.log2(n / _MAX_LOAD))))

    def _rehash(self, capacity: int) -> None:
        used = self._keys != _EMPTY
        keys, ids = self._keys[used], self._ids[used]
        self._alloc(capacity)
        self._place(keys, ids)

    def _slots(self, keys: np.ndarray) -> np.ndarray:
        return (_mix(spatial_hash(unpack(keys))) & self._mask).astype(np.int64)

    def _find(self, keys: np.ndarray, slots: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(slot, found) per key, probing from ``slots``: the slot holding it, or the empty slot
        where its probe ended."""
        slots = slots.copy()
        found = np.zeros(len(keys), dtype=bool)
        pending = np.arange(len(keys))
        mask = int(self._mask)
        while len(pending):
            held = self._keys[slots[pending]]
            hit = held == keys[pending]
            found[pending[hit]] = True
            open_ = held == _EMPTY
            pending = pending[~(hit | open_)]
            slots[pending] = (slots[pending] + 1) & mask
        return slots, found

    def _place(self, keys: np.ndarray, ids: np.ndarray, slots: np.ndarray | None = None) -> None:
        """Write distinct keys known to be absent. When several probes end on one empty slot, one
        write lands; reading the slot back tells which, and the others probe on."""
        pending = np.arange(len(keys))
        mask = int(self._mask)
        slots = self._slots(keys) if slots is None else slots.copy()
        while len(pending):
            s = slots[pending]
            free = self._keys[s] == _EMPTY
            self._keys[s[free]] = keys[pending[free]]
            landed = self._keys[s] == keys[pending]
            self._ids[s[landed]] = ids[pending[landed]]
            pending = pending[~landed]
            slots[pending] = (slots[pending] + 1) & mask

    def insert(self, coords: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Insert voxels [N, 3]; returns (id [N] of each row, is_new [N]: the row created its voxel).

        Rows repeating a voxel (in the batch or already in the table) get the existing id; among
        equal new rows the first one counts as new.
        """
        keys = pack(coords)
        unique, first_row, inverse = np.unique(keys, return_index=True, return_inverse=True)
        self.reserve(self._n + len(unique))
        start = self._slots(unique)
        slots, found = self._find(unique, start)
        ids = np.where(found, self._ids[slots], -1)
        new = np.flatnonzero(~found)
        new = new[np.argsort(first_row[new])]  # ids follow the rows' order of first appearance
        new_ids = self._n + np.arange(len(new))
        ids[new] = new_ids
        self._place(unique[new], new_ids, start[new])
        self._n += len(new_ids)
        is_new = np.zeros(len(keys), dtype=bool)
        is_new[first_row[new]] = True
        return ids[inverse], is_new

    def lookup(self, coords: np.ndarray) -> np.ndarray:
        """Id of each voxel [N, 3], -1 where absent."""
        keys = pack(coords)
        slots, found = self._find(keys, self._slots(keys))
        return np.where(found, self._ids[slots], -1)

    def contains(self, coords: np.ndarray) -> np.ndarray:
        return self.lookup(coords) >= 0
