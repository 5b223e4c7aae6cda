"""Three points of the issue-11 grid (tests/grid_trials.py), fitted with gamma given and free (issue 11, parts 1-3).

The full grid is `benchmarks/fit_grid.py` (its measured summary: docs/fit_statistics.md,
section 12). These three of its 60 points are a shell at gamma = 0 and sigma/Y_2D = 1.36
with a dark edge (R0 235 px, read noise 7.5), a membrane at gamma/Y_2D = 0.3 (R0 90 px) and
a thick shell at gamma/Y_2D = 0.26 with a 3 px rim edge (R0 162 px), the three cheapest of
the first four; together ~15 s on an idle 2-core machine, ~45 s on a loaded one. Each image
comes from the independent microscope model.
"""

import math

import pytest

from grid_trials import TARGETS, design, run_point

POINTS = (0, 2, 3)
#: the size of the grid whose points these are
GRID = 60
#: |error| / bound and |error| / SE above which a value fails. The issue asks for errors within 2x of the
#: Cramer-Rao floor: an error of sd 2 bounds exceeds 4 bounds with probability 4.6%, an efficient one
#: (sd 1) with 6e-5; the same for error / SE with honest error bars (sd 1). The fixed seeds make the
#: outcome deterministic: at these points the largest ratio is ~1.2
RATIO_LIMIT = 4.0


@pytest.fixture(scope="module", params=POINTS, ids=lambda index: f"point {index}")
def result(request):
    outcome = run_point(design(GRID)[request.param])
    assert "error" not in outcome, outcome.get("error")
    return outcome


def test_both_fits_converge_at_a_checked_minimum(result):
    for fit in result["fits"]:
        assert fit["converged"], fit["message"]
        assert fit["minimum_check"].endswith(": the same minimum"), fit["minimum_check"]
        assert not fit["at_floor"]


def test_gamma_given_meets_the_targets_where_the_bound_allows_it(result):
    given = next(fit for fit in result["fits"] if not fit["gamma_free"])
    checked = 0
    for name, target in TARGETS.items():
        quantity = given["quantities"].get(name)
        # the condition "where the Cramer-Rao bound allows it": a bound below a third of the target
        if quantity is None or not quantity["bound"] < target / 3:
            continue
        checked += 1
        assert abs(quantity["relative_error"]) <= target, (name, quantity)
    # each point but the membrane (its Y_2D bound is 0.24%, above 0.5% / 3) has a modulus the targets apply to
    assert checked >= (0 if result["model"] == "membrane" else 1)


def test_errors_are_near_the_cramer_rao_floor_and_within_their_error_bars(result):
    for fit in result["fits"]:
        for name, quantity in fit["quantities"].items():
            assert math.isfinite(quantity["bound"]) and quantity["bound"] > 0, name
            assert abs(quantity["error_over_bound"]) < RATIO_LIMIT, (fit["gamma_free"], name, quantity)
            assert abs(quantity["error_over_se"]) < RATIO_LIMIT, (fit["gamma_free"], name, quantity)
