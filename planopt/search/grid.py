"""Grid geometry: headings, footprints, the 8-neighbour spread M, sub-zones, viability.

Maps are numpy arrays of shape (Ly, Lx), so ``m[y, x]`` is cell (x, y); flat cell index is
``y * Lx + x``. (0, 0) is the bottom-left cell.
"""

from __future__ import annotations

from functools import cache, lru_cache

import numpy as np

# Heading h moves by HEADINGS[h] = (dx, dy): 0..7 = E, NE, N, NW, W, SW, S, SE.
HEADINGS = np.array([(1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1)])
HEADING_NAMES = ("E", "NE", "N", "NW", "W", "SW", "S", "SE")


def turn_steps(max_turn_deg: int) -> int:
    """The heading may change by at most this many 45-degree steps per move."""
    return max_turn_deg // 45


@cache
def heading_changes(max_turn_deg: int) -> tuple[int, ...]:
    """Distinct heading changes allowed per move (at 180 degrees, +4 and -4 coincide)."""
    m = turn_steps(max_turn_deg)
    return tuple(sorted({d if d != -4 else 4 for d in range(-m, m + 1)}))


def zero_pad(values: np.ndarray, width: int) -> np.ndarray:
    """``values`` (..., Ly, Lx) inside a border of ``width`` zeros on its last two axes
    (np.pad's constant mode, without its per-call overhead, which dominates on the small maps
    planners work on)."""
    *lead, ly, lx = values.shape
    out = np.zeros((*lead, ly + 2 * width, lx + 2 * width), dtype=np.result_type(values, float))
    out[..., width:width + ly, width:width + lx] = values
    return out


def spread(values: np.ndarray) -> np.ndarray:
    """M v: each cell sends 1/8 of its value to each of its 8 neighbour slots; a slot outside
    the grid keeps it in the cell. M is symmetric and doubly stochastic, so it keeps the
    total mass and keeps values in [min v, max v]. It is the exact one-step prediction for a
    target that picks one of 8 directions uniformly and stays when that leaves the grid.
    """
    # Each neighbour sends 1/8 in: the 3x3 box sum (separable, zero outside) minus the
    # cell itself; blocked moves stay home.
    padded = zero_pad(values, 1)
    rows = padded[:, :-2] + padded[:, 1:-1] + padded[:, 2:]
    box = rows[:-2] + rows[1:-1] + rows[2:]
    kept = (8 - neighbour_count(values.shape)) * values
    return (box - values + kept) / 8.0


@lru_cache(maxsize=16)
def neighbour_count(shape: tuple[int, int]) -> np.ndarray:
    """Number of in-grid 8-neighbours of each cell, shape (Ly, Lx)."""
    ly, lx = shape
    ones = np.pad(np.ones(shape), 1)
    count = np.zeros(shape)
    for dx, dy in HEADINGS:
        count += ones[1 + dy:1 + dy + ly, 1 + dx:1 + dx + lx]
    count.setflags(write=False)
    return count


def dilate3(mask: np.ndarray) -> np.ndarray:
    """Cells within Chebyshev distance 1 of a True cell (the 3x3 neighbourhood)."""
    ly, lx = mask.shape
    padded = np.pad(mask, 1)
    out = mask.copy()
    for dx, dy in HEADINGS:
        out |= padded[1 + dy:1 + dy + ly, 1 + dx:1 + dx + lx]
    return out


@lru_cache(maxsize=32)
def footprint_offsets(radius: int) -> np.ndarray:
    """(F, 2) offsets (dx, dy) of a Chebyshev square of radius r, F = (2r+1)^2."""
    r = np.arange(-radius, radius + 1)
    dx, dy = np.meshgrid(r, r, indexing="xy")
    out = np.stack([dx.ravel(), dy.ravel()], axis=1)
    out.setflags(write=False)
    return out


