"""The street grid of the synthetic city and a seeded drive through it.

Long benchmarks (memory and time per frame over tens of thousands of frames, kill and resume, loop
closure at scale) need a drive that goes on for kilometres and comes back to places it has seen,
in the direction it saw them and the other way round. A grid of blocks gives both: ``walk`` turns
left, right or goes straight at each intersection at random (never off the grid, never a U-turn),
so the car keeps crossing streets it has driven. The route is a list of pieces, straight or
quarter-circle, so a pose anywhere on a route of any length is a lookup and a closed formula.

Streets are two-lane roads like the ring road of ``giga.data.synthetic_scene``, with the same
lanes, kerbs and pavements; block corners are rounded so that the car's turns, concentric with
them, keep it in its lane. Every turn therefore starts where the rounding starts, ``TURN_IN``
before the intersection's centre, whichever way it goes: left turns swing wide across the other
lane to the far side, right turns hug the corner.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from giga.data.synthetic_scene import KERB, LANE, ROAD_RIGHT, SIDEWALK, Buildings, furnish, row_of_boxes
from giga.errors import DatasetError

CORNER = 5.0  # radius of the kerb at a block's corners, metres
TURN_IN = CORNER + LANE  # a turn starts this far before the intersection's centre and ends this far past it
RIGHT_RADIUS, LEFT_RADIUS = CORNER + LANE / 2, CORNER + 1.5 * LANE  # both centred on a kerb corner's centre
FACADE = LANE + KERB + SIDEWALK  # from a street's centre line to its building lines, before setbacks
MIN_SPACING = 30.0  # below this the blocks hold no buildings and turns would overlap
STRAIGHT, RIGHT, LEFT = 0, 1, -1  # quarter turns at an intersection
TURN_WEIGHTS = {STRAIGHT: 0.4, RIGHT: 0.3, LEFT: 0.3}
DIRECTIONS = ((0, 1), (1, 0), (0, -1), (-1, 0))  # unit (x, z) of headings 0, pi/2, pi, 3 pi/2: also grid steps


@dataclass(frozen=True)
class StreetGrid:
    """``blocks_x`` x ``blocks_z`` blocks between streets whose centre lines are ``spacing`` apart.

    Street ``i`` (0..blocks_x) runs along z at x = x0 + i * spacing, street ``j`` (0..blocks_z) along x
    at z = z0 + j * spacing; intersection (i, j) is where they cross. Beyond the outer streets stands
    one long row of buildings on each side, so every street has buildings on both sides.
    """

    blocks_x: int
    blocks_z: int
    spacing: float
    x0: float
    z0: float

    def node(self, i: int, j: int) -> tuple[float, float]:
        return self.x0 + i * self.spacing, self.z0 + j * self.spacing

    def inside(self, i: int, j: int) -> bool:
        return 0 <= i <= self.blocks_x and 0 <= j <= self.blocks_z

    def road_coords(self, x: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(signed distance across the road, measured as from the right lane of a ring road so that the
        ground shader paints it alike; a coordinate along the street) of ground points."""
        P, nx, nz = self.spacing, self.blocks_x, self.blocks_z
        cx = self.x0 + (np.clip(np.floor((x - self.x0) / P), 0, nx - 1) + 0.5) * P  # the nearest block's centre
        cz = self.z0 + (np.clip(np.floor((z - self.z0) / P), 0, nz - 1) + 0.5) * P
        ax, az = np.abs(x - cx), np.abs(z - cz)
        qx, qz = ax - (P / 2 - TURN_IN), az - (P / 2 - TURN_IN)
        # distance from that block's rounded kerb, positive on the road, and from the outer streets' far kerbs
        kerb = np.hypot(np.maximum(qx, 0), np.maximum(qz, 0)) + np.minimum(np.maximum(qx, qz), 0) - CORNER
        outer = np.minimum(np.minimum(x - (self.x0 - LANE), self.x0 + nx * P + LANE - x),
                           np.minimum(z - (self.z0 - LANE), self.z0 + nz * P + LANE - z))
        dist = np.minimum(kerb, outer)
        off_x = np.abs(x - self.x0 - np.round((x - self.x0) / P) * P)  # from the nearest street line along z
        off_z = np.abs(z - self.z0 - np.round((z - self.z0) / P) * P)
        junction = (off_x < TURN_IN) & (off_z < TURN_IN)
        # intersections keep their edge lines but have no centre line: their distances stop short of it
        across = ROAD_RIGHT + np.where(junction, np.minimum(dist, 1.0), dist)
        return across, np.where(ax > az, z, x)

    def buildings(self, rng: np.random.Generator) -> Buildings:
        """A row of buildings along each side of every block, each block with its own skyline, and the
        rows facing the outer streets from outside."""
        P, half = self.spacing, self.spacing / 2 - FACADE  # half = a block's building lines from its centre
        boxes = []
        for i in range(self.blocks_x):
            for j in range(self.blocks_z):
                cx, cz = self.node(i, j)
                cx, cz = cx + P / 2, cz + P / 2
                row = dict(setback=2.0, depth=(6.0, 12.0), height=(6.0, rng.uniform(12.0, 30.0)))
                for sign in (-1, 1):  # rows run along z on the block's x sides, along x on its z sides
                    boxes += row_of_boxes(rng, (cz - half, cz + half), cx + sign * half, -sign, 0, **row)
                    boxes += row_of_boxes(rng, (cx - half, cx + half), cz + sign * half, -sign, 1, **row)
        x_lo, z_lo = self.node(0, 0)
        x_hi, z_hi = self.node(self.blocks_x, self.blocks_z)
        x_lo, z_lo, x_hi, z_hi = x_lo - FACADE, z_lo - FACADE, x_hi + FACADE, z_hi + FACADE
        outer = dict(setback=2.0, depth=(6.0, 12.0), height=(7.0, 24.0))
        for sign, x in ((-1, x_lo), (1, x_hi)):  # overlong so that the outer corners are closed
            boxes += row_of_boxes(rng, (z_lo - 12.0, z_hi + 12.0), x, sign, 0, **outer)
        for sign, z in ((-1, z_lo), (1, z_hi)):
            boxes += row_of_boxes(rng, (x_lo - 12.0, x_hi + 12.0), z, sign, 1, **outer)
        return furnish(np.array(boxes), rng)


