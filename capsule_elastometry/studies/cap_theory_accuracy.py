"""Error of cap theory's Y_2D inversion against the solver (numbers quoted in `estimates`)."""

from __future__ import annotations

import math

__all__ = ["cap_theory_errors"]

#: gamma / Y_2D -> sigma / gamma values measured by default (sigma / Y_2D <= 2, shells stall beyond ~0.87 at 10)
REGIMES = {10.0: (0.2, 0.5, 0.8), 1.0: (0.2, 0.5, 1.0, 1.5), 0.1: (1.0, 5.0, 10.0, 20.0)}


def cap_theory_errors(regimes=None, model="membrane", bending=0.0, poisson=0.5):
    """Relative error of cap theory's Y_2D from the solver's exact height.

    Returns
    -------
    list of (gamma / Y, sigma / gamma, h / R0, relative error of Y_2D or NaN)
    """
    from capsule_elastometry.shape import theory
    from capsule_elastometry.shape.parameters import ShapeParameters
    from capsule_elastometry.shape.solver import solve_shape

    rows = []
    for gamma, ratios in (regimes or REGIMES).items():
        for ratio in ratios:
            sigma = ratio * gamma
            solution = solve_shape(ShapeParameters(model=model, sigma=sigma, surface_tension=gamma, young_modulus=1.0,
                                                   bending_modulus=bending, poisson=poisson))
            error = math.nan
            if solution.success:
                try:
                    error = float(theory.cap_theory_young_modulus(solution.height, sigma, gamma, poisson)) - 1.0
                except ValueError:
                    pass
            rows.append((gamma, ratio, solution.height, error))
    return rows
