"""The path controller: follow the shortest path, avoid other robots by reciprocal velocity
obstacles (RVO), within the env's action bound and under its unchanged MPE physics.

Each step a robot's preferred velocity points at a carrot on its shortest path
(``PathGrid.waypoint``), at a speed that closes half the distance left per step, capped at
``CRUISE_SPEED``; close to its machine it heads for the machine's service point, where it
touches it (that serves it) without touching anything else.
It then picks, among a grid of actions in [-1, 1]^2, the one whose next velocity
v' = (1 - damping) v + 5 a dt best trades deviation from the preferred velocity against
the time to the first collision (van den Berg, Lin and Manocha, "Reciprocal velocity
obstacles", 2008: penalty w / t_c + |v' - v_pref|): against each other robot with the
reciprocal relative velocity 2 v' - v_i - v_j (each robot takes half the avoiding), and
against every machine but its own goal and every obstacle with v'. No maintained RVO2
package exists for Python; this sampled form vectorises over episodes, robots and
candidates at once. ``PathController`` adds what the grid does not know: detours round
robots in the way, turns at service points too close to use at once, parking, and (served
once) pressing on the machine at the end, as ``controller.press_on_goal`` does, where that
is clear.
"""

from __future__ import annotations

import numpy as np

from planopt.assign.controller import goals_from_assignment, press_on_goal, pressing_point
from planopt.assign.env import DAMPING, DT, MASS, SENSITIVITY, JobShopEnv
from planopt.assign.floor import Floor
from planopt.assign.pathgrid import SERVICE_REACH, PathGrid
from planopt.scenario import MACHINE_RADIUS, ROBOT_RADIUS

CRUISE_SPEED = 1.6       # arena units / s (MPE's top speed at full action is 2)
CLOSE_PER_STEP = 0.5     # share of the remaining distance to close each step
APPROACH = 0.15          # this close to its service point a robot heads straight for it
HORIZON = 1.0            # s: collisions later than this do not count
ROBOT_WEIGHT = 0.4       # w for other robots (arena units / s x s)
STATIC_WEIGHT = 0.6      # w for machines and obstacles
SAFETY = 0.02            # extra clearance in the collision test (arena units)
STUCK_STEPS = 5          # steps without PROGRESS before a robot looks for a detour
PROGRESS = 0.01          # arena units of distance gained that count as progress
DETOUR_STEPS = 15        # steps a detour field is followed
RETREAT = 0.36           # how far from a busy service point a robot waits its turn
ACTION_GRID = np.linspace(-1.0, 1.0, 9)
_CANDIDATES = np.stack(np.meshgrid(ACTION_GRID, ACTION_GRID), axis=-1).reshape(-1, 2)
_GAIN = SENSITIVITY * DT / MASS   # velocity change per unit action


def margin_reach(offset: np.ndarray, contact: float) -> np.ndarray:
    """(...) the centre distance to keep from each neighbour at offset (..., 2): contact plus
    SAFETY, or just contact where the robot is already inside the margin (else a robot
    brushing past a machine would count every move along it as a collision)."""
    dist = np.linalg.norm(offset, axis=-1)
    return np.where(dist < contact + SAFETY, contact, contact + SAFETY)


def time_to_contact(offset: np.ndarray, velocity: np.ndarray, reach) -> np.ndarray:
    """(...) seconds until |offset - velocity t| first falls below reach (inf if never, 0 if
    already inside and closing). offset (..., 2): other minus own position; velocity
    (..., 2): own minus other velocity."""
    b = np.sum(offset * velocity, axis=-1)
    a = np.sum(velocity * velocity, axis=-1)
    c = np.sum(offset * offset, axis=-1) - reach * reach
    disc = b * b - a * c
    root = (b - np.sqrt(np.maximum(disc, 0.0))) / np.where(a > 0, a, np.inf)
    ahead = (disc >= 0) & (b > 0)
    t = np.where(ahead, np.maximum(root, 0.0), np.inf)
    return np.where((c < 0) & (b > 0), 0.0, t)


def _penalty(ttc: np.ndarray, weight: float, horizon: np.ndarray | float = HORIZON
             ) -> np.ndarray:
    """w / t_c for contacts within the horizon (a contact now, t_c = 0, counts as one step)."""
    return np.where((ttc < horizon) | (ttc == 0), weight / np.maximum(ttc, DT), 0.0)


