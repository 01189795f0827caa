"""Shortest paths on the shop floor: a grid graph around obstacles and machines.

Nodes are the points of a square grid (``resolution`` apart) over the arena and a margin
around it (MPE has no walls, so a robot may pass outside [-1, 1]^2). A node is blocked
where a robot centred there would overlap an obstacle. Near a machine a robot touches it
(a penalty unless the machine needs material), so edges inside a machine's contact zone
cost ``CONTACT_DETOUR`` times their length: paths go round machines where they can and
through a gap narrower than a robot only where nothing else leads to the task. Edges join
each node to its 16 neighbours (the 8 around it and the 8 a knight's move away), so path
lengths come out a few per cent over the true shortest (about 3 % on open ground, 6 % round
a wall's end at the default 0.05 resolution); an edge never cuts past a blocked node.

Each machine j has a virtual source node joined to the free nodes around its service point
(where a robot touches it with the most room to spare; edge weight: the distance to that
point plus the point's distance to the centre). One Dijkstra run from that
source (scipy.sparse.csgraph) gives the travel distance from every node to machine j,
which is also what the path controller descends.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components, dijkstra
from scipy.spatial import cKDTree

from planopt.assign.floor import Floor
from planopt.scenario import ARENA, MACHINE_RADIUS, ROBOT_RADIUS

MARGIN = 0.01            # clearance kept beyond contact (arena units)
CONTACT_DETOUR = 4.0     # edge-length factor inside a machine's contact zone
BORDER = 0.25            # the grid reaches this far beyond the arena
CONTACT_REACH = ROBOT_RADIUS + MACHINE_RADIUS
SERVICE_REACH = CONTACT_REACH - 0.01   # centre distance a robot serves a machine from
SERVICE_ANGLES = 72


def service_points(machine_pos: np.ndarray, floor: Floor) -> np.ndarray:
    """(m, 2) for each machine the point at SERVICE_REACH from its centre (touching it)
    with the most clearance (up to a robot radius) from the other machines, the obstacles
    and the robots serving earlier machines: where a robot stands to serve it without
    touching anything else if it can."""
    angle = np.linspace(0.0, 2 * np.pi, SERVICE_ANGLES, endpoint=False)
    ring = SERVICE_REACH * np.stack([np.cos(angle), np.sin(angle)], axis=1)     # (A, 2)
    spots = machine_pos[:, None, :] + ring[None]                                # (m, A, 2)
    clear = np.full(spots.shape[:2], np.inf)
    if len(machine_pos) > 1:
        # the two nearest machines of each spot: its own (at SERVICE_REACH) and the next
        dist, index = cKDTree(machine_pos).query(spots.reshape(-1, 2), k=2)
        own = np.repeat(np.arange(len(machine_pos)), SERVICE_ANGLES)
        other = np.where(index[:, 0] == own, dist[:, 1], dist[:, 0])
        clear = other.reshape(spots.shape[:2]) - CONTACT_REACH
    if floor.count:
        clear = np.minimum(clear, floor.clearance(spots[..., 0], spots[..., 1]) - ROBOT_RADIUS)
    # Room beyond a robot's size does not matter; among spots with enough, the one nearest
    # the arena's middle wins, so that an open machine is served from inside.
    clear = np.minimum(clear, ROBOT_RADIUS) - 1e-3 * np.linalg.norm(spots, axis=-1)
    chosen = np.zeros((len(machine_pos), 2))
    # Machine by machine, the service points already chosen count as robots standing there:
    # neighbours along a line get points on alternate sides where both sides are open, so
    # that two robots can serve them at once. Only machines whose points can come within
    # two robot radii of each other matter.
    near = cKDTree(machine_pos).query_ball_point(machine_pos,
                                                2 * SERVICE_REACH + 2 * ROBOT_RADIUS)
    for j in range(len(machine_pos)):
        room = clear[j]
        earlier = [k for k in near[j] if k < j]
        if earlier:
            gap = spots[j][:, None, :] - chosen[earlier][None]
            side = np.sqrt((gap * gap).sum(axis=-1).min(axis=1))
            # ... but never at the cost of touching a machine or an obstacle
            fits = room >= min(room.max(), 0.0)
            room = np.where(fits, np.minimum(room, side - 2 * ROBOT_RADIUS), -np.inf)
        chosen[j] = spots[j, np.argmax(room)]
    return chosen
# 16-neighbourhood offsets with the nodes each edge passes next to (both must be free)
_OFFSETS = [(1, 0, ()), (0, 1, ()), (1, 1, ((1, 0), (0, 1))), (1, -1, ((1, 0), (0, -1))),
            (2, 1, ((1, 0), (1, 1))), (1, 2, ((0, 1), (1, 1))),
            (2, -1, ((1, 0), (1, -1))), (1, -2, ((0, -1), (1, -1)))]


@dataclass
class PathGrid:
    """The grid of one floor with its machines at ``machine_pos`` (m, 2).

    ``service`` (m, 2) where a robot stands to serve each machine (``service_points``);
    ``xs`` (s,) node coordinates on each axis; ``points`` (N, 2), N = s * s, node (i, j) at
    index i * s + j with x = xs[i], y = xs[j]; ``free`` (N,) wall-free nodes; ``graph``
    (N + m, N + m) directed edge lengths, the last m nodes being the machines' sources.
    Distance fields are computed on demand and kept (``field``)."""

    resolution: float
    xs: np.ndarray
    points: np.ndarray
    free: np.ndarray
    zone: np.ndarray
    machine_pos: np.ndarray
    graph: csr_matrix
    service: np.ndarray
    _fields: dict[int, np.ndarray] = field(default_factory=dict, repr=False)

    @classmethod
    def build(cls, floor: Floor, machine_pos: np.ndarray, resolution: float) -> PathGrid:
        bound = ARENA + BORDER
        xs = np.arange(-bound, bound + resolution / 2, resolution)
        s = xs.size
        gx, gy = np.meshgrid(xs, xs, indexing="ij")
        points = np.stack([gx.ravel(), gy.ravel()], axis=1)
        free = floor.clearance(points[:, 0], points[:, 1]) >= ROBOT_RADIUS + MARGIN
        machine_pos = np.asarray(machine_pos, dtype=float).reshape(-1, 2)
        zone = np.zeros(len(points), dtype=bool)
        if len(machine_pos):
            zone = cKDTree(machine_pos).query(points)[0] < CONTACT_REACH + MARGIN
        rows, cols, weights = _grid_edges(free.reshape(s, s), zone.reshape(s, s), resolution)
        # Each machine's source joins the free nodes around its service point.
        service = service_points(machine_pos, floor)
        around = cKDTree(points).query_ball_point(service, 2 * resolution) if len(service) \
            else []
        machine = np.repeat(np.arange(len(around)), [len(a) for a in around])
        node = np.concatenate([np.asarray(a, dtype=int) for a in around]) if len(around) \
            else np.zeros(0, dtype=int)
        # Attach outside every contact zone where the machine allows it, so that the last
        # stretch is not charged as a contact; a machine crowded all round keeps them all.
        keep = free[node] & ~zone[node]
        crowded = ~np.isin(np.arange(len(service)), machine[keep])
        keep |= free[node] & crowded[machine]
        node, machine = node[keep], machine[keep]
        n = len(points)
        rows = np.concatenate([rows, n + machine])
        cols = np.concatenate([cols, node])
        weights = np.concatenate([weights, np.linalg.norm(points[node] - service[machine], axis=1)
                                  + SERVICE_REACH])
        size = n + len(machine_pos)
        graph = csr_matrix((weights, (rows, cols)), shape=(size, size))
        return cls(resolution, xs, points, free, zone, machine_pos, graph, service)

    @property
    def n_nodes(self) -> int:
        return len(self.points)

    def fields(self, machines) -> np.ndarray:
        """(k, N) travel distance from every node to each of ``machines`` (indices); inf
        where a node cannot reach it."""
        machines = [int(j) for j in np.atleast_1d(machines)]
        todo = [j for j in dict.fromkeys(machines) if j not in self._fields]
        if todo:
            dist = dijkstra(self.graph, directed=True, indices=[self.n_nodes + j for j in todo])
            # Dijkstra ran from the machine outwards; the grid's edges are symmetric, so
            # this is the distance from each node to the machine.
            for j, row in zip(todo, dist, strict=True):
                self._fields[j] = row[:self.n_nodes]
        if not machines:
            return np.zeros((0, self.n_nodes))
        return np.stack([self._fields[j] for j in machines])

    def node_fields(self, nodes) -> np.ndarray:
        """(k, N) travel distance from every node to each of ``nodes`` (grid indices)."""
        nodes = [int(v) for v in np.atleast_1d(nodes)]
        key = [("node", v) for v in nodes]
        todo = [v for v, k in zip(nodes, key, strict=True) if k not in self._fields]
        if todo:
            for v, row in zip(todo, dijkstra(self.graph, directed=True, indices=todo),
                              strict=True):
                self._fields[("node", v)] = row[:self.n_nodes]
        return np.stack([self._fields[k] for k in key]) if key else np.zeros((0, self.n_nodes))

    def detour_field(self, machine: int, blockers: np.ndarray, radius: float) -> np.ndarray:
        """(N,) travel distance to ``machine`` with the nodes within ``radius`` of each of
        ``blockers`` (k, 2) (robots parked in the way) and every node in a machine's contact
        zone taken out of the grid: a way round that touches nothing (inf where none)."""
        from scipy.sparse import diags

        keep = np.ones(self.graph.shape[0])
        keep[:self.n_nodes][self.zone] = 0.0
        if len(blockers):
            hit = cKDTree(self.points).query_ball_point(np.asarray(blockers, float), radius)
            for nodes in hit:
                keep[np.asarray(nodes, dtype=int)] = 0.0
        mask = diags(keep)
        graph = (mask @ self.graph @ mask).tocsr()
        graph.eliminate_zeros()
        return dijkstra(graph, directed=True, indices=[self.n_nodes + int(machine)])[0][
            :self.n_nodes]

    def _window(self, pos: np.ndarray, reach: int) -> np.ndarray:
        """(P, w) node indices of the (2 reach)^2 nodes around each of pos (P, 2)."""
        s = self.xs.size
        base = np.floor((pos - self.xs[0]) / self.resolution).astype(int)
        steps = np.arange(-reach + 1, reach + 1)
        ii = np.clip(base[:, 0, None] + steps, 0, s - 1)
        jj = np.clip(base[:, 1, None] + steps, 0, s - 1)
        return (ii[:, :, None] * s + jj[:, None, :]).reshape(len(pos), -1)

    def distance(self, pos: np.ndarray, machines) -> np.ndarray:
        """(P, k) travel distance from points pos (P, 2) to machines (k,) indices: the best
        of the nearby nodes' fields plus the straight step to that node."""
        pos = np.asarray(pos, dtype=float).reshape(-1, 2)
        fields = self.fields(machines)                                       # (k, N)
        near = self._window(pos, 2)                                          # (P, w)
        step = np.linalg.norm(self.points[near] - pos[:, None, :], axis=-1)  # (P, w)
        step = np.where(self.free[near], step, np.inf)
        out = np.min(fields[:, near] + step[None], axis=2).T
        stuck = ~np.isfinite(out).any(axis=1) if out.size else np.zeros(len(pos), bool)
        if stuck.any():
            # A robot pressed into an obstacle has no free node near it: it starts from
            # the nearest free node (what the obstacle's push does to it).
            node = self.nearest_free(pos[stuck])
            out[stuck] = (fields[:, node] + np.linalg.norm(
                self.points[node] - pos[stuck], axis=1)[None]).T
        return out

    def parking(self, pos: np.ndarray) -> np.ndarray:
        """(P,) the node each of pos (P, 2) parks at: the nearest wall-free node inside the
        arena, outside every contact zone and at least two robot radii (+ margin) from every
        service point, so that a parked robot blocks no machine (the nearest free node if
        the floor has no such place)."""
        pos = np.asarray(pos, dtype=float).reshape(-1, 2)
        ok = self.free & ~self.zone & np.all(np.abs(self.points) <= ARENA, axis=1)
        if len(self.service):
            ok &= cKDTree(self.service).query(self.points)[0] >= 2 * ROBOT_RADIUS + 2 * MARGIN
        if not ok.any():
            return self.nearest_free(pos)
        index = np.flatnonzero(ok)
        return index[cKDTree(self.points[index]).query(pos)[1]]

    @cached_property
    def _free_nodes(self) -> tuple[np.ndarray, cKDTree]:
        """The wall-free nodes' indices and a KD-tree of their points."""
        index = np.flatnonzero(self.free)
        return index, cKDTree(self.points[index])

    def nearest_free(self, pos: np.ndarray) -> np.ndarray:
        """(P,) index of the wall-free node nearest to each of pos (P, 2)."""
        index, tree = self._free_nodes
        return index[tree.query(pos)[1]]

    def between(self, machines) -> np.ndarray:
        """(k, k) travel distance from machine a's centre to machine b's (0 on the diagonal)."""
        machines = [int(j) for j in np.atleast_1d(machines)]
        fields = self.fields(machines)
        sources = self.graph[[self.n_nodes + j for j in machines]]          # (k, N + m)
        out = np.empty((len(machines), len(machines)))
        for b in range(len(machines)):
            ring, weight = sources[b].indices, sources[b].data
            arrive = fields[:, ring] + weight[None] if ring.size else \
                np.full((len(machines), 1), np.inf)
            out[:, b] = arrive.min(axis=1)
        np.fill_diagonal(out, 0.0)
        return out

    def waypoint(self, pos: np.ndarray, machine: np.ndarray, reach: int = 3,
                 fields: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The point (P, 2) robots at pos (P, 2) head for on their way to machine (P,)
        indices, and the travel distance (P,) left through it: among the nodes within
        ``reach`` cells, the one that minimises the straight step to it plus its distance to
        the machine (a carrot on the shortest path). A robot with no free node near it
        heads for the nearest one (distance inf). With ``fields`` (P, N) each robot descends
        its own row instead (``machine`` is then ignored)."""
        pos = np.asarray(pos, dtype=float).reshape(-1, 2)
        if fields is None:
            machine = np.asarray(machine, dtype=int).reshape(-1)
            wanted = np.unique(machine)
            fields = self.fields(wanted)
            row = np.searchsorted(wanted, machine)
        else:
            row = np.arange(len(pos))
        near = self._window(pos, reach)
        step = np.linalg.norm(self.points[near] - pos[:, None, :], axis=-1)
        step = np.where(self.free[near], step, np.inf)
        total = fields[row[:, None], near] + step
        pick = np.argmin(total, axis=1)
        best = near[np.arange(len(pos)), pick]
        remaining = total[np.arange(len(pos)), pick]
        lost = ~np.isfinite(remaining)
        if lost.any():
            best[lost] = self.nearest_free(pos[lost])
            remaining[lost] = np.inf
        return self.points[best], remaining

    def reachable(self, starts: np.ndarray | None = None) -> np.ndarray:
        """(m,) bool: which machines a robot can reach at all (through contact zones if it
        must, never through an obstacle), from the nodes at ``starts`` (P, 2), or without
        starts from the largest wall-free part of the grid inside the arena."""
        n = self.n_nodes
        _, label = connected_components(self.graph, directed=True, connection="weak")
        if starts is None:
            inside = self.free & np.all(np.abs(self.points) <= ARENA, axis=1)
            if not inside.any():
                return np.zeros(len(self.machine_pos), dtype=bool)
            home = {int(np.bincount(label[:n][inside]).argmax())}
        else:
            near = self._window(np.asarray(starts, float).reshape(-1, 2), 2)
            home = {int(x) for x in label[near[self.free[near]]]}
        sources = self.graph[n:]
        return np.array([row.indices.size > 0 and int(label[row.indices[0]]) in home
                         for row in sources], dtype=bool)


def _grid_edges(free: np.ndarray, zone: np.ndarray, resolution: float):
    """Both directions of every 16-neighbourhood edge between wall-free nodes of an s x s
    grid: (rows, cols, lengths), lengths times CONTACT_DETOUR where an end is in a zone."""
    s = free.shape[0]
    index = np.arange(s * s).reshape(s, s)
    rows, cols, weights = [], [], []
    for di, dj, beside in _OFFSETS:
        i0, i1 = max(0, -di), s - max(0, di)
        j0, j1 = max(0, -dj), s - max(0, dj)
        ok = free[i0:i1, j0:j1] & free[i0 + di:i1 + di, j0 + dj:j1 + dj]
        for bi, bj in beside:
            ok &= free[i0 + bi:i1 + bi, j0 + bj:j1 + bj]
        a = index[i0:i1, j0:j1][ok]
        b = index[i0 + di:i1 + di, j0 + dj:j1 + dj][ok]
        contact = zone.ravel()[a] | zone.ravel()[b]
        length = resolution * np.hypot(di, dj) * np.where(contact, CONTACT_DETOUR, 1.0)
        rows += [a, b]
        cols += [b, a]
        weights += [length, length]
    return np.concatenate(rows), np.concatenate(cols), np.concatenate(weights)
