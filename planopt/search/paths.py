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
    in_grid,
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


def feasible_paths(xy: tuple[int, int], heading: int, horizon: int, max_turn_deg: int,
                   shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The paths a UAV at cell ``xy`` with ``heading`` may fly: inside the grid at every step
    and ending in a viable state (one from which it can keep flying).

    Returns (index into ``path_offsets`` (K',), cells (K', H, 2) as (x, y), headings (K', H)).
    """
    offsets, headings = path_offsets(heading, horizon, max_turn_deg)
    cells = offsets + np.asarray(xy)
    if _far_from_edges(xy, horizon, shape):  # no path can leave the grid
        keep = np.arange(len(cells))
    else:
        keep = np.flatnonzero(in_grid(cells, shape).all(axis=1))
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


def covered_cells(xy: tuple[int, int], heading: int, horizon: int, max_turn_deg: int,
                  radius: int, shape: tuple[int, int], keep: np.ndarray) -> np.ndarray:
    """(K', C) flat indices of the distinct cells each kept path observes, -1 as padding."""
    lx = shape[1]
    x, y = int(xy[0]), int(xy[1])
    if _far_from_edges(xy, horizon + radius, shape):  # no footprint can leave the grid
        flat = _flat_coverage(heading, horizon, max_turn_deg, radius, lx)
        flat = flat if len(keep) == len(flat) else flat[keep]  # all kept: no copy
        return np.where(flat != _FLAT_PAD, flat + (y * lx + x), -1)
    pts = coverage_offsets(heading, horizon, max_turn_deg, radius)[keep] + np.asarray(xy)
    return np.where(in_grid(pts, shape), pts[..., 1] * lx + pts[..., 0], -1)