def rvo_actions(robot_pos: np.ndarray, robot_vel: np.ndarray, preferred: np.ndarray,
                machine_pos: np.ndarray, avoid_machine: np.ndarray, floor: Floor,
                arrive: np.ndarray | None = None, turn: np.ndarray | None = None,
                share: np.ndarray | None = None) -> np.ndarray:
    """Actions (B, n, 2) in [-1, 1]^2. robot_pos, robot_vel, preferred (B, n, 2); machine_pos
    (B, m, 2); avoid_machine (B, n, m) bool: which machines each robot keeps clear of;
    arrive (B, n): travel distance until the robot is at its goal (inf: none), beyond which
    a candidate's straight line is not followed, so contacts there do not count; turn
    (B, n): distance to the carrot, where the path may bend: machines and obstacles (which
    the path already avoids) count only up to there; share (B, n, n): the part of
    avoiding j that robot i takes on (RVO's 1/2 by default; share[i, j] + share[j, i] = 1),
    through the relative velocity (v' - v_i) / share + v_i - v_j."""
    exact = (preferred - (1.0 - DAMPING) * robot_vel) / _GAIN
    exact = exact / np.maximum(np.max(np.abs(exact), axis=-1, keepdims=True), 1.0)
    actions = np.concatenate([np.broadcast_to(_CANDIDATES, exact.shape[:2] + _CANDIDATES.shape),
                              exact[:, :, None, :]], axis=2)                  # (B, n, K, 2)
    after = (1.0 - DAMPING) * robot_vel[:, :, None, :] + _GAIN * actions     # v'
    here = robot_pos + robot_vel * DT                                        # where it will be
    cost = np.linalg.norm(after - preferred[:, :, None, :], axis=-1)         # (B, n, K)
    horizon = np.full(cost.shape, HORIZON)
    if arrive is not None:
        speed = np.linalg.norm(after, axis=-1)
        horizon = np.minimum(horizon, arrive[..., None] / np.maximum(speed, 1e-9))
    static = horizon
    if turn is not None:
        speed = np.linalg.norm(after, axis=-1)
        static = np.minimum(horizon, (turn[..., None] + SAFETY) / np.maximum(speed, 1e-9))
    n = robot_pos.shape[1]
    if n > 1:
        offset = here[:, None, :, :] - here[:, :, None, :]                    # (B, i, j, 2)
        alpha = np.full(offset.shape[:3], 0.5) if share is None else share   # (B, i, j)
        turn_i = after[:, :, None, :, :] - robot_vel[:, :, None, None, :]       # v' - v_i
        rel = (turn_i / alpha[..., None, None] + robot_vel[:, :, None, None, :]
               - robot_vel[:, None, :, None, :])                              # (B, i, j, K, 2)
        reach = margin_reach(offset, 2 * ROBOT_RADIUS)[..., None]
        ttc = time_to_contact(offset[:, :, :, None, :], rel, reach)
        ttc[:, np.arange(n), np.arange(n)] = np.inf
        cost += _penalty(ttc, ROBOT_WEIGHT, horizon[:, :, None, :]).sum(axis=2)
    if machine_pos.shape[1]:
        offset = machine_pos[:, None, :, :] - here[:, :, None, :]              # (B, n, m, 2)
        reach = margin_reach(offset, ROBOT_RADIUS + MACHINE_RADIUS)[..., None]
        ttc = time_to_contact(offset[:, :, :, None, :], after[:, :, None, :, :],
                              reach)                                          # (B, n, m, K)
        ttc = np.where(avoid_machine[..., None], ttc, np.inf)
        cost += _penalty(ttc, STATIC_WEIGHT, static[:, :, None, :]).sum(axis=2)
    if floor.count:
        cost += _floor_penalty(floor, here, after, static)
    best = np.argmin(cost, axis=2)
    return np.take_along_axis(actions, best[:, :, None, None], axis=2)[:, :, 0, :]


def _floor_penalty(floor: Floor, here: np.ndarray, after: np.ndarray, horizon: np.ndarray
                   ) -> np.ndarray:
    """(B, n, K): the time-to-contact penalty against the obstacles, by checking the
    positions a few steps ahead along each candidate velocity."""
    hit = np.full(after.shape[:3], np.inf)
    for k in range(1, int(HORIZON / DT) + 1, 2):
        ahead = here[:, :, None, :] + after * (k * DT)
        touching = floor.clearance(ahead[..., 0], ahead[..., 1]) < ROBOT_RADIUS + SAFETY
        hit = np.where(touching & ~np.isfinite(hit), k * DT, hit)
    # Already touching and getting no further out is as bad as a collision now.
    now = floor.clearance(here[..., 0], here[..., 1])[..., None]
    inside = now < ROBOT_RADIUS + SAFETY
    hit = np.where(inside & np.isfinite(hit), 0.0, hit)
    return _penalty(hit, STATIC_WEIGHT, horizon)


