"""The embedded long drive: kilometres through a procedural city grid, with exact ground truth.

The synthetic street (``giga.data.synthetic``) is one lap of one block; long-run benchmarks need
more: memory and time per frame over tens of thousands of frames, kill-and-resume, loop closure at
scale with revisits in both directions. This drive goes through a grid of ``grid.blocks_x`` x
``grid.blocks_z`` blocks (``giga.data.city_layout``), turning left and right at random at intersections,
for ``n_frames`` frames of ``step_m`` at 10 Hz; the route grows as long as the frames need. It keeps
to the right lane, so a street driven the other way is seen from the other lane. At a share
``red_lights`` of the intersections it reaches, chosen by seed, the car waits ``red_light_frames``
frames at the stop line; ``stops`` and ``speeds`` work as in the synthetic street. Rendering,
textures (functions of world position: a place looks the same when revisited) and conventions are
the street's: world y down, the camera 1.65 m above the road, the first camera is the world frame,
z-depth exact with 0 for sky, colour supersampled. Frames are rendered on demand; nothing is
precomputed but the route and the poses.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from giga.data.city_layout import MIN_SPACING, StreetGrid, centred_grid, walk
from giga.data.synthetic import RenderedSequence, driven_distances
from giga.data.synthetic_scene import Path, Scene, noise_textures, scaled
from giga.errors import DatasetError
from giga.settings import settings

WEAVE_PERIODS = (53.0, 19.0, 41.0, 17.0)  # metres driven per period of the weave and of the yaw wobble
NEAR = 50.0  # metres: the first pass of the caster; nearer rows of facades hide most of the city


@dataclass(frozen=True)
class CityGrid:
    """The city's blocks (``data.grid``)."""

    blocks_x: int = 4  # blocks of the grid across x (at least 1)
    blocks_z: int = 4  # blocks of the grid along z (at least 1)
    street_spacing: float = 72.0  # metres between the centre lines of parallel streets (at least 30)


class City(Scene):
    """The grid's buildings of one seed, and the car's poses along a route through them."""

    def __init__(self, grid: StreetGrid, route: Path, seed: int, building_height: float = 1.0):
        rng = np.random.default_rng(seed)
        buildings = scaled(grid.buildings(rng), building_height)
        noise = noise_textures(rng)
        self.wobble = rng.uniform(-1.0, 1.0, 4) * [0.15, 0.08, 0.012, 0.008]  # m, m, rad, rad
        self.grid, self.route = grid, route
        super().__init__(grid, buildings, noise)
        b = self.buildings
        self._corners = np.stack([b.x0, b.x1, b.x0, b.x1]), np.stack([b.z0, b.z0, b.z1, b.z1])  # [4, B] each

    def poses(self, s: np.ndarray) -> np.ndarray:
        """[N, 4, 4] world_T_cam after ``s`` metres: the route plus a weave in the lane and a yaw wobble,
        both functions of the distance driven that vanish at s = 0."""
        x, z, heading = self.route.at(s)
        phase = [2 * np.pi * np.asarray(s, dtype=np.float64) / period for period in WEAVE_PERIODS]
        lateral = self.wobble[0] * np.sin(phase[0]) + self.wobble[1] * np.sin(phase[1])
        yaw = heading + self.wobble[2] * np.sin(phase[2]) + self.wobble[3] * np.sin(phase[3])
        T = np.tile(np.eye(4), (len(x), 1, 1))
        T[:, 0, 0], T[:, 0, 2], T[:, 2, 0], T[:, 2, 2] = np.cos(yaw), np.sin(yaw), -np.sin(yaw), np.cos(yaw)
        T[:, 0, 3] = x + lateral * np.cos(heading)  # the camera's right is (cos, 0, -sin)
        T[:, 2, 3] = z - lateral * np.sin(heading)
        return T

    def _candidates(self, centre, forward, dx: np.ndarray, dz: np.ndarray) -> np.ndarray:
        """Those ahead that are not wholly outside the view's wedge: a city has many more boxes than a
        block, and most of them are beside or behind the camera."""
        px, pz = self._corners[0] - centre[0], self._corners[1] - centre[2]
        keep = (px * forward[0] + pz * forward[2]).max(axis=0) > 0  # not wholly behind
        for ex, ez in ((dx[0], dz[0]), (dx[-1], dz[-1])):  # the edge columns bound the wedge
            inward = np.sign(ex * forward[2] - ez * forward[0])
            keep &= (inward * (ex * pz - ez * px)).max(axis=0) > -1e-6
        return np.flatnonzero(keep) if keep.any() else np.arange(1)

    def _columns(self, centre, forward, dx, dz, top: np.float32, box: np.ndarray | None = None):
        """As the scene casts, in two passes: against the boxes within ``NEAR`` metres, then against
        all candidates only in the columns not covered to the image's top by a hit within ``NEAR``
        (those looking down a street). Farther boxes cannot matter to a covered column, so the result
        is the one-pass result, at a fraction of its cost in a city of many boxes."""
        box = self._candidates(centre, forward, dx, dz) if box is None else box
        bl = self.buildings
        gap_x = np.maximum(np.maximum(bl.x0[box] - centre[0], centre[0] - bl.x1[box]), 0.0)
        gap_z = np.maximum(np.maximum(bl.z0[box] - centre[2], centre[2] - bl.z1[box]), 0.0)
        near = box[np.hypot(gap_x, gap_z) < NEAR]
        if len(near) == 0 or len(near) == len(box):
            return super()._columns(centre, forward, dx, dz, top, box)
        first = super()._columns(centre, forward, dx, dz, top, near)
        roof, t = first[0], first[1]
        reach = t * np.hypot(dx, dz)[:, None]  # horizontal metres to each hit
        uncovered = ~((roof <= top) & (reach < NEAR)).any(axis=1)
        if not uncovered.any():
            return first
        again = super()._columns(centre, forward, dx[uncovered], dz[uncovered], top, box)
        K = max(first[0].shape[1], again[0].shape[1])
        fills = (None, np.inf, 0, 0.0, 0)  # roof lines carry their last value on; depth: no hit
        merged = [_pad(a, K, fill) for a, fill in zip(first, fills, strict=True)]
        for whole, part, fill in zip(merged, again, fills, strict=True):
            whole[uncovered] = _pad(part, K, fill)
        return tuple(merged)


