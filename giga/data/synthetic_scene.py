"""Procedural streets and their analytic ray caster, behind the synthetic sequences.

A ``Scene`` renders axis-aligned box buildings standing on the plane ``y = GROUND_Y`` (world y
points down, the camera rides 1.65 m above the road like KITTI's); whatever no ray hits is sky,
infinitely far. Where the roads run comes from a road network (``Roads``: road coordinates of any
ground point) and where the car drives from a path (``Path``), so that one renderer serves both
the block of ``Street`` (a ring road, which is both its network and its path) and the street grid
of ``giga.data.synthetic_city``. In ``Street`` the ring road (a rounded rectangle) is lined on both
sides with buildings; optionally a ring of hills far around the block (``hills_distance``) and
lower buildings (``building_height``) give views with distant content: a long street, for the
level-of-detail experiments; the defaults draw neither.
Layout, colours and noise all come from one seed, and textures are functions of world position,
so a place looks the same whenever it is revisited while different places differ (window rhythms,
blinds, shop signs, paint).

The camera only yaws: then every image column is a vertical plane of rays with one horizontal
direction, buildings are intersected per column in 2D, and only the choice among a column's hits
(the nearest one whose roof is above the ray) and the texturing run per pixel. Ray parameters are
z-depths, so the depth map is exact by construction.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Protocol

import cv2
import numpy as np

from giga.types import Intrinsics

GROUND_Y = 1.65  # metres from the camera down to the road
LANE = 3.5  # the car drives in the middle of the right lane of a two-lane road
KERB = 0.25
SIDEWALK = 2.5
ROAD_RIGHT, ROAD_LEFT = -LANE / 2, 1.5 * LANE  # road edges, in signed distance from the path
INNER_FACADE = ROAD_RIGHT - KERB - SIDEWALK  # building lines, before each building's setback
OUTER_FACADE = ROAD_LEFT + KERB + SIDEWALK
LAP_DRIFT = 0.4  # metres the car moves left per lap
NOISE_SIZE = 512  # texels of the tileable noise textures
SUPERSAMPLE = 1.5  # colour samples per pixel side, averaged down: light antialiasing within budget
FACE_SHADE = np.array([0.95, 0.70, 0.85, 0.60], np.float32)  # faces looking -x, +x, -z, +z
WALL_COLOURS = np.array([  # render, brick, sandstone, concrete, pastels, dark brick, ...
    [0.82, 0.76, 0.64], [0.62, 0.32, 0.24], [0.78, 0.64, 0.44], [0.62, 0.62, 0.60], [0.86, 0.84, 0.78],
    [0.56, 0.66, 0.72], [0.74, 0.56, 0.52], [0.44, 0.30, 0.26], [0.70, 0.74, 0.60], [0.90, 0.78, 0.56],
], np.float32)
STYLE = ("floor_h", "ground_h", "bay", "win_w", "win_h", "noise_u", "noise_v", "key", "height", "stone", "course")
WALL, FRAME, GLASS, LIT, BLIND, SIGN, LETTER, SHOP, DOOR = range(9)  # facade materials
N_MATERIALS = 9
ROAD, PAVEMENT, KERBSTONE = range(3)
GROUND_TINTS = np.array([[1.0, 1.0, 1.03], [1.0, 0.96, 0.9], [1.0, 1.0, 1.0]], np.float32).T


def _drive(x, z, heading, curvature: float, d):
    """Where driving ``d`` metres at constant ``curvature`` from (x, z, heading) ends."""
    if curvature == 0:
        return x + d * np.sin(heading), z + d * np.cos(heading), heading + 0 * d
    end = heading + curvature * d
    return x + (np.cos(heading) - np.cos(end)) / curvature, z + (np.sin(end) - np.sin(heading)) / curvature, end


class Roads(Protocol):
    """A road network as the ground shader sees it."""

    def road_coords(self, x: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(signed distance across the road, positive to the left of the lane the car drives, so that
        the road spans [ROAD_RIGHT, ROAD_LEFT] and kerb and pavement lie beyond; a coordinate along it)."""