class PathController:
    """Drives an env's robots to their assigned machines along shortest paths (one
    ``PathGrid`` per distinct machine layout in the batch, shared by the episodes).

    The grid knows machines and obstacles, not robots, and lets a path squeeze past machines
    (at a price) where RVO will not follow it. A robot that has made no progress for
    STUCK_STEPS steps (other robots across its way, or a gap RVO keeps it out of) gets a
    detour: for DETOUR_STEPS steps it descends a field of its own, computed with the nodes
    around the other robots of its episode and those in any machine's contact zone taken
    out of the grid (kept only if it still reaches the machine)."""

    def __init__(self, env: JobShopEnv, grids: list[PathGrid]):
        self.env = env
        self.grids = grids
        # Serving in sequence, a robot whose route is done drives back to where it started
        # (its dock; ``PathGrid.parking``), out of the way of the others: parked at a service
        # point it would block the neighbouring machines' service points.
        self.home_node = [grid.parking(home) for grid, home in zip(grids, env.robot_pos,
                                                                   strict=True)]
        self.home = np.stack([grid.points[node] for grid, node in zip(grids, self.home_node,
                                                                        strict=True)])
        shape = (env.batch, env.n_robots)
        self.goal = np.full(shape, -1)
        self.best = np.full(shape, np.inf)     # least distance left so far to the goal
        self.idle_steps = np.zeros(shape, dtype=int)
        self.detours: dict[tuple[int, int], tuple[int, np.ndarray, int]] = {}

    def actions(self, assignment: np.ndarray) -> np.ndarray:
        """(B, n, 2) actions for assignment (B, n) machine indices (-1: hold where it is)."""
        env = self.env
        pos, vel, mpos = env.robot_pos, env.robot_vel, env.machine_pos
        here = pos + vel * DT
        preferred = np.zeros_like(pos)
        waiting = np.zeros(assignment.shape, dtype=bool)
        arrive = np.full(assignment.shape, np.inf)
        turn = np.full(assignment.shape, np.inf)
        for e, grid in enumerate(self.grids):
            if env.sequence:
                self._go_home(e, grid, assignment[e], here[e], preferred[e], turn[e])
            busy = np.flatnonzero(assignment[e] >= 0)
            if not busy.size:
                continue
            goal = assignment[e, busy]
            point, left = grid.waypoint(here[e, busy], None,
                                        fields=self._fields(e, grid, busy, goal))
            spot = grid.service[goal]
            near = left < APPROACH + SERVICE_REACH
            target = np.where(near[:, None], spot, point)
            waits, retreat = give_way(spot, left, here[e, busy])
            near |= waits
            waiting[e, busy] = waits
            target = np.where(waits[:, None], retreat, target)
            direction = target - here[e, busy]
            length = np.linalg.norm(direction, axis=1, keepdims=True)
            remaining = np.where(np.isfinite(left), left - SERVICE_REACH, length[:, 0])
            # Stop on the service point (touching serves) instead of ramming the centre.
            arrive[e, busy] = np.where(near, length[:, 0], np.maximum(remaining, 0.0))
            turn[e, busy] = length[:, 0]
            speed = np.minimum(CRUISE_SPEED, CLOSE_PER_STEP * arrive[e, busy] / DT)[:, None]
            preferred[e, busy] = direction / np.maximum(length, 1e-9) * speed
            self._track(e, grid, busy, goal, arrive[e, busy], here[e])
        m = mpos.shape[1]
        avoid = assignment[..., None] != np.arange(m)
        actions = rvo_actions(pos, vel, preferred, mpos, avoid, env.floor, arrive, turn)
        if env.machines_collide and not env.sequence:
            # Serving once, a robot stays at its machine: there it presses, as press_on_goal
            # does, instead of standing at its service point 0.19 from the centre, where
            # the machine's contact keeps pushing it back.
            pressing = self._may_press(assignment, here) & ~waiting
            if pressing.any():
                goals = goals_from_assignment(pos, mpos, assignment)
                pressed = press_on_goal(pos, vel, goals, assignment >= 0)
                actions = np.where(pressing[..., None], pressed, actions)
        return actions

    def _may_press(self, assignment: np.ndarray, here: np.ndarray) -> np.ndarray:
        """(B, n) robots close enough to their machine to head straight for it
        (APPROACH + SERVICE_REACH from its centre) whose pressing point, PRESS_RADIUS from the
        centre on their side, and the way there are clear of obstacles and other machines.
        assignment (B, n); here (B, n, 2) the robots' next positions."""
        mpos = self.env.machine_pos
        point, dist = pressing_point(here, goals_from_assignment(here, mpos, assignment))
        dist = dist[..., 0]
        other = assignment[..., None] != np.arange(mpos.shape[1])                 # (B, n, m)
        clear = np.ones(dist.shape, dtype=bool)
        for spot in (point, 0.5 * (point + here)):
            clear &= self.env.floor.clearance(spot[..., 0], spot[..., 1]) >= ROBOT_RADIUS
            gap = np.linalg.norm(spot[:, :, None] - mpos[:, None], axis=-1)       # (B, n, m)
            clear &= np.all(~other | (gap >= ROBOT_RADIUS + MACHINE_RADIUS), axis=-1)
        return (assignment >= 0) & (dist < APPROACH + SERVICE_REACH) & clear

    def _fields(self, e: int, grid: PathGrid, busy: np.ndarray, goal: np.ndarray
                ) -> np.ndarray:
        """(P, N) the field each busy robot descends: its detour's while one is on."""
        fields = grid.fields(goal)
        for row, i in enumerate(busy):
            detour = self.detours.get((e, int(i)))
            if detour is not None:
                machine, field, until = detour
                if machine == goal[row] and self.env.t < until:
                    fields[row] = field
                else:
                    del self.detours[(e, int(i))]
        return fields

    def _track(self, e: int, grid: PathGrid, busy: np.ndarray, goal: np.ndarray,
               arrive: np.ndarray, here: np.ndarray) -> None:
        """Count the steps each robot has gone without progress; start detours."""
        new = self.goal[e, busy] != goal
        self.goal[e, busy] = goal
        self.best[e, busy[new]] = np.inf
        self.idle_steps[e, busy[new]] = 0
        gained = arrive < self.best[e, busy] - PROGRESS
        self.best[e, busy] = np.minimum(self.best[e, busy], arrive)
        self.idle_steps[e, busy] = np.where(gained, 0, self.idle_steps[e, busy] + 1)
        for row in np.flatnonzero((self.idle_steps[e, busy] >= STUCK_STEPS)
                                  & (arrive > PROGRESS)):
            i = int(busy[row])
            others = np.delete(here, i, axis=0)
            # round the other robots if that leads there, else at least round the machines
            for blockers in (others, others[:0]):
                field = grid.detour_field(int(goal[row]), blockers, 2 * ROBOT_RADIUS + SAFETY)
                if np.isfinite(grid.waypoint(here[i:i + 1], None, fields=field[None])[1]).all():
                    self.detours[(e, i)] = (int(goal[row]), field, self.env.t + DETOUR_STEPS)
                    break
            self.idle_steps[e, i] = 0

    def _go_home(self, e: int, grid: PathGrid, assignment: np.ndarray, here: np.ndarray,
                 preferred: np.ndarray, turn: np.ndarray) -> None:
        """Preferred velocities (in place) of episode e's idle robots towards their docks."""
        idle = np.flatnonzero(assignment < 0)
        if not idle.size:
            return
        fields = grid.node_fields(self.home_node[e][idle])
        point, left = grid.waypoint(here[idle], None, fields=fields)
        home = self.home[e, idle]
        target = np.where((left < APPROACH)[:, None], home, point)
        direction = target - here[idle]
        length = np.linalg.norm(direction, axis=1, keepdims=True)
        remaining = np.where(np.isfinite(left), left, length[:, 0])[:, None]
        speed = np.minimum(CRUISE_SPEED, CLOSE_PER_STEP * remaining / DT)
        preferred[idle] = direction / np.maximum(length, 1e-9) * speed
        turn[idle] = length[:, 0]


