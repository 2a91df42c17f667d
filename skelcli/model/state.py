"""Hierarchy state: the local transforms of a hierarchy (animate these) and the world
transforms forward kinematics makes of them (render these), kept apart from the
hierarchy resource itself."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .fk import solve_fk
from .hierarchy import Hierarchy


@dataclass
class HierarchyState:
    """Locals (F, N, 4, 4) of ``hierarchy`` at ``times`` (None: rest/pose only)."""

    hierarchy: Hierarchy
    local: np.ndarray
    times: np.ndarray | None = None
    world: np.ndarray | None = None

    def solve(self) -> np.ndarray:
        """Run forward kinematics; caches and returns the world transforms."""
        if self.world is None:
            self.world = solve_fk(self.hierarchy.parents, self.local)
        return self.world
