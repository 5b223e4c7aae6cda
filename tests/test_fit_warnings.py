"""The warnings a fit gives about itself: rank-deficient and near-singular Jacobians, large strains (issue 11)."""

import numpy as np
import pytest

from capsule_elastometry.fitting import shape_fit
from capsule_elastometry.shape.parameters import ShapeParameters
from capsule_elastometry.shape.solution import STRAIN_WARNING
from capsule_elastometry.shape.solver import solve_shape

LAYOUT = shape_fit._Layout(shell=True, free_bending=True, free_gamma=False, images=1)


def _jacobian(coupling):
    """A 5-column Jacobian of 400 residuals whose second column is (1 - coupling) x the first plus noise."""
    rng = np.random.default_rng(7)
    jacobian = rng.normal(size=(400, LAYOUT.size))
    jacobian[:, 1] = jacobian[:, 0] + coupling * rng.normal(size=400)
    return jacobian


def _warnings_of(jacobian):
    residuals = (np.random.default_rng(8).normal(scale=0.05, size=400),)
    covariance, rank, condition = shape_fit._uncertainty(jacobian, residuals, LAYOUT.size)
    values = np.full(LAYOUT.size, 10.0)
    stderr = np.sqrt(np.abs(np.diag(covariance)))
    return covariance, rank, condition, shape_fit._identifiability(values, stderr, condition, LAYOUT)


def test_a_rank_deficient_jacobian_has_no_covariance():
    covariance, rank, _, _ = _warnings_of(_jacobian(0.0))  # two equal columns
    assert rank == LAYOUT.size - 1
    assert np.all(np.isnan(covariance))


def test_a_rank_deficient_fit_is_a_failure_that_names_it(monkeypatch):
    # the real fit, with its Jacobian's rank reported one short: no numbers, the rank and the remedy named
    from capsule_elastometry.imaging.rendering import Appearance, ImageGeometry, render_shape
    from capsule_elastometry.contour import extract_contour

    solution = solve_shape(ShapeParameters("shell", 0.5, surface_tension=0.1, young_modulus=1.0,
                                           bending_modulus=1e-3))
    contour = extract_contour(render_shape(solution, ImageGeometry(rest_radius=100.0, width=400, height=260),
                                           Appearance(noise=0.01, seed=2)).image)
    monkeypatch.setattr(shape_fit, "_uncertainty", lambda j, r, p, **_: (np.full((p, p), np.nan), p - 1, np.inf))
    fit = shape_fit.fit_shape(contour, 0.5, 0.1, model="shell")
    assert not fit.success
    assert fit.message.startswith("no unique fit: the Jacobian is rank deficient (4 of 5)")
    assert "a sharper image of the rim" in fit.message
    assert np.all(np.isnan(fit.values))


def test_a_near_singular_jacobian_is_named_with_its_condition_number():
    # columns differing by 1e-7 of their size: condition ~ 1e7 > NEAR_SINGULAR = 1e6, full rank
    covariance, rank, condition, warnings = _warnings_of(_jacobian(1e-7))
    assert rank == LAYOUT.size and condition > shape_fit.NEAR_SINGULAR
    assert np.all(np.isfinite(covariance))
    assert any("near-singular" in w for w in warnings)


def test_a_well_conditioned_jacobian_gives_no_identifiability_warning():
    _, rank, condition, warnings = _warnings_of(_jacobian(1.0))
    assert rank == LAYOUT.size and condition < 100
    assert warnings == ()


def test_the_large_strain_warning_follows_the_strain():
    # the strain is computed here from the returned stretches; the warning must appear exactly
    # where max |lambda - 1| > STRAIN_WARNING under Hooke's law, and never under the neo-Hookean one
    outcomes = set()
    for sigma in (0.05, 0.5):
        for law in ("hooke", "neo-hookean"):
            solution = solve_shape(ShapeParameters("shell", sigma, surface_tension=0.0, young_modulus=1.0,
                                                   bending_modulus=1e-3, law=law))
            assert solution.success, solution.message
            contour = solution.contour
            strain = max(np.abs(contour.lambda_s - 1).max(), np.abs(contour.lambda_phi - 1).max())
            warned = any(w.startswith("large strain") for w in solution.warnings)
            assert warned == (law == "hooke" and strain > STRAIN_WARNING), (sigma, law, strain)
            outcomes.add(warned)
    assert outcomes == {True, False}


def test_a_fit_that_stopped_short_is_restarted_to_the_minimum(monkeypatch):
    # issue 11: the minimum must be a minimum. The first least squares is cut after one step and
    # reported as converged (status 'xtol'), as a trust region that shrank on steps that did not pay
    # would end: its last Jacobian still points on, so the fit must restart and end where an
    # unhindered fit ends (1e-6 relative: both converge to 1e-10)
    import scipy.optimize

    from capsule_elastometry.contour import extract_contour
    from capsule_elastometry.imaging.rendering import Appearance, ImageGeometry, render_shape

    solution = solve_shape(ShapeParameters("shell", 0.5, surface_tension=0.1, young_modulus=1.0,
                                           bending_modulus=1e-3))
    contour = extract_contour(render_shape(solution, ImageGeometry(rest_radius=100.0, width=400, height=260),
                                           Appearance(noise=0.01, seed=6)).image)
    reference = shape_fit.fit_shape(contour, 0.5, 0.1, model="shell")
    original, calls = scipy.optimize.least_squares, []

    def cut_first(*args, **kwargs):
        calls.append(1)
        if len(calls) > 1:
            return original(*args, **kwargs)
        result = original(*args, **dict(kwargs, max_nfev=1))
        result.status = 3
        return result

    monkeypatch.setattr(scipy.optimize, "least_squares", cut_first)
    fit = shape_fit.fit_shape(contour, 0.5, 0.1, model="shell")
    assert len(calls) >= 2 and fit.success
    np.testing.assert_allclose(fit.values[:2], reference.values[:2], rtol=1e-6)
    assert not any("stopped short" in w for w in fit.warnings)


def test_a_converged_fit_is_not_restarted(monkeypatch):
    # at a minimum the last step promises ~1e-12 of the cost: no restart for stopping short; the two restarts
    # of the minimum check (`_checked_minimum`) come back to the same cost by chord steps, with no least squares
    import scipy.optimize

    from capsule_elastometry.contour import extract_contour
    from capsule_elastometry.imaging.rendering import Appearance, ImageGeometry, render_shape

    solution = solve_shape(ShapeParameters("shell", 0.5, surface_tension=0.1, young_modulus=1.0,
                                           bending_modulus=1e-3))
    contour = extract_contour(render_shape(solution, ImageGeometry(rest_radius=100.0, width=400, height=260),
                                           Appearance(noise=0.01, seed=6)).image)
    original, calls = scipy.optimize.least_squares, []
    monkeypatch.setattr(scipy.optimize, "least_squares", lambda *a, **k: calls.append(1) or original(*a, **k))
    fit = shape_fit.fit_shape(contour, 0.5, 0.1, model="shell")
    assert fit.success
    assert len(calls) == 1
    assert fit.minimum_check.endswith(": the same minimum"), fit.minimum_check