def in_grid(xy: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """Bool mask, ``xy[..., 0]`` (x) in [0, Lx) and ``xy[..., 1]`` (y) in [0, Ly), for
    ``shape`` (Ly, Lx): which of the points (..., 2) lie in the grid."""
    ly, lx = shape
    x, y = xy[..., 0], xy[..., 1]
    return (x >= 0) & (x < lx) & (y >= 0) & (y < ly)


def in_footprints(cells: np.ndarray, centres: np.ndarray, radius) -> np.ndarray:
    """(k, n) bool: cell k (x, y) within Chebyshev ``radius`` of centre n (x, y); ``radius``
    a number or (n,) per centre (a UAV's footprint)."""
    gap = np.abs(cells[:, None, :] - centres[None, :, :]).max(axis=2)
    return gap <= np.asarray(radius)


def footprint_cells(cell: tuple[int, int], radius: int, shape: tuple[int, int]) -> np.ndarray:
    """Flat indices of the footprint of radius r around cell (x, y), clipped to the grid."""
    pts = footprint_offsets(radius) + np.asarray(cell)
    pts = pts[in_grid(pts, shape)]
    return pts[:, 1] * shape[1] + pts[:, 0]


@lru_cache(maxsize=16)
def subzones(shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The 3x3 sub-zones of paper eq. 6 / Fig. 3.

    Returns (zone of each cell, flat (Ly*Lx,) in 0..8; zone centres (9, 2) as (x, y);
    cells per zone (9,)). Rows and columns are split as evenly as possible; on a grid
    narrower than 3 some zones are empty.
    """
    ly, lx = shape
    col_part = np.concatenate([np.full(len(c), i) for i, c in
                               enumerate(np.array_split(np.arange(lx), 3))])
    row_part = np.concatenate([np.full(len(r), i) for i, r in
                               enumerate(np.array_split(np.arange(ly), 3))])
    zone = (row_part[:, None] * 3 + col_part[None, :]).ravel()
    ys, xs = np.divmod(np.arange(lx * ly), lx)
    counts = np.bincount(zone, minlength=9).astype(float)
    safe = np.maximum(counts, 1)
    centres = np.stack([np.bincount(zone, xs, 9) / safe, np.bincount(zone, ys, 9) / safe], 1)
    for a in (zone, centres, counts):
        a.setflags(write=False)
    return zone, centres, counts


@lru_cache(maxsize=16)
def centre_distances(shape: tuple[int, int]) -> np.ndarray:
    """(Ly*Lx, 9) Euclidean distance from each cell (flat y*Lx + x) to each sub-zone centre."""
    lx = shape[1]
    centres = subzones(shape)[1]
    ys, xs = np.divmod(np.arange(shape[0] * lx), lx)
    out = np.hypot(centres[None, :, 0] - xs[:, None], centres[None, :, 1] - ys[:, None])
    out.setflags(write=False)
    return out


@lru_cache(maxsize=16)
def viable_states(shape: tuple[int, int], max_turn_deg: int) -> np.ndarray:
    """Boolean (Ly, Lx, 8): from (cell, heading) a UAV can fly forever inside the grid.

    A UAV that cannot hover or turn more than the limit can trap itself: flying E along the
    bottom edge with a 45-degree limit, the corner leaves no move. Planners only choose paths
    that end in viable states, so every later window has a feasible path. Computed as the
    greatest fixed point of "has an in-grid successor that is viable" (ours: the paper's
    flight constraint set F, made safe for receding horizons).
    """
    ly, lx = shape
    viable = np.ones((ly, lx, 8), dtype=bool)
    changes = heading_changes(max_turn_deg)
    while True:
        # can_move[y, x, h2]: moving from (x, y) with heading h2 lands on a viable state
        can_move = np.zeros_like(viable)
        for h2, (dx, dy) in enumerate(HEADINGS):
            src_y = slice(max(0, -dy), ly - max(0, dy))
            src_x = slice(max(0, -dx), lx - max(0, dx))
            dst_y = slice(max(0, dy), ly - max(0, -dy))
            dst_x = slice(max(0, dx), lx - max(0, -dx))
            can_move[src_y, src_x, h2] = viable[dst_y, dst_x, h2]
        nxt = np.zeros_like(viable)
        for d in changes:
            nxt |= np.roll(can_move, -d, axis=2)  # heading h may take h + d
        nxt &= viable
        if np.array_equal(nxt, viable):
            viable.setflags(write=False)
            return viable
        viable = nxt
