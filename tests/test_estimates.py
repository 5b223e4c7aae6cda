"""Stage 1 of `capsule-fit`: closed-form and solver-table estimates on rendered images (issue 5)."""

import math

import pytest

from capsule_elastometry.shape import theory
from capsule_elastometry.contour import extract_contour
from capsule_elastometry.fitting.estimates import estimate_moduli
from capsule_elastometry.fitting.solver_table import solver_table
from capsule_elastometry.shape.parameters import ShapeParameters
from capsule_elastometry.imaging.rendering import Appearance, ImageGeometry, render_shape
from capsule_elastometry.shape.solver import solve_shape

SIGMA = 0.5
CASES = [("membrane", 0.0, 0.1), ("membrane", 0.0, 1.0), ("shell", 1e-3, 0.1), ("shell", 1e-3, 1.0)]


@pytest.fixture(scope="module")
def table():
    return solver_table(0.5)


@pytest.fixture(scope="module")
def extracted():
    out = {}
    for seed, (model, bending, gamma) in enumerate(CASES):
        solution = solve_shape(ShapeParameters(model=model, sigma=SIGMA, surface_tension=gamma, young_modulus=1.0,
                                               bending_modulus=bending))
        rendered = render_shape(solution, ImageGeometry(rest_radius=150.0, width=560, height=340),
                                Appearance(blur=1.5, noise=0.02, seed=seed + 1))
        result = extract_contour(rendered.image)
        assert result.success, result.message
        out[(model, bending, gamma)] = (solution, result)
    return out


@pytest.mark.parametrize("case", CASES, ids=[f"{m}-EB{b:g}-gamma{g:g}" for m, b, g in CASES])
def test_table_recovers_young_within_5_percent(extracted, table, case):
    _, result = extracted[case]
    estimate = estimate_moduli(result, SIGMA, gamma=case[2], table=table)
    assert estimate.success, estimate.message
    error = estimate.young_modulus.value - 1.0
    cap_error = estimate.young_modulus_cap_theory.value - 1.0
    print(f"{case}: table Y error {error:+.2%}, cap theory {cap_error:+.2%}")
    assert "solver table" in estimate.young_modulus.method
    assert abs(error) < 0.05
    assert math.isfinite(cap_error) and estimate.young_modulus_cap_theory.method.startswith("cap theory")


def test_shell_bending_from_table_and_prefactors(extracted, table):
    case = ("shell", 1e-3, 0.1)
    _, result = extracted[case]
    estimate = estimate_moduli(result, SIGMA, gamma=0.1, table=table)
    assert estimate.edge_resolved and estimate.reduced_bending.unit == "E_B/(Y_2D R0^2)"
    assert estimate.bending_modulus is None  # N m needs a pixel size
    print("E_B/(Y R0^2):", estimate.reduced_bending.value, estimate.reduced_bending_paper.value)
    assert estimate.reduced_bending.value == pytest.approx(1e-3, rel=0.5)
    assert estimate.reduced_bending_paper.value > estimate.reduced_bending.value
    metric = estimate_moduli(result, SIGMA, gamma=0.1, pixel_size=1e-7, table=table)
    radius = result.profile.rest_radius * 1e-7
    assert metric.bending_modulus.unit == "N m"
    assert metric.bending_modulus.value == pytest.approx(estimate.reduced_bending.value * radius**2
                                                         * metric.young_modulus.value, rel=1e-9)


def test_membrane_rim_gives_upper_bound(extracted, table):
    _, result = extracted[("membrane", 0.0, 0.1)]
    estimate = estimate_moduli(result, SIGMA, gamma=0.1, table=table)
    assert not estimate.edge_resolved
    if estimate.reduced_bending is not None:
        assert estimate.reduced_bending.bound == "upper"
    assert any("upper bound" in w for w in estimate.warnings)


def test_unknown_gamma_gives_labelled_bounds(extracted, table):
    _, result = extracted[("membrane", 0.0, 1.0)]
    estimate = estimate_moduli(result, SIGMA, table=table)
    assert estimate.young_modulus.bound == "upper" and "gamma = 0" in estimate.young_modulus.method
    assert estimate.young_modulus.value > 1.0
    assert estimate.surface_tension.bound == "upper" and estimate.surface_tension.value > 1.0
    assert estimate.rim_tension.value == pytest.approx(SIGMA / (2 * math.cos(estimate.effective_contact_angle)))


def test_thickness_path_is_eq_eb(extracted, table):
    _, result = extracted[("shell", 1e-3, 0.1)]
    thickness = 0.02 * 150.0  # px: sqrt(12 (1 - nu^2) E_B / Y) = 0.095 R0 at the truth; any positive H
    estimate = estimate_moduli(result, SIGMA, gamma=0.1, thickness=thickness, table=table)
    y = estimate.young_modulus.value
    eb = estimate.reduced_bending.value * y * estimate.rest_radius**2
    assert y == pytest.approx(12 * 0.75 * eb / thickness**2, rel=1e-9)
    bending, young = theory.moduli_from_curvature_and_thickness(estimate.edge_curvature, thickness, SIGMA)
    assert y == pytest.approx(float(young), rel=1e-12) and "EBkappa" in estimate.young_modulus.method


def test_bad_inputs_name_the_argument(extracted, table):
    _, shell = extracted[("shell", 1e-3, 0.1)]
    _, membrane = extracted[("membrane", 0.0, 0.1)]
    for sigma in (0.0, -1.0, math.nan, math.inf, "x"):
        with pytest.raises(ValueError, match="`sigma`"):
            estimate_moduli(shell, sigma, table=table)
    with pytest.raises(ValueError, match="`gamma`"):
        estimate_moduli(shell, SIGMA, gamma=-0.1, table=table)
    with pytest.raises(ValueError, match="`thickness`"):
        estimate_moduli(shell, SIGMA, thickness=0.0, table=table)
    with pytest.raises(ValueError, match="`thickness`"):
        estimate_moduli(membrane, SIGMA, thickness=3.0, table=table)
    with pytest.raises(ValueError, match="`pixel_size`"):
        estimate_moduli(shell, SIGMA, pixel_size=-1.0, table=table)
    with pytest.raises(ValueError, match="`poisson`"):
        estimate_moduli(shell, SIGMA, poisson=0.1, table=table)


def test_table_matches_solver_off_grid(table):
    # between nodes in gamma, sigma and E_B: the interpolation error is far below the 5% budget
    for model, bending, gamma, sigma in (("membrane", 0.0, 0.2, 0.7), ("shell", 3e-3, 0.5, 0.33)):
        solution = solve_shape(ShapeParameters(model=model, sigma=sigma, surface_tension=gamma, young_modulus=1.0,
                                               bending_modulus=bending))
        assert table.reduced_height(sigma, gamma, bending) == pytest.approx(solution.height, rel=1e-2)