class Path(Protocol):
    """Where the car drives."""

    def at(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World (x, z, heading) after driving ``s`` metres; heading 0 looks along +z, +pi/2 along +x."""


@dataclass(frozen=True)
class Ring:
    """The car's path: a rounded rectangle driven with right turns from the origin heading +z.

    Local coordinates are centred on the block (which lies to the car's right); ``hx``, ``hz``
    are the half sizes of the rectangle whose corners are the centres of the turns of radius ``r``.
    """

    hx: float
    hz: float
    r: float

    @classmethod
    def with_perimeter(cls, perimeter: float, aspect: float = 1.875) -> Ring:
        """The ring of a given length whose long sides (along z) are ``aspect`` times its short ones."""
        r = perimeter / (4 * 0.8 * (1 + aspect) + 2 * np.pi)
        return cls(0.8 * r, 0.8 * aspect * r, r)

    @property
    def centre_x(self) -> float:
        return self.hx + self.r

    @property
    def perimeter(self) -> float:
        return 4 * (self.hx + self.hz) + 2 * np.pi * self.r

    def at(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World (x, z, heading) after driving ``s`` metres; heading 0 looks along +z."""
        s = np.mod(np.asarray(s, dtype=np.float64), self.perimeter)
        x, z, heading = np.zeros_like(s), np.zeros_like(s), np.zeros_like(s)
        state, s0 = (-self.centre_x, 0.0, 0.0), 0.0
        for i, side in enumerate([self.hz, 2 * self.hx, 2 * self.hz, 2 * self.hx, self.hz]):
            for length, k in ([(np.pi / 2 * self.r, 1.0 / self.r)] if i else []) + [(side, 0.0)]:
                m = (s >= s0) & (s <= s0 + length)
                x[m], z[m], heading[m] = _drive(*state, k, s[m] - s0)
                state, s0 = _drive(*state, k, length), s0 + length
        return x + self.centre_x, z, heading

    def road_coords(self, x: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(signed distance from the path, positive outside the ring; a coordinate along it)."""
        qx, qz = np.abs(x - self.centre_x) - self.hx, np.abs(z) - self.hz
        corner = (qx > 0) & (qz > 0)
        dist = np.hypot(np.maximum(qx, 0), np.maximum(qz, 0)) + np.minimum(np.maximum(qx, qz), 0) - self.r
        along = np.where(corner, self.r * np.arctan2(qz, qx), np.where(qx > qz, z, x))
        return dist, along


@dataclass(frozen=True)
class Buildings:
    """Axis-aligned boxes standing on the ground, and how their facades look."""

    x0: np.ndarray  # [B] footprint, world metres
    x1: np.ndarray
    z0: np.ndarray
    z1: np.ndarray
    height: np.ndarray  # [B] metres above the road
    style: np.ndarray  # [len(STYLE), B] float32: storey and window sizes, noise offsets, hash key
    palette: np.ndarray  # [3, B * N_MATERIALS] float32: colour of material m of box b at b * N_MATERIALS + m

    def face_length(self, box: np.ndarray, face: np.ndarray) -> np.ndarray:
        return np.where(face < 2, self.z1[box] - self.z0[box], self.x1[box] - self.x0[box]).astype(np.float32)


def row_of_boxes(rng, along: tuple[float, float], line: float, outward: int, axis: int,
                 setback: float, depth: tuple[float, float], height: tuple[float, float]) -> list[list[float]]:
    """Boxes filling ``along`` with facades on ``line`` (plus a setback), extending ``outward``.

    ``axis`` 0: the facade is a plane x = const (the row runs along z); 1: z = const.
    """
    lo, hi = along
    if hi - lo < 2.0:
        return []
    widths = rng.uniform(4.0, 11.0, size=int((hi - lo) / 4.0) + 1)
    widths = widths[: max(1, int(np.searchsorted(np.cumsum(widths), hi - lo)))]
    edges = lo + np.concatenate([[0.0], np.cumsum(widths)]) * (hi - lo) / widths.sum()
    boxes = []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        front = line + outward * rng.uniform(0.0, setback)
        back = front + outward * rng.uniform(*depth)
        across = sorted((front, back))
        box = [*across, a, b] if axis == 0 else [a, b, *across]
        boxes.append(box + [rng.uniform(*height)])
    return boxes


def make_buildings(ring: Ring, rng: np.random.Generator) -> Buildings:
    """Rows of buildings outside and inside the ring, and a pavilion in each inner corner."""
    cx, hx, hz, r = ring.centre_x, ring.hx, ring.hz, ring.r
    xo, zo = hx + r + OUTER_FACADE, hz + r + OUTER_FACADE  # outer building lines (local)
    xi, zi = hx + r + INNER_FACADE, hz + r + INNER_FACADE  # inner building lines
    outer = dict(setback=2.0, depth=(6.0, 12.0), height=(7.0, 24.0))
    inner = dict(setback=1.5, depth=(5.0, 9.0), height=(6.0, 18.0))  # overlaps inside the block are hidden
    boxes = []
    for sign in (-1, 1):  # the left/right sides run along z, the far/near sides along x
        boxes += row_of_boxes(rng, (-(zo + 12.0), zo + 12.0), sign * xo, sign, 0, **outer)
        boxes += row_of_boxes(rng, (-xo, xo), sign * zo, sign, 1, **outer)
        boxes += row_of_boxes(rng, (-hz, hz), sign * xi, -sign, 0, **inner)
        boxes += row_of_boxes(rng, (-hx, hx), sign * zi, -sign, 1, **inner)
    half = 0.8 * (r + INNER_FACADE) / np.sqrt(2.0)  # keeps the pavilion's corner off the pavement
    if half > 1.0:
        for sx in (-1, 1):
            for sz in (-1, 1):
                boxes.append([sx * hx - half, sx * hx + half, sz * hz - half, sz * hz + half, rng.uniform(4.0, 9.0)])
    b = np.array(boxes)
    b[:, :2] += cx
    return furnish(b, rng)


def furnish(b: np.ndarray, rng: np.random.Generator) -> Buildings:
    """Buildings of boxes ``b`` [B, 5] (x0, x1, z0, z1, height) with seeded styles and colours."""
    n = len(b)
    style = np.stack([
        rng.uniform(2.8, 3.6, n), rng.uniform(3.6, 4.6, n), rng.uniform(1.8, 3.2, n), rng.uniform(0.40, 0.70, n),
        rng.uniform(0.40, 0.62, n), rng.uniform(0, NOISE_SIZE, n), rng.uniform(0, NOISE_SIZE, n),
        rng.integers(0, 2**22, n), b[:, 4], rng.uniform(0.08, 0.2, n) * (rng.uniform(size=n) < 0.5),
        rng.uniform(0.25, 0.45, n),
    ]).astype(np.float32)
    sign = rng.uniform(0.1, 0.9, (n, 3)) ** 1.5
    palette = np.empty((n, N_MATERIALS, 3), np.float32)
    palette[:, WALL] = np.clip(WALL_COLOURS[rng.integers(len(WALL_COLOURS), size=n)] + rng.normal(0, 0.04, (n, 3)),
                               0.05, 1.0)
    palette[:, FRAME] = rng.choice([0.22, 0.55, 0.9], size=n)[:, None] * [1.0, 0.98, 0.95]
    palette[:, GLASS] = [0.85, 0.95, 1.1]
    palette[:, LIT] = [0.80, 0.70, 0.42]
    palette[:, BLIND] = [1.0, 0.97, 0.9]
    palette[:, SIGN], palette[:, LETTER] = sign, 1.0 - 0.8 * sign
    palette[:, SHOP] = [0.9, 1.0, 1.1]
    palette[:, DOOR] = [1.2, 0.9, 0.6]
    return Buildings(b[:, 0], b[:, 1], b[:, 2], b[:, 3], b[:, 4], style, palette.reshape(-1, 3).T.copy())


def scaled(buildings: Buildings, factor: float) -> Buildings:
    """The same buildings, ``factor`` times as tall (windows and storeys keep their sizes)."""
    if factor == 1.0:
        return buildings
    style = buildings.style.copy()
    style[STYLE.index("height")] *= factor
    return dataclasses.replace(buildings, height=buildings.height * factor, style=style)


def noise_textures(rng: np.random.Generator, size: int = NOISE_SIZE) -> np.ndarray:
    """[3, size, size] tileable fractal noise (amplitude ~ 1/f^0.8), zero mean, unit std."""
    f = np.fft.fftfreq(size)
    radius = np.hypot(f[:, None], np.fft.rfftfreq(size)[None, :])
    amplitude = np.where((radius > 0) & (radius < 0.3), np.maximum(radius, 1.0 / size) ** -0.8, 0.0)
    noise = np.fft.irfft2(np.fft.rfft2(rng.standard_normal((3, size, size))) * amplitude, s=(size, size))
    return (noise / noise.std(axis=(1, 2), keepdims=True)).astype(np.float32)


def _sample(texture: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Bilinear, wrapping lookups of a [S, S] texture at texel coordinates [N] -> [N].

    cv2.remap saturates coordinates beyond +-32767 texels: only far ground gets there, where the
    grain has faded out.
    """
    n, width = len(u), 1024  # cv2.remap wants 2-D maps below 32767 a side
    rows = max(1, -(-n // width))
    maps = np.zeros((2, rows * width), np.float32)
    maps[0, :n], maps[1, :n] = u, v
    out = cv2.remap(texture, maps[0].reshape(rows, width), maps[1].reshape(rows, width), cv2.INTER_LINEAR,
                    borderMode=cv2.BORDER_WRAP)
    return out.ravel()[:n]


def _hits_passed_over(b: np.ndarray, roof: np.ndarray) -> np.ndarray:
    """[H, W] int32: of each column's hits, how many the ray of each row passes over (b < roof).

    Rows look further down as v grows and roof lines only fall along a column's hits, so hit k is
    passed over by the rows above the first that meets it: count those per hit and sum from below.
    """
    (H,), (W, K) = b.shape, roof.shape
    rows_over = np.searchsorted(b, roof.ravel(), side="left")  # [W * K] how many rows pass over each hit
    counts = np.bincount(np.repeat(np.arange(W), K) * (H + 1) + rows_over, minlength=W * (H + 1))
    passed = np.cumsum(counts.reshape(W, H + 1)[:, ::-1], axis=1)[:, ::-1]  # hits passed over by row >= v
    return np.ascontiguousarray(passed[:, 1:].T, dtype=np.int32)


def _hash(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """[N] uint32 random bits from two integer-valued arrays (a window, a flagstone, a letter)."""
    h = np.asarray(a).astype(np.int32).view(np.uint32) * np.uint32(0x8DA6B343)
    h ^= np.asarray(b).astype(np.int32).view(np.uint32) * np.uint32(0xD8163841)
    h ^= h >> np.uint32(13)
    h *= np.uint32(0x9E3779B1)
    return h ^ (h >> np.uint32(16))


def _unit(h: np.ndarray, shift: int) -> np.ndarray:
    """Ten bits of a hash as a float in [0, 1)."""
    return ((h >> np.uint32(shift)) & np.uint32(1023)).astype(np.float32) / 1024.0


@dataclass(frozen=True)
class Hills:
    """A vertical ring of radius ``distance`` around the block centre whose top follows a few
    seeded waves of azimuth: a horizon of hills between ``height`` / 4 and ``height`` metres."""

    centre_x: float
    distance: float
    height: float
    phases: np.ndarray  # [HILL_WAVES]

    def top(self, azimuth: np.ndarray) -> np.ndarray:
        waves = sum(np.sin((i + 2) * azimuth + p) / (i + 2) for i, p in enumerate(self.phases))
        return self.height * (0.625 + 0.375 * np.clip(waves, -1.0, 1.0))

    def hit(self, centre, dx: np.ndarray, dz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per column: z-depth where its rays meet the ring (the camera is inside it) and the
        hill top there (metres above the road)."""
        ox, oz = centre[0] - self.centre_x, centre[2]
        a, b, c = dx * dx + dz * dz, ox * dx + oz * dz, ox * ox + oz * oz - self.distance ** 2
        t = (-b + np.sqrt(b * b - a * c)) / a
        return t, self.top(np.arctan2(oz + t * dz, ox + t * dx))


HILL_WAVES = 5


class Scene:
    """Buildings on a road network under a sky, rendered for any upright camera pose."""

    def __init__(self, roads: Roads, buildings: Buildings, noise: np.ndarray, hills: Hills | None = None):
        self.roads, self.buildings, self.noise, self.hills = roads, buildings, noise, hills

    def render(self, world_T_cam: np.ndarray, intrinsics: Intrinsics, colour: bool = True):
        """(RGB [H, W, 3] float32 in [0, 1] or None, z-depth [H, W] float32 with 0 for sky).

        Pixel (u, v) is the ray through ((u - cx) / fx, (v - cy) / fy, 1) (OpenCV pixel centres).
        """
        R, centre = world_T_cam[:3, :3], [float(c) for c in world_T_cam[:3, 3]]  # floats keep float32 float32
        if abs(R[1, 1] - 1.0) > 1e-9:
            raise ValueError("the synthetic scenes render upright cameras only (yaw, no pitch or roll)")
        W, H = intrinsics.width, intrinsics.height
        a = (np.arange(W) - intrinsics.cx) / intrinsics.fx  # [W] ray slopes across, camera frame
        b = ((np.arange(H) - intrinsics.cy) / intrinsics.fy).astype(np.float32)  # [H] down
        dx, dz = a * R[0, 0] + R[0, 2], a * R[2, 0] + R[2, 2]  # [W] horizontal ray directions
        roof, t, box, along, face = self._columns(centre, R[:, 2], dx, dz, b[0])
        dx, dz = dx.astype(np.float32), dz.astype(np.float32)
        K = roof.shape[1]
        idx = _hits_passed_over(b, roof)
        flat = (np.arange(W) * K + np.minimum(idx, K - 1)).ravel()
        lam = np.where(idx.ravel() < K, t.ravel()[flat], np.inf)
        to_ground = np.where(b > 0, (GROUND_Y - centre[1]) / np.maximum(b, 1e-9), np.inf).astype(np.float32)
        facade = lam < np.repeat(to_ground, W)
        ground = ~facade & np.repeat(b > 0, W)
        hill = np.zeros_like(facade)
        if self.hills is not None:
            t_hill, top = self.hills.hit(centre, dx, dz)  # [W]
            below_top = b[:, None] >= (GROUND_Y - top - centre[1]) / t_hill  # [H, W]
            hill = (~facade & below_top.ravel() & (np.tile(t_hill, H) < np.repeat(to_ground, W)))
            lam = np.where(hill, np.tile(t_hill, H), lam)
            ground &= ~hill
        depth = np.where(facade | hill, lam, np.where(ground, np.repeat(to_ground, W), 0.0)).astype(np.float32)
        if not colour:
            return None, depth.reshape(H, W)
        rgb = np.empty((3, H * W), np.float32)
        f, g, s = np.flatnonzero(facade), np.flatnonzero(ground), np.flatnonzero(~facade & ~ground & ~hill)
        j = flat[f]
        height = (GROUND_Y - centre[1]) - depth.reshape(H, W) * b[:, None]
        rgb[:, f] = self._facades([np.take(x, j) for x in self._bays(box, along, face)], np.take(height, f))
        reach = np.where(b > 0, to_ground, 0.0)[:, None]  # finite everywhere, used on ground pixels only
        x, z = centre[0] + reach * dx, centre[2] + reach * dz
        rgb[:, g] = self._ground(np.take(x, g), np.take(z, g), np.take(depth, g))
        if hill.any():
            k = np.flatnonzero(hill)
            rgb[:, k] = self._hills(np.take(height, k), np.arctan2(dx, dz)[k % W])
        rows, cs = np.divmod(s, W)
        rgb[:, s] = self._sky(np.arctan2(dx, dz)[cs], -b[rows] / np.hypot(a, 1.0)[cs])
        return rgb.reshape(3, H, W).transpose(1, 2, 0), depth.reshape(H, W)

    def _candidates(self, centre, forward, dx: np.ndarray, dz: np.ndarray) -> np.ndarray:
        """Ids of the boxes the columns (horizontal ray directions ``dx``, ``dz``) may hit: here those
        not wholly behind the camera."""
        bl = self.buildings
        corners_x, corners_z = np.stack([bl.x0, bl.x1, bl.x0, bl.x1]), np.stack([bl.z0, bl.z0, bl.z1, bl.z1])
        ahead = ((corners_x - centre[0]) * forward[0] + (corners_z - centre[2]) * forward[2]).max(axis=0) > 0
        return np.flatnonzero(ahead) if ahead.any() else np.arange(1)

    def _columns(self, centre, forward, dx, dz, top: np.float32, box: np.ndarray | None = None):
        """Per column, the buildings its rays cross in top view, nearest first, each [W, K] with K
        the most any column needs: roof-line slope (from the nearest hit to here), z-depth, box,
        position along the face, face (0..3 for faces looking -x, +x, -z, +z). A column needs its
        hits up to the first whose roof line is above ``top``, the slope of the image's top row:
        no ray of the column passes over that one. ``box``: the boxes to cast against (default:
        the candidates)."""
        bl = self.buildings
        box = self._candidates(centre, forward, dx, dz) if box is None else box
        dx = np.where(np.abs(dx) < 1e-12, 1e-12, dx)[:, None]
        dz = np.where(np.abs(dz) < 1e-12, 1e-12, dz)[:, None]
        tx0, tx1 = (bl.x0[box] - centre[0]) / dx, (bl.x1[box] - centre[0]) / dx
        tz0, tz1 = (bl.z0[box] - centre[2]) / dz, (bl.z1[box] - centre[2]) / dz
        enter_x, enter_z = np.minimum(tx0, tx1), np.minimum(tz0, tz1)
        t_in = np.maximum(enter_x, enter_z)
        t_out = np.minimum(np.maximum(tx0, tx1), np.maximum(tz0, tz1))
        t_in = np.where((t_in < t_out) & (t_in > 0), t_in, np.inf)
        K = max(1, int(np.isfinite(t_in).sum(axis=1).max()))
        order = np.argsort(t_in, axis=1)[:, :K]
        t = np.take_along_axis(t_in, order, axis=1)
        ids = box[order]
        x_face = np.take_along_axis(enter_x > enter_z, order, axis=1)  # entered through an x = const face
        with np.errstate(invalid="ignore"):
            along = np.where(x_face, centre[2] + t * dz - bl.z0[ids], centre[0] + t * dx - bl.x0[ids])
        along[~np.isfinite(t)] = 0.0
        face = np.where(x_face, (dx < 0).astype(int), 2 + (dz < 0))
        with np.errstate(invalid="ignore"):
            roof = np.where(np.isfinite(t), (GROUND_Y - bl.height[ids] - centre[1]) / t, np.inf)
        roof = np.minimum.accumulate(roof, axis=1).astype(np.float32)  # farther hits show only above nearer roofs
        covered = roof <= top
        needed = np.where(covered.any(axis=1), covered.argmax(axis=1) + 1, K)
        K = max(1, int(needed.max()))
        return roof[:, :K], t[:, :K].astype(np.float32), ids[:, :K], along[:, :K].astype(np.float32), face[:, :K]

    def _bays(self, box: np.ndarray, along: np.ndarray, face: np.ndarray) -> np.ndarray:
        """What of each column hit depends only on its position along the face: 18 arrays [W * K]."""
        floor_h, ground_h, bay, win_w, win_h, noise_u, noise_v, key, top_h, stone, course = np.take(
            self.buildings.style, box, 1)
        key = key.astype(np.int64) * 4 + face
        length = self.buildings.face_length(box, face)
        bays = np.maximum(np.floor((length - 1.0) / bay), 1.0)
        u = (along - (length - bays * bay) / 2) / bay
        column = np.floor(u)
        across = np.where((column >= 0) & (column < bays), np.abs(u - column - 0.5), 9.0)  # 0 mid-bay, 9 off
        window_key = _hash(key, column) >> np.uint32(8)  # 24 bits survive float32
        shop = _hash(window_key, np.full_like(key, -1))
        fields = (box, along, along * 25.0 + noise_u, FACE_SHADE[face], floor_h, ground_h, win_h, top_h, noise_v,
                  across * (2.0 / win_w), across, _unit(shop, 0) < 0.3, 0.12 + 0.2 * _unit(shop, 10), key,
                  window_key, _hash(-1 - key, np.floor(along / 0.23)) >> np.uint32(8), stone, course)
        return [np.ravel(x).astype(np.float32) for x in fields]

    def _facades(self, hit: list[np.ndarray], h: np.ndarray) -> np.ndarray:
        """[3, N] walls with storeys of windows (frames, glass, blinds, lit rooms), shopfronts, signs.

        ``hit`` holds the arrays of ``_bays`` per pixel and ``h`` the heights above the road, in metres.
        """
        (box, along, noise_u, shade, floor_h, ground_h, win_h, top_h, noise_v, ex, across, door, shop_light, key,
         window_key, letter_key, stone, course) = hit
        noise_v = h * 25.0 + noise_v
        grime, sheen = _sample(self.noise[0], noise_u, noise_v), _sample(self.noise[1], noise_u, noise_v)
        storey_f = (h - ground_h) / floor_h
        storey = np.floor(storey_f)
        wy = storey_f - storey
        upper = (h >= ground_h) & (ground_h + (storey + 1) * floor_h < top_h - 0.3)
        ey = np.abs(wy - 0.3 - win_h / 2) * (2.0 / win_h)  # 0 in the middle of the window, 1 at its top
        window = upper & (ex < 1) & (ey < 1)
        rnd = _hash(window_key, storey)
        r1, r2, r3 = _unit(rnd, 0), _unit(rnd, 10), _unit(rnd, 20)
        top = 1.0 - (wy - 0.3) / win_h  # 0 at the top of the window, 1 at its bottom
        blind = (r3 < 0.55) & (top < 0.9 * r2)
        pane = np.where(blind, BLIND, np.where(r3 > 0.9, LIT, GLASS))
        pane_light = np.where(blind, 0.62 + 0.3 * r2, np.where(r3 > 0.9, 0.8 + 0.2 * r1,
                                                                  0.10 + 0.18 * r1 + 0.16 * top + 0.04 * sheen))
        frame = np.maximum(ex, ey) > 0.84
        material = np.where(window, np.where(frame, FRAME, pane), WALL)
        layer = np.floor(h / course)  # stone walls: staggered courses of blocks of random shade
        block_u = along / (2.0 * course) + 0.5 * (layer - 2.0 * np.floor(layer / 2.0))
        block = np.floor(block_u)
        mortar = (h - layer * course < 0.025) | ((block_u - block) * (2.0 * course) < 0.025)
        tone = _unit(_hash(key, block * 4096.0 + layer), 0)
        wall_light = (0.92 + 0.05 * grime) * (0.75 + 0.25 * np.minimum(h / 1.5, 1.0)) * (
            1.0 + stone * (2.0 * tone - 1.0 - 2.5 * mortar))
        ledge = upper & (wy < 0.06) | (np.abs(h - ground_h) < 0.12) | (h > top_h - 0.35)
        light = np.where(window, np.where(frame, 1.0, pane_light), wall_light * (1.0 - 0.28 * ledge))
        # the ground floor: a sign with letters over shop windows and doors
        sign = (h > ground_h - 0.95) & (h < ground_h - 0.25) & (across < 1)
        cell = _unit(_hash(letter_key, np.floor((h - ground_h) / 0.23)), 0)  # letters, and goods on display
        letters = (cell > 0.45) & (np.abs(h - ground_h + 0.6) < 0.2)
        opening = (h < ground_h - 1.15) & (h > 0.45 * (1 - door)) & (across < 0.42 - 0.22 * door)
        bars = (door == 0) & ((across < 0.02) | (np.abs(h - ground_h + 1.75) < 0.05))  # mullion and transom
        material = np.where(opening, np.where(bars, FRAME, np.where(door > 0, DOOR, SHOP)),
                            np.where(sign, np.where(letters, LETTER, SIGN), material))
        goods = (0.3 * cell - 0.1) * (cell > 0.6) * (h < ground_h - 2.0) * (1 - door)
        light = np.where(opening, np.where(bars, 1.0, shop_light + 0.03 * sheen + goods), np.where(sign, 1.0, light))
        colour = np.take(self.buildings.palette, box.astype(np.int64) * N_MATERIALS + material, axis=1)
        return colour * (light * shade)

    def _ground(self, x: np.ndarray, z: np.ndarray, depth: np.ndarray) -> np.ndarray:
        """[3, N] asphalt with patches and lane markings, light kerbs, pavements of flagstones."""
        v, along = self.roads.road_coords(x, z)
        grain = _sample(self.noise[0], x / 0.03, z / 0.03)
        coarse = _sample(self.noise[1], x / 0.4, z / 0.4)
        patches = _sample(self.noise[2], x / 0.4, z / 0.4) > 1.2
        fade = np.clip(1.5 - depth / 30.0, 0.0, 1.0)  # fine detail fades out before it would alias
        asphalt = 0.30 + 0.03 * grain * fade + 0.03 * coarse - 0.05 * patches
        paint = ((np.abs(v - LANE / 2) < 0.08) & (along - np.floor(along / 6.0) * 6.0 < 3.0)) | (
            np.abs(v - ROAD_RIGHT - 0.2) < 0.07) | (np.abs(v - ROAD_LEFT + 0.2) < 0.07)
        flag = _unit(_hash(np.floor(x / 0.6), np.floor(z / 0.6)), 0)
        joint = np.minimum(x - np.floor(x / 0.6) * 0.6, z - np.floor(z / 0.6) * 0.6) < 0.04
        road = (v >= ROAD_RIGHT) & (v <= ROAD_LEFT)
        kerb = ((v > ROAD_RIGHT - KERB) & (v < ROAD_RIGHT)) | ((v > ROAD_LEFT) & (v < ROAD_LEFT + KERB))
        material = np.where(road, ROAD, np.where(kerb, KERBSTONE, PAVEMENT))
        light = np.where(road, np.where(paint, 0.82 + 0.05 * grain, asphalt), np.where(
            kerb, 0.72 + 0.03 * grain, 0.52 + 0.12 * flag + 0.03 * grain - 0.2 * joint * fade))
        return np.take(GROUND_TINTS, material, axis=1) * light

    def _hills(self, height: np.ndarray, azimuth: np.ndarray) -> np.ndarray:
        """[3, N] wooded slopes: green, darker and bluer with haze toward their foot, mottled."""
        mottle = _sample(self.noise[1], azimuth * (4 * NOISE_SIZE / (2 * np.pi)), height * 4.0)
        green = np.array([[0.30], [0.42], [0.24]], np.float32)
        light = 0.85 + 0.1 * mottle + 0.3 * np.clip(height / self.hills.height, 0.0, 1.0)
        return green * light

    def _sky(self, azimuth: np.ndarray, elevation: np.ndarray) -> np.ndarray:
        """[3, N] blue toward the zenith, hazy at the horizon, faint clouds fixed to world directions."""
        clouds = _sample(self.noise[2], azimuth * (2 * NOISE_SIZE / (2 * np.pi)), elevation * 300.0)
        haze, blue = np.array([[0.78], [0.84], [0.90]], np.float32), np.array([[0.42], [0.60], [0.86]], np.float32)
        sky = haze + (blue - haze) * np.clip(elevation * 2.0, 0.0, 1.0)
        return sky + (0.95 - sky) * np.clip(clouds * 0.3 - 0.1, 0.0, 0.6)


class Street(Scene):
    """The block of one seed: a ring road (its network and its path), buildings, noise."""

    def __init__(self, perimeter: float, seed: int, building_height: float = 1.0, hills_distance: float = 0.0,
                 hills_height: float = 40.0, block_aspect: float = 1.875):
        rng = np.random.default_rng(seed)
        self.ring = Ring.with_perimeter(perimeter, block_aspect)
        buildings = scaled(make_buildings(self.ring, rng), building_height)
        noise = noise_textures(rng)
        self.wobble = rng.uniform(-1.0, 1.0, 4) * [0.15, 0.08, 0.012, 0.008]  # m, m, rad, rad
        hills = None
        if hills_distance > 0:  # their own generator: the block of a seed does not change
            phases = np.random.default_rng([seed, 1]).uniform(0, 2 * np.pi, HILL_WAVES)
            hills = Hills(self.ring.centre_x, float(hills_distance), float(hills_height), phases)
        super().__init__(self.ring, buildings, noise, hills)

    def poses(self, s: np.ndarray) -> np.ndarray:
        """[N, 4, 4] world_T_cam after ``s`` metres: the path plus a periodic weave and yaw wobble.

        The car also drifts ``LAP_DRIFT`` to the left per lap, so a revisit sees the start from a
        slightly different viewpoint. All offsets vanish at s = 0: the first camera is the world frame.
        """
        x, z, heading = self.ring.at(s)
        phase = 2 * np.pi * np.asarray(s, dtype=np.float64) / self.ring.perimeter
        weave = self.wobble[0] * np.sin(5 * phase) + self.wobble[1] * np.sin(13 * phase)
        lateral = weave - LAP_DRIFT * phase / (2 * np.pi)
        yaw = heading + self.wobble[2] * np.sin(7 * phase) + self.wobble[3] * np.sin(17 * phase)
        T = np.tile(np.eye(4), (len(x), 1, 1))
        T[:, 0, 0], T[:, 0, 2], T[:, 2, 0], T[:, 2, 2] = np.cos(yaw), np.sin(yaw), -np.sin(yaw), np.cos(yaw)
        T[:, 0, 3] = x + lateral * np.cos(heading)  # the camera's right is (cos, 0, -sin)
        T[:, 2, 3] = z - lateral * np.sin(heading)
        return T


def render_frame(scene: Scene, world_T_cam: np.ndarray, K: Intrinsics) -> tuple[np.ndarray, np.ndarray]:
    """(RGB [H, W, 3] uint8, z-depth [H, W] float32) of one frame: colour supersampled and averaged
    down, depth exact at the pixel centres."""
    w, h = round(SUPERSAMPLE * K.width), round(SUPERSAMPLE * K.height)
    sx, sy = w / K.width, h / K.height  # pixel centres of both grids stay aligned
    fine = Intrinsics(sx * K.fx, sy * K.fy, sx * (K.cx + 0.5) - 0.5, sy * (K.cy + 0.5) - 0.5, w, h)
    rgb, _ = scene.render(world_T_cam, fine)
    rgb = cv2.resize(rgb, (K.width, K.height), interpolation=cv2.INTER_AREA)
    _, depth = scene.render(world_T_cam, K, colour=False)
    return np.clip(rgb * 255.0 + 0.5, 0, 255).astype(np.uint8), depth