def give_way(spot: np.ndarray, left: np.ndarray, here: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray]:
    """Robots whose service points are too close to stand at side by side (machines 0.16
    apart along a line) take turns: the one with less distance left goes first, the other
    waits RETREAT away from the first one's service point. spot, here (P, 2); left (P,).
    Returns which robots wait (P,) and where (P, 2)."""
    count = len(spot)
    clash = np.linalg.norm(spot[:, None] - spot[None], axis=-1) < 2 * ROBOT_RADIUS + SAFETY
    np.fill_diagonal(clash, False)
    order = np.lexsort((np.arange(count), left))           # by distance left, then index
    rank = np.empty(count, dtype=int)
    rank[order] = np.arange(count)
    first = clash & (rank[None, :] < rank[:, None])        # first[i, j]: j goes before i
    waits = first.any(axis=1)
    retreat = here.copy()
    for i in np.flatnonzero(waits):
        others = spot[first[i]]
        gap = here[i] - others                                 # away from their spots
        dist = np.linalg.norm(gap, axis=1)
        k = int(np.argmin(dist))
        if dist[k] < RETREAT:
            retreat[i] = others[k] + gap[k] / max(dist[k], 1e-9) * RETREAT
    return waits, retreat


def grids_for(env: JobShopEnv, resolution: float) -> list[PathGrid]:
    """One PathGrid per episode of env, built once per distinct machine layout."""
    built: dict[bytes, PathGrid] = {}
    out = []
    for mpos in env.machine_pos:
        key = mpos.tobytes()
        if key not in built:
            built[key] = PathGrid.build(env.floor, mpos, resolution)
        out.append(built[key])
    return out