class SyntheticCity(RenderedSequence):
    """A seeded drive through a city grid rendered by analytic ray casting: RGB, z-depth (0 for sky), poses."""

    name = "synthetic_city"

    def __init__(
        self,
        n_frames: int = 3000,  # frames at 10 Hz (at least 2); the route grows as long as they need (20000 works)
        width: int = 480,  # image width, pixels (at least 16)
        height: int = 144,  # image height, pixels (at least 16)
        seed: int = 0,  # the city drawn: buildings, route, red lights
        step_m: float = 1.0,  # metres driven per frame
        start: int = 0,  # the first raw frame used (0: the sequence's first)
        end: int | None = None,  # the raw frame the selection stops before (exclusive; null: the sequence's end)
        stride: int = 1,  # every this many raw frames from start (1: all)
        grid: CityGrid = CityGrid(),  # the city's blocks
        building_height: float = 1.0,  # scale of the facades' heights
        red_lights: float = 0.25,  # share of the intersections reached where the car waits at a red light
        red_light_frames: int = 30,  # frames it waits there (0: no red lights)
        stops: list | None = None,  # [[frame, length], ...]: the car waits length frames from raw frame `frame`
        # [[frame, factor], ...]: from raw frame `frame` on it drives factor * step_m per frame
        speeds: list | None = None,
    ):
        _check(n_frames >= 2, "n_frames", "must be >= 2", n_frames)
        _check(width >= 16 and height >= 16, "width, data.height", "must both be >= 16", f"{width}x{height}")
        _check(step_m > 0, "step_m", "must be > 0 metres per frame", step_m)
        blocks = settings(CityGrid, grid, "data.grid")
        _check(blocks.blocks_x >= 1 and blocks.blocks_z >= 1, "grid.blocks_x, data.grid.blocks_z",
               "must both be >= 1 (blocks of the grid)", f"{blocks.blocks_x}, {blocks.blocks_z}")
        _check(blocks.street_spacing >= MIN_SPACING, "grid.street_spacing",
               f"must be >= {MIN_SPACING:g} metres, or the blocks hold no buildings and the turns do not fit",
               blocks.street_spacing)
        _check(building_height > 0, "building_height", "must be > 0", building_height)
        _check(0 <= red_lights <= 1, "red_lights", "must be a share of the intersections in [0, 1]", red_lights)
        _check(red_light_frames >= 0, "red_light_frames", "must be >= 0 frames", red_light_frames)
        self.n_frames, self.step_m, self._size = int(n_frames), float(step_m), (int(width), int(height))
        speeds = speeds or []
        user_stops = list(stops or [])
        distances = driven_distances(self.n_frames, self.step_m, user_stops, speeds)  # [N] metres
        street_spacing = float(blocks.street_spacing)
        grid, first = centred_grid(int(blocks.blocks_x), int(blocks.blocks_z), street_spacing)
        # a red light only holds the car back: the route need not reach beyond the distance without them
        route = walk(grid, first, float(distances[-1]) + street_spacing, np.random.default_rng([seed, 1]))
        red = np.random.default_rng([seed, 2]).random(len(route.junctions)) < red_lights
        #: [frame, length] of each wait at a red light (frame: the last one before the stop line).
        self.red_light_stops: list[list[int]] = []
        for line in route.junctions[red] if red_light_frames > 0 else []:
            if line > distances[-1]:
                break
            frame = int(np.searchsorted(distances, line, side="right")) - 1
            self.red_light_stops.append([frame, int(red_light_frames)])
            distances = driven_distances(self.n_frames, self.step_m, user_stops + self.red_light_stops, speeds)
        self.distances, self.route = distances, route
        self.city = City(grid, route, int(seed), float(building_height))
        super().__init__(start, end, stride)

    @property
    def route_length_m(self) -> float:
        """The distance driven from the first frame to the last."""
        return float(self.distances[-1])

    @property
    def scene(self) -> City:
        return self.city


def _pad(columns: np.ndarray, K: int, fill: float | None) -> np.ndarray:
    """[W, K] from [W, k <= K], as one cast over more columns leaves them: ``fill`` after the hits,
    or (None) the last value repeated."""
    W, k = columns.shape
    tail = np.repeat(columns[:, -1:], K - k, axis=1) if fill is None else np.full((W, K - k), fill, columns.dtype)
    return np.concatenate([columns, tail], axis=1)


def _check(ok: bool, key: str, rule: str, got) -> None:
    if not ok:
        raise DatasetError(f"data.{key} {rule}, got {got}")
