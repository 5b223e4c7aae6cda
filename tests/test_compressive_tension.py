"""The paper's claim 'no compressive tension occurs for sigma > 0', tested on a grid.

Finding (see the closing note of issue 2): the claim holds for gamma >= 0.1 Y_2D
over sigma/Y = 0.05 ... 2 and E_B/(Y R0^2) = 0 ... 1e-2, but fails for shells
with gamma <~ 0.01 Y_2D at small loads (sigma/Y <= 0.2, E_B >= 1e-3): the hoop
tension tau_phi turns negative at mid-latitude or, together with tau_s, at
the isotropic apex, where the
bending rigidity resists the flattening of the lens. The wrinkling warning must
fire exactly where a tension is negative.
"""

import pytest

from capsule_elastometry.shape.parameters import ShapeParameters
from capsule_elastometry.shape.solver import solve_sweep

SIGMAS = (0.05, 0.2, 0.5, 1.0, 2.0)
GRID = [(gamma, bending) for gamma in (0.0, 0.01, 0.1, 1.0) for bending in (0.0, 1e-4, 1e-3, 1e-2)]


def sweep(gamma, bending):
    model = "membrane" if bending == 0 else "shell"
    return solve_sweep(ShapeParameters(model=model, sigma=0.0, surface_tension=gamma, young_modulus=1.0,
                                       bending_modulus=bending), SIGMAS)


@pytest.fixture(scope="module")
def grid():
    return {key: sweep(*key) for key in GRID}


def test_every_grid_point_converges(grid):
    failed = [(key, s.parameters.sigma, s.message) for key, sols in grid.items() for s in sols if not s.success]
    assert not failed


def test_warning_fires_exactly_where_tension_is_compressive(grid):
    for solutions in grid.values():
        for s in solutions:
            tension = min(s.contour.tau_s.min(), s.contour.tau_phi.min())
            warned = any(w.startswith("compressive tension") for w in s.warnings)
            # the warning threshold is -1e-9 T (rounding of a zero tension is not compression)
            assert warned == (tension < -1e-9), (s.parameters, tension, s.warnings)


def test_claim_holds_for_gamma_at_least_a_tenth_of_young(grid):
    for (gamma, bending), solutions in grid.items():
        if gamma >= 0.1:
            assert all(s.min_tension > 0 for s in solutions), (gamma, bending)


def test_claim_fails_for_stiff_shells_at_small_gamma(grid):
    # the counterexample the paper's claim misses, with margin against rounding
    compressed = [s for s in grid[0.0, 1e-2] if s.min_tension < -1e-3]
    assert {s.parameters.sigma for s in compressed} >= {0.05, 0.2}
    where = compressed[0].contour
    # it is the hoop tension (at the apex, where stresses are isotropic, both are equal)
    assert where.tau_phi.min() <= where.tau_s.min() + 1e-12
