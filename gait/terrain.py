"""The terrain hint of seed 2 §4: the ground as flat treads between step edges, heights known in advance
(from parameters; no perception).

``Terrain(edges_m, heights_m)``: the ground is at height 0 before ``edges_m[0]`` and at ``heights_m[i]``
from ``edges_m[i]`` on (world x forward, z up, m). :meth:`Terrain.stairs` builds ``n`` steps of ``height``
up, a landing, then ``n`` down -- what ``walker trial --terrain stairs:H:N`` asks for.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

from walker_config.spec import ParamError

__all__ = ["Terrain"]

STAIRS_START_M = 1.2  # x of the first riser: a few steps of walking on the flat first
STAIRS_TREAD_M = 0.6  # two nominal strides per tread


@dataclass(frozen=True)
class Terrain:
    edges_m: tuple[float, ...] = ()
    heights_m: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if len(self.edges_m) != len(self.heights_m):
            raise ParamError(f"terrain: {len(self.edges_m)} edges but {len(self.heights_m)} heights")
        if not all(math.isfinite(v) for v in (*self.edges_m, *self.heights_m)):
            raise ParamError("terrain: edges and heights must be finite numbers")
        if list(self.edges_m) != sorted(set(self.edges_m)):
            raise ParamError(f"terrain: edges must increase, got {list(self.edges_m)}")

    @property
    def flat(self) -> bool:
        return not any(self.heights_m)

    def height(self, x_m: float) -> float:
        """Ground height at ``x_m``."""
        i = bisect.bisect_right(self.edges_m, x_m)
        return 0.0 if i == 0 else self.heights_m[i - 1]

    def edge_distance(self, x_m: float) -> float:
        """Distance from ``x_m`` to the nearest edge (inf on a flat floor)."""
        return min((abs(x_m - e) for e in self.edges_m), default=math.inf)

    def foothold_ok(self, x_m: float, margin_m: float, riser_margin_m: float) -> bool:
        """A foot may land at ``x_m``: at least ``margin_m`` past the edge behind it and before a drop
        ahead, and ``riser_margin_m`` before a riser ahead -- that foot swings up over it next."""
        i = bisect.bisect_right(self.edges_m, x_m)
        if i > 0 and x_m - self.edges_m[i - 1] < margin_m:
            return False
        if i < len(self.edges_m):
            ahead = self.heights_m[i] - (self.heights_m[i - 1] if i else 0.0)
            return self.edges_m[i] - x_m >= (riser_margin_m if ahead > 0 else margin_m)
        return True

    def treads(self) -> list[tuple[float, float, float]]:
        """``(x_from, x_to, height)`` of every raised tread (the last runs to ``x_from + 100`` m)."""
        if not self.edges_m:
            return []
        ends = [*self.edges_m[1:], self.edges_m[-1] + 100.0]
        return [(a, b, h) for a, b, h in zip(self.edges_m, ends, self.heights_m, strict=True) if h]

    @classmethod
    def stairs(cls, height_m: float, n: int, start_m: float = STAIRS_START_M,
               tread_m: float = STAIRS_TREAD_M) -> Terrain:
        """``n`` steps of ``height_m`` up from ``start_m``, each ``tread_m`` deep, a landing of one tread,
        then ``n`` steps down to the floor."""
        if not (n >= 1 and 0.0 < height_m <= 0.1 and tread_m > 0):
            raise ParamError(f"stairs: need n >= 1 steps of height in (0, 0.1] m, got {n} x {height_m} m")
        # the landing (one tread at the top) belongs to the last step up: no edge at k = n
        edges = [start_m + k * tread_m for k in range(2 * n + 1) if k != n]
        heights = [height_m * (k + 1) for k in range(n)] + [height_m * (n - 1 - k) for k in range(n)]
        return cls(tuple(edges), tuple(heights))

    @classmethod
    def parse(cls, text: str) -> Terrain:
        """``flat`` or ``stairs:H:N`` (N steps of H m up, then down)."""
        if text == "flat":
            return cls()
        parts = text.split(":")
        if len(parts) != 3 or parts[0] != "stairs":
            raise ParamError(f"terrain {text!r}: expected flat or stairs:H:N (H m per step, N steps)")
        try:
            height, n = float(parts[1]), int(parts[2])
        except ValueError:
            raise ParamError(f"terrain {text!r}: H is a height in m, N a whole number of steps") from None
        return cls.stairs(height, n)
