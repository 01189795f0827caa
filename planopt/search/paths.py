"""Feasible H-step paths under the turn limit and the grid (docs/design.md §3.1, §3.4).

Path shapes depend only on (heading, H, turn limit), so their offsets and the union of
their footprints are built once and cached; placing them at a UAV's cell is a vectorised
bounds check.
"""

from __future__ import annotations

import itertools
from functools import cache

import numpy as np

from planopt.search.grid import (
    HEADINGS,
    footprint_offsets,
    heading_changes,
    viable_states,
)

_FAR = 1 << 30  # padding offset: lands outside any grid
_FLAT_PAD = -(1 << 40)  # padding of flat offsets (a flat offset itself may be negative)


@cache
def path_offsets(heading: int, horizon: int, max_turn_deg: int) -> tuple[np.ndarray, np.ndarray]:
    """All turn-limited H-step paths from the origin with this start heading.

    Returns offsets (K, H, 2) of the cells visited at steps 1..H and headings (K, H);
    K = c^H with c distinct heading changes (3 at 45 degrees).
    """
    changes = np.array(heading_changes(max_turn_deg))
    turns = np.array(list(itertools.product(changes, repeat=horizon))).reshape(-1, horizon)
    headings = (heading + np.cumsum(turns, axis=1)) % 8
    offsets = np.cumsum(HEADINGS[headings], axis=1)
    for a in (offsets, headings):
        a.setflags(write=False)
    return offsets, headings


@cache
def path_extents(heading: int, horizon: int, max_turn_deg: int) -> tuple[np.ndarray, np.ndarray]:
    """Each path's bounding box over steps 1..H: the least and the greatest offsets (K, 2)."""
    offsets, _ = path_offsets(heading, horizon, max_turn_deg)
    out = (offsets.min(axis=1), offsets.max(axis=1))
    for a in out:
        a.setflags(write=False)
    return out


@cache
def coverage_offsets(heading: int, horizon: int, max_turn_deg: int, radius: int) -> np.ndarray:
    """(K, C, 2): for each path, the distinct offsets its footprints cover over steps 1..H,
    padded with far-away offsets (which fall outside the grid)."""
    offsets, _ = path_offsets(heading, horizon, max_turn_deg)
    fp = footprint_offsets(radius)
    span = 2 * (horizon + radius) + 1
    # Encode each covered offset as one integer, deduplicate per row by sorting.
    pts = (offsets[:, :, None, :] + fp[None, None, :, :]).reshape(len(offsets), -1, 2)
    code = np.sort((pts[..., 1] + span) * (2 * span + 1) + (pts[..., 0] + span), axis=1)
    dup = np.zeros_like(code, dtype=bool)
    dup[:, 1:] = code[:, 1:] == code[:, :-1]
    width = int((~dup).sum(axis=1).max())
    out = np.full((len(code), width, 2), _FAR)
    for k in range(len(code)):  # once per cache entry, not per step
        uniq = code[k][~dup[k]]
        out[k, :len(uniq), 0] = uniq % (2 * span + 1) - span
        out[k, :len(uniq), 1] = uniq // (2 * span + 1) - span
    out.setflags(write=False)
    return out


def _far_from_edges(xy, reach: int, shape: tuple[int, int]) -> bool:
    """Whether every cell within Chebyshev distance ``reach`` of ``xy`` lies in the grid."""
    ly, lx = shape
    x, y = int(xy[0]), int(xy[1])
    return reach <= x < lx - reach and reach <= y < ly - reach


@cache
def _trap_depth(shape: tuple[int, int], max_turn_deg: int) -> int:
    """Cells from the edges within which some state is not viable (1 + the deepest one's
    distance to the nearest edge; 0 if every state is viable)."""
    ly, lx = shape
    ys, xs, _ = np.nonzero(~viable_states(shape, max_turn_deg))
    if len(xs) == 0:
        return 0
    return 1 + int(np.minimum.reduce([xs, lx - 1 - xs, ys, ly - 1 - ys]).max())


