"""The window objective J as a model linear in path binaries plus cover binaries on contested
cells (docs/design.md §3.5); shared by the exact (CP-SAT) and relaxed (LP, QP) solvers.

The model's paths of all UAVs are numbered flat: path p is window path ``path_index[p]`` of
UAV ``path_uav[p]``; paths another path of the same UAV dominates are left out (see
``undominated``), and ``restrict`` drops more (the exact solver's LP fixing). For a plan
(one path per UAV, y_p in {0, 1}) the model's value

    constant + path_gain @ y + cell_value @ z,   z_c = min(1, cover[c] @ y)

equals the evaluator's J (up to floating-point summation order):

- ``path_gain`` holds each path's own terms wV JV_i + wE JE_i plus wC V(c) of every cell that
  only this UAV can cover (the union indicator of such a cell is linear in y);
- a cell that one UAV covers with every one of its paths is in the union whatever the plan:
  its wC V(c) goes to ``constant``;
- the remaining cells, coverable by two or more UAVs, are *contested*: they get a cover
  variable z_c <= cover[c] @ y (V >= 0, so a maximiser sets z_c = min(1, ...)).

Conflicts are at-most-one rows over paths: a vertex row per (step, cell) that two or more
UAVs can occupy, a swap row per (step, undirected move) that two or more UAVs can make (two
UAVs making the same directed move would also share a cell, so the row is still valid).
UAVs that share no contested cell and no conflict row cannot interact in this window;
``groups`` are the connected components of that relation, solvable apart.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from planopt.search.window import Window


@dataclass(frozen=True, eq=False)
class WindowModel:
    """Linear data of one window. P paths in all, C contested cells, R conflict rows."""

    offset: np.ndarray        # (n + 1,) first flat path of each UAV; offset[n] = P
    path_uav: np.ndarray      # (P,)
    path_index: np.ndarray    # (P,) index of the path among its UAV's window paths
    representative: tuple[np.ndarray, ...]  # (K_i,) a kept path dominating window path k
    path_gain: np.ndarray     # (P,) linear coefficient of y_p
    constant: float           # wC V of the cells covered whatever the plan
    cells: np.ndarray         # (C,) flat grid index of each contested cell
    cell_value: np.ndarray    # (C,) wC V(c) of each contested cell, >= 0
    cover: sp.csr_matrix      # (C, P) 1 where path p covers contested cell c
    cover_count: np.ndarray   # (C,) number of UAVs that can cover the cell
    conflicts: sp.csr_matrix  # (R, P) at-most-one rows
    groups: tuple[np.ndarray, ...]  # UAV indices of each independent group

    @property
    def n_paths(self) -> int:
        return len(self.path_uav)

    def flat(self, choice) -> np.ndarray:
        """Flat model path of each UAV's window path (raises KeyError if one was pruned)."""
        out = []
        for i, k in enumerate(choice):
            lo, hi = self.offset[i], self.offset[i + 1]
            at = lo + np.searchsorted(self.path_index[lo:hi], k)
            if at >= hi or self.path_index[at] != k:
                raise KeyError(f"UAV {i}: path {k} is not in the model (dominated)")
            out.append(at)
        return np.array(out, dtype=np.int64)

    def lift(self, choice) -> tuple[int, ...]:
        """A plan of kept paths no worse than ``choice`` and conflict-free if it is."""
        return tuple(int(self.representative[i][k]) for i, k in enumerate(choice))

    def choice(self, flat_paths) -> tuple[int, ...]:
        """Window path indices of one flat model path per UAV."""
        flat_paths = np.sort(np.asarray(flat_paths, dtype=np.int64))
        return tuple(int(v) for v in self.path_index[flat_paths])

    def on_window(self, y: np.ndarray) -> list[np.ndarray]:
        """A vector over model paths as one vector per UAV over its window paths (pruned
        paths 0)."""
        out = []
        for i, k in enumerate(self.representative):
            lo, hi = self.offset[i], self.offset[i + 1]
            part = np.zeros(len(k))
            part[self.path_index[lo:hi]] = y[lo:hi]
            out.append(part)
        return out

    def trivial_bound(self) -> float:
        """Every UAV on its best path and every contested cell covered: a bound on J."""
        best = np.maximum.reduceat(self.path_gain, self.offset[:-1]).sum()
        return float(self.constant + best + self.cell_value.sum())

    def value(self, choice) -> float:
        """The model's value of a plan of model paths (equals the evaluator's J; a check)."""
        y = np.zeros(self.n_paths)
        y[self.flat(choice)] = 1.0
        z = np.minimum(1.0, self.cover @ y)
        return float(self.constant + self.path_gain @ y + self.cell_value @ z)


