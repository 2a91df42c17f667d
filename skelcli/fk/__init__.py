"""``skelcli.fk``: forward kinematics, world(n) = world(parent(n)) · local(n) (re-exported from
``skelcli.model.fk``).

    from skelcli.fk import relative, solve_fk
    world = solve_fk(parents, local)      # (..., N, 4, 4)
    rel = relative(world, m)              # ᵐTₙ = world(m)⁻¹ · world(n)

May import: ``skelcli.model.fk`` (what it re-exports). Nothing below imports it.
"""

from __future__ import annotations

from ..model.fk import check_parents, levels_of, relative, solve_fk, solve_fk_numpy

__all__ = ["check_parents", "levels_of", "relative", "solve_fk", "solve_fk_numpy"]