@dataclass(frozen=True)
class Route:
    """Pieces of constant curvature (0: straight), each from its start state at ``s0`` metres along."""

    s0: np.ndarray  # [P] metres
    x: np.ndarray  # [P] start positions, world metres
    z: np.ndarray
    heading: np.ndarray  # [P] radians, unwrapped: it counts the turns
    curvature: np.ndarray  # [P] 1 / metres, positive to the right
    junctions: np.ndarray  # [J] metres along where the car reaches an intersection (its stop line)
    turns: np.ndarray  # [J] what it does there: STRAIGHT, RIGHT or LEFT
    length: float

    def at(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World (x, z, heading) after driving ``s`` metres (past the end: on along the last piece)."""
        s = np.asarray(s, dtype=np.float64)
        k = np.clip(np.searchsorted(self.s0, s, side="right") - 1, 0, len(self.s0) - 1)
        d, h, c = s - self.s0[k], self.heading[k], self.curvature[k]
        bend = c != 0
        c1 = np.where(bend, c, 1.0)
        end = h + c * d
        x = self.x[k] + np.where(bend, (np.cos(h) - np.cos(end)) / c1, d * np.sin(h))
        z = self.z[k] + np.where(bend, (np.sin(end) - np.sin(h)) / c1, d * np.cos(h))
        return x, z, end


def centred_grid(blocks_x: int, blocks_z: int, spacing: float) -> tuple[StreetGrid, tuple[int, int]]:
    """The grid placed so that the drive starts at the world origin heading +z, in the right lane
    halfway along a street near the middle; and the intersection it drives to first."""
    i, j = blocks_x // 2, (blocks_z - 1) // 2
    grid = StreetGrid(blocks_x, blocks_z, spacing, -LANE / 2 - i * spacing, -spacing / 2 - j * spacing)
    return grid, (i, j + 1)


def walk(grid: StreetGrid, first: tuple[int, int], length: float, rng: np.random.Generator) -> Route:
    """A route from the origin (heading +z, towards intersection ``first``) at least ``length`` metres
    long, choosing at each intersection among the ways on into the grid with ``TURN_WEIGHTS``.

    It draws one number per intersection, so a longer route starts as the shorter one of its seed.
    """
    P = grid.spacing
    s0, xs, zs, headings, curvatures = [0.0], [0.0], [0.0], [0.0], [0.0]
    junctions, turns = [], []
    (i, j), q, s = first, 0, P / 2 - TURN_IN  # q: quarter turns so far, to the right
    while s < length:
        options = [m for m in (STRAIGHT, RIGHT, LEFT) if grid.inside(i + DIRECTIONS[(q + m) % 4][0],
                                                                    j + DIRECTIONS[(q + m) % 4][1])]
        if not options:
            raise DatasetError(f"data.blocks_x, data.blocks_z: the route is stuck at intersection ({i}, {j}) "
                               f"of a {grid.blocks_x} x {grid.blocks_z} grid: use at least one block each way")
        weights = np.array([TURN_WEIGHTS[m] for m in options])
        turn = options[int(np.searchsorted(np.cumsum(weights) / weights.sum(), rng.random(), side="right"))]
        X, Z = grid.node(i, j)
        for piece in ("turn", "street"):
            (dx, dz), (rx, rz) = DIRECTIONS[q % 4], DIRECTIONS[(q + 1) % 4]  # heading and the car's right
            ahead = -TURN_IN if piece == "turn" else TURN_IN  # the turn's start or its end
            s0.append(s)
            xs.append(X + ahead * dx + LANE / 2 * rx)
            zs.append(Z + ahead * dz + LANE / 2 * rz)
            headings.append(q * np.pi / 2)
            if piece == "turn":
                junctions.append(s), turns.append(turn)
                radius = RIGHT_RADIUS if turn == RIGHT else LEFT_RADIUS
                curvatures.append(turn / radius if turn else 0.0)
                s += np.pi / 2 * radius if turn else 2 * TURN_IN
                q += turn
            else:
                curvatures.append(0.0)
                s += P - 2 * TURN_IN
        i, j = i + DIRECTIONS[q % 4][0], j + DIRECTIONS[q % 4][1]
    return Route(*(np.array(a, dtype=np.float64) for a in (s0, xs, zs, headings, curvatures, junctions)),
                 np.array(turns, dtype=np.int64), float(s))