def _rows(keys: np.ndarray, uav: np.ndarray, path: np.ndarray, n_paths: int) -> sp.csr_matrix:
    """At-most-one rows: one per key that paths of two or more distinct UAVs share."""
    n = int(uav.max(initial=0)) + 1
    pair_keys = np.unique(keys * n + uav) // n  # each (key, UAV) once
    shared_keys, n_uavs = np.unique(pair_keys, return_counts=True)
    shared_keys = shared_keys[n_uavs >= 2]
    pos = np.minimum(np.searchsorted(shared_keys, keys), max(len(shared_keys) - 1, 0))
    hit = shared_keys[pos] == keys if len(shared_keys) else np.zeros(len(keys), dtype=bool)
    return sp.csr_matrix((np.ones(int(hit.sum())), (pos[hit], path[hit])),
                         shape=(len(shared_keys), n_paths))


def _groups(n: int, links: list[np.ndarray]) -> tuple[np.ndarray, ...]:
    """Connected components of UAVs linked by ``links`` (each (L, 2) UAV pairs)."""
    pairs = np.concatenate([np.empty((0, 2), dtype=np.int64), *links])
    graph = sp.coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    return tuple(np.flatnonzero(label == g) for g in range(label.max() + 1))


def _row_links(rows: sp.csr_matrix, path_uav: np.ndarray) -> np.ndarray:
    """UAV pairs that share a row: each entry's UAV linked to its row's first UAV."""
    rows = rows.tocsr()
    rows.sort_indices()
    entry_row = np.repeat(np.arange(rows.shape[0]), np.diff(rows.indptr))
    first = path_uav[rows.indices[rows.indptr[:-1]]] if rows.nnz else np.empty(0, np.int64)
    return np.stack([first[entry_row], path_uav[rows.indices]], axis=1)


def build_model(window: Window, prune_limit: int = 1000) -> WindowModel:
    """The window's model over the paths no other path of the same UAV dominates (an
    optimal plan always exists among those, so the optimum is unchanged). A UAV with more
    than ``prune_limit`` paths keeps them all: the pairwise test costs K^2 (0: no pruning)."""
    every = [np.arange(k) for k in window.path_counts()]
    model = _assemble(window, every, every)
    if prune_limit <= 0:
        return model
    kept, representative = undominated(model, prune_limit)
    if sum(map(len, kept)) == model.n_paths:
        return model
    return _assemble(window, kept, representative)


def restrict(window: Window, model: WindowModel, keep: np.ndarray) -> WindowModel:
    """The model over the paths where ``keep`` (P,) is True (each UAV must keep one)."""
    kept = [model.path_index[model.offset[i]:model.offset[i + 1]][
        keep[model.offset[i]:model.offset[i + 1]]] for i in range(len(model.offset) - 1)]
    representative = []
    for i, rep in enumerate(model.representative):
        # a dropped stand-in leaves its paths without one (-1): only kept plans are lifted
        representative.append(np.where(np.isin(rep, kept[i]), rep, -1))
    return _assemble(window, kept, representative)