def feasible_paths(xy: tuple[int, int], heading: int, horizon: int, max_turn_deg: int,
                   shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The paths a UAV at cell ``xy`` with ``heading`` may fly: inside the grid at every step
    and ending in a viable state (one from which it can keep flying).

    Returns (index into ``path_offsets`` (K',), cells (K', H, 2) as (x, y), headings (K', H)).
    """
    offsets, headings = path_offsets(heading, horizon, max_turn_deg)
    cells = offsets + np.asarray(xy)
    if _far_from_edges(xy, horizon + _trap_depth(shape, max_turn_deg), shape):
        return np.arange(len(cells)), cells, headings  # every end state is viable
    if _far_from_edges(xy, horizon, shape):  # no path can leave the grid
        keep = np.arange(len(cells))
    else:  # a path stays in the grid iff its bounding box does
        lo, hi = path_extents(heading, horizon, max_turn_deg)
        x, y = int(xy[0]), int(xy[1])
        ly, lx = shape
        keep = np.flatnonzero((lo[:, 0] >= -x) & (lo[:, 1] >= -y) & (hi[:, 0] < lx - x)
                              & (hi[:, 1] < ly - y))
    end = cells[keep, -1]
    viable = viable_states(shape, max_turn_deg)[end[:, 1], end[:, 0], headings[keep, -1]]
    if len(keep) == len(cells) and viable.all():  # the usual case away from the edges
        return keep, cells, headings  # headings: the cache's read-only array, not a copy
    keep = keep[viable]
    return keep, cells[keep], headings[keep]


@cache
def _flat_coverage(heading: int, horizon: int, max_turn_deg: int, radius: int,
                   lx: int) -> np.ndarray:
    """``coverage_offsets`` as flat offsets dy * Lx + dx on a grid Lx wide (negative ones
    included), padding ``_FLAT_PAD``."""
    off = coverage_offsets(heading, horizon, max_turn_deg, radius)
    flat = np.where(off[..., 0] == _FAR, _FLAT_PAD, off[..., 1] * lx + off[..., 0])
    flat.setflags(write=False)
    return flat


@cache
def _split_coverage(heading: int, horizon: int, max_turn_deg: int,
                    radius: int) -> tuple[np.ndarray, np.ndarray]:
    """``coverage_offsets`` as contiguous int32 dx and dy arrays (K, C): the bounds check near
    the grid's edges reads them faster than strided (x, y) pairs."""
    off = coverage_offsets(heading, horizon, max_turn_deg, radius)
    out = (np.ascontiguousarray(off[..., 0], dtype=np.int32),
           np.ascontiguousarray(off[..., 1], dtype=np.int32))
    for a in out:
        a.setflags(write=False)
    return out


def covered_cells(xy: tuple[int, int], heading: int, horizon: int, max_turn_deg: int,
                  radius: int, shape: tuple[int, int], keep: np.ndarray) -> np.ndarray:
    """(K', C) flat indices of the distinct cells each kept path observes, -1 as padding."""
    ly, lx = shape
    x, y = int(xy[0]), int(xy[1])
    if _far_from_edges(xy, horizon + radius, shape):  # no footprint can leave the grid
        flat = _flat_coverage(heading, horizon, max_turn_deg, radius, lx)
        flat = flat if len(keep) == len(flat) else flat[keep]  # all kept: no copy
        return np.where(flat != _FLAT_PAD, flat + (y * lx + x), -1)
    dx, dy = _split_coverage(heading, horizon, max_turn_deg, radius)
    if len(keep) != len(dx):
        dx, dy = dx[keep], dy[keep]
    cx, cy = dx + np.int32(x), dy + np.int32(y)  # int32: the padding 2^30 does not overflow
    # as unsigned, a negative coordinate is huge: one comparison per axis checks both bounds
    inside = (cx.view(np.uint32) < lx) & (cy.view(np.uint32) < ly)
    return np.where(inside, cy.astype(np.int64) * lx + cx, -1)
