"""The shop floor's static obstacles (walls and racks as rectangles, pillars as discs).

They push robots with MPE's soft contact force (as machines do, with the obstacle's surface
in place of a landmark's disc) and every robot touching one costs a penalty. Everything is
vectorised over any leading shape of points.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planopt.scenario import AssignWorldSpec, DiscSpec

CONTACT_FORCE = 100.0    # MPE world.contact_force
CONTACT_MARGIN = 1e-3    # MPE world.contact_margin


@dataclass(frozen=True)
class Floor:
    """rects (r, 4) as [x_min, y_min, x_max, y_max]; discs (d, 3) as [x, y, radius]."""

    rects: np.ndarray
    discs: np.ndarray

    @classmethod
    def of(cls, world: AssignWorldSpec) -> Floor:
        rects = [o.rect for o in world.obstacles if not isinstance(o, DiscSpec)]
        discs = [(*o.disc, o.radius) for o in world.obstacles if isinstance(o, DiscSpec)]
        return cls(np.array(rects, dtype=float).reshape(-1, 4),
                   np.array(discs, dtype=float).reshape(-1, 3))

    @property
    def count(self) -> int:
        return len(self.rects) + len(self.discs)

    def surface(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, ...]:
        """Signed distance (k, ...) from points (x, y of any equal shape) to each obstacle's
        surface (negative inside) and the outward unit normal (ux, uy) at the nearest
        surface point: obstacle axis first, rectangles then discs."""
        signed, ux, uy = [], [], []
        if len(self.rects):
            x0, y0, x1, y1 = (self.rects[:, i].reshape((-1,) + (1,) * x.ndim) for i in range(4))
            dx = x - np.clip(x, x0, x1)
            dy = y - np.clip(y, y0, y1)
            outside = np.hypot(dx, dy)
            # Inside, the nearest face gives the depth and the way out.
            faces = np.stack([x - x0, x1 - x, y - y0, y1 - y])
            face = faces.argmin(axis=0)
            depth = faces.min(axis=0)
            inside = outside == 0
            safe = np.where(inside, 1.0, outside)
            in_x = np.choose(face, [-1.0, 1.0, 0.0, 0.0])
            in_y = np.choose(face, [0.0, 0.0, -1.0, 1.0])
            signed.append(np.where(inside, -depth, outside))
            ux.append(np.where(inside, in_x, dx / safe))
            uy.append(np.where(inside, in_y, dy / safe))
        if len(self.discs):
            cx, cy, r = (self.discs[:, i].reshape((-1,) + (1,) * x.ndim) for i in range(3))
            dx, dy = x - cx, y - cy
            dist = np.hypot(dx, dy)
            safe = np.where(dist > 0, dist, np.inf)
            signed.append(dist - r)
            # a centre exactly on the pillar's axis is pushed along +x
            ux.append(np.where(dist > 0, dx / safe, 1.0))
            uy.append(dy / safe)
        if not signed:
            empty = np.zeros((0,) + x.shape)
            return empty, empty, empty
        return np.concatenate(signed), np.concatenate(ux), np.concatenate(uy)

    def clearance(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """(...) signed distance from each point to the nearest obstacle; +inf with none."""
        if not self.count:
            return np.full(np.shape(x), np.inf)
        return self.surface(np.asarray(x, float), np.asarray(y, float))[0].min(axis=0)

    def contact(self, x: np.ndarray, y: np.ndarray, radius: float
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Soft contact force (fx, fy) on discs of ``radius`` centred at (x, y) and how many
        obstacles each touches: MPE's 100 k log(1 + exp((radius - d) / k)) along the
        normal, d the signed distance to the surface."""
        signed, ux, uy = self.surface(x, y)
        push = CONTACT_FORCE * CONTACT_MARGIN * np.logaddexp(
            0.0, (radius - signed) / CONTACT_MARGIN)
        return ((push * ux).sum(axis=0), (push * uy).sum(axis=0),
                (signed < radius).sum(axis=0))