def undominated(model: WindowModel, limit: int) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Per UAV, the window path indices no other path dominates, and for every window path
    a kept path that dominates it (itself if kept).

    Path l dominates path k of the same UAV when its linear gain is no smaller, it covers
    every contested cell k covers and sits in no conflict row k is not in: swapping k for l
    keeps any plan feasible and J no lower. Exact ties keep the lower index.
    """
    cover_t, rows_t = model.cover.T.tocsr(), model.conflicts.T.tocsr()
    keep, rep = [], []
    for i in range(len(model.offset) - 1):
        lo, hi = model.offset[i], model.offset[i + 1]
        if hi - lo > limit:
            keep.append(model.path_index[lo:hi])
            rep.append(model.path_index[lo:hi])
            continue
        gain = model.path_gain[lo:hi]
        shared_cov, shared_row = _gram(cover_t[lo:hi]), _gram(rows_t[lo:hi])
        n_cov, n_row = np.diag(shared_cov), np.diag(shared_row)
        # dom[k, l]: l dominates k
        covers_k = shared_cov == n_cov[:, None]
        within_k = shared_row == n_row[None, :]
        no_worse = gain[None, :] >= gain[:, None]
        strict = ((gain[None, :] > gain[:, None]) | (n_cov[None, :] > n_cov[:, None])
                  | (n_row[None, :] < n_row[:, None]))
        index = np.arange(hi - lo)
        dom = covers_k & within_k & no_worse & (strict | (index[None, :] < index[:, None]))
        np.fill_diagonal(dom, False)
        kept = ~dom.any(axis=1)
        # a maximal dominator is kept; the best kept one by gain stands in for k
        by_gain = np.where(dom & kept[None, :], gain[None, :], -np.inf)
        best = np.where(kept, index, np.argmax(by_gain, axis=1))
        keep.append(model.path_index[lo:hi][kept])
        rep.append(model.path_index[lo:hi][best])
    return keep, rep


def _gram(rows: sp.csr_matrix) -> np.ndarray:
    """[k, l] = number of columns rows k and l share (dense BLAS on the used columns)."""
    used = np.unique(rows.indices)
    dense = rows[:, used].toarray().astype(np.float32)  # counts < 2^24: exact in float32
    return dense @ dense.T


def _conflict_rows(window: Window, kept: list[np.ndarray], path_uav: np.ndarray) -> sp.csr_matrix:
    """(R, P) at-most-one rows: a vertex row per (step, cell) and a swap row per (step,
    undirected move) that paths of two or more UAVs share (positions 0..H, the start
    cell prepended)."""
    n_cells, h = window.n_cells, window.horizon
    n_paths = len(path_uav)
    full = [np.concatenate([np.full((len(k), 1), window.start_cell[i]), window.paths[i][k]],
                           axis=1) for i, k in enumerate(kept)]
    full = np.concatenate(full).astype(np.int64)           # (P, H + 1)
    steps = np.arange(1, h + 1)
    vertex_keys = (steps[None, :] * n_cells + full[:, 1:]).ravel()
    lo = np.minimum(full[:, :-1], full[:, 1:])
    hi = np.maximum(full[:, :-1], full[:, 1:])
    swap_keys = ((steps[None, :] * n_cells + lo) * n_cells + hi).ravel()
    path_of = np.repeat(np.arange(n_paths), h)
    uav_of = path_uav[path_of]
    return sp.vstack([_rows(vertex_keys, uav_of, path_of, n_paths),
                      _rows(swap_keys, uav_of, path_of, n_paths)]).tocsr()


def _assemble(window: Window, kept: list[np.ndarray],
              representative: list[np.ndarray]) -> WindowModel:
    """The model over the paths ``kept[i]`` (window path indices) of each UAV i."""
    n, n_cells = window.n_uavs, window.n_cells
    counts = np.array([len(k) for k in kept])
    offset = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    n_paths = int(offset[-1])
    path_uav = np.repeat(np.arange(n), counts)
    path_index = np.concatenate(kept).astype(np.int64)
    wc_value = window.w_coordination * window.swarm_value

    # (path, cell) incidences of every path's distinct covered cells
    inc_path, inc_cell = [], []
    for i in range(n):
        cov = window.covered[i][kept[i]]
        k, col = np.nonzero(cov >= 0)
        inc_path.append(offset[i] + k)
        inc_cell.append(cov[k, col])
    inc_path = np.concatenate(inc_path)
    inc_cell = np.concatenate(inc_cell)
    inc_uav = path_uav[inc_path]
    per_uav = np.bincount(inc_uav * n_cells + inc_cell, minlength=n * n_cells).reshape(n, n_cells)
    sure = (per_uav == counts[:, None]).any(axis=0)
    coverers = (per_uav > 0).sum(axis=0)
    contested = (coverers >= 2) & ~sure
    single = (coverers == 1) & ~sure

    path_gain = np.concatenate([window.own_gain(i)[kept[i]] for i in range(n)]).astype(float)
    lone = single[inc_cell]
    path_gain += np.bincount(inc_path[lone], wc_value[inc_cell[lone]], minlength=n_paths)
    constant = float(wc_value[sure].sum())

    cells = np.flatnonzero(contested)
    cell_row = np.full(n_cells, -1)
    cell_row[cells] = np.arange(len(cells))
    keep = contested[inc_cell]
    cover = sp.csr_matrix((np.ones(int(keep.sum())), (cell_row[inc_cell[keep]], inc_path[keep])),
                          shape=(len(cells), n_paths))

    conflicts = _conflict_rows(window, kept, path_uav)
    links = [_row_links(conflicts, path_uav), _row_links(cover, path_uav)]
    return WindowModel(offset=offset, path_uav=path_uav, path_index=path_index,
                       representative=tuple(representative),
                       path_gain=path_gain, constant=constant, cells=cells,
                       cell_value=wc_value[cells], cover=cover, cover_count=coverers[cells],
                       conflicts=conflicts, groups=_groups(n, links))
