"""Stage 2 of `capsule-fit`: the full shape fit on rendered images, gamma given (issue 5)."""

import math

import numpy as np
import pytest

from capsule_elastometry.contour import extract_contour
from capsule_elastometry.contour.result import ContourResult
from capsule_elastometry.fitting import shape_fit
from capsule_elastometry.fitting.shape_fit import fit_shape
from capsule_elastometry.shape.parameters import ShapeParameters
from capsule_elastometry.imaging.rendering import Appearance, ImageGeometry, render_shape
from capsule_elastometry.shape.solver import solve_shape

SIGMA, GAMMA, BENDING = 0.5, 0.1, 1e-3
GEOMETRY = ImageGeometry(rest_radius=150.0, width=560, height=340)


def _extract(model, bending, seed):
    solution = solve_shape(ShapeParameters(model=model, sigma=SIGMA, surface_tension=GAMMA, young_modulus=1.0,
                                           bending_modulus=bending))
    rendered = render_shape(solution, GEOMETRY, Appearance(blur=1.5, noise=0.02, seed=seed))
    result = extract_contour(rendered.image)
    assert result.success, result.message
    return result


@pytest.fixture(scope="module")
def shell():
    return _extract("shell", BENDING, 3)


@pytest.fixture(scope="module")
def membrane():
    return _extract("membrane", 0.0, 4)


@pytest.fixture(scope="module")
def shell_fit(shell):
    return fit_shape(shell, SIGMA, GAMMA, model="shell")


def test_shell_recovers_young_and_bending(shell_fit):
    fit = shell_fit
    assert fit.success, fit.message
    young_error = fit.young_modulus - 1.0
    bending_error = fit.value("reduced_bending") / BENDING - 1.0
    print(f"shell: Y error {young_error:+.2e} (stderr {fit.error('young_modulus'):.2e}), E_B error "
          f"{bending_error:+.2e} (relative stderr {fit.error('reduced_bending') / BENDING:.2e}), "
          f"rms {fit.residual_rms_px:.3f} px, {fit.iterations} evaluations, condition {fit.condition_number:.1f}")
    assert abs(young_error) < 0.01
    assert abs(bending_error) < 0.10
    assert fit.residual_rms_px < 0.1


def test_shell_reports_errors_and_geometry(shell, shell_fit):
    fit = shell_fit
    assert fit.names == ("young_modulus", "reduced_bending", "axis_x", "interface_y", "rest_radius")
    assert np.all(np.isfinite(fit.stderr)) and np.all(fit.stderr > 0)
    assert fit.rank == 5 and math.isfinite(fit.condition_number)
    # the truth within a few reported standard errors (observed: ~0.2 for Y_2D, ~0.5 for E_B)
    assert abs(fit.young_modulus - 1.0) < 4 * fit.error("young_modulus")
    assert abs(fit.value("reduced_bending") - BENDING) < 4 * fit.error("reduced_bending")
    assert np.allclose(np.diag(fit.correlation), 1.0) and np.all(np.abs(fit.correlation) <= 1 + 1e-12)
    axis_x, interface_y = GEOMETRY.centre
    assert fit.value("axis_x") == pytest.approx(axis_x, abs=0.05)
    assert fit.value("interface_y") == pytest.approx(interface_y, abs=0.05)
    assert fit.value("rest_radius") == pytest.approx(150.0, abs=0.05)
    assert fit.residuals[0].shape == shell.outline_x.shape and fit.solution.success


def test_membrane_recovers_young(membrane):
    fit = fit_shape(membrane, SIGMA, GAMMA, model="membrane")
    assert fit.success, fit.message
    error = fit.young_modulus - 1.0
    print(f"membrane: Y error {error:+.2e} (stderr {fit.error('young_modulus'):.2e}), "
          f"rms {fit.residual_rms_px:.3f} px")
    assert fit.names == ("young_modulus", "axis_x", "interface_y", "rest_radius")
    assert abs(error) < 0.01 and fit.residual_rms_px < 0.1
    assert math.isnan(fit.value("reduced_bending"))


def test_far_start_converges(shell):
    fit = fit_shape(shell, SIGMA, GAMMA, model="shell", start=(2.0, 3e-3))
    assert fit.success, fit.message
    print(f"far start: Y error {fit.young_modulus - 1:+.2e}, {fit.iterations} evaluations")
    assert abs(fit.young_modulus - 1.0) < 0.01
    assert abs(fit.value("reduced_bending") / BENDING - 1.0) < 0.10


def test_non_convergence_is_reported(shell, monkeypatch):
    monkeypatch.setattr(shape_fit, "EVALUATIONS_PER_PARAMETER", 0.2)
    fit = fit_shape(shell, SIGMA, GAMMA, model="shell", start=(2.0, 3e-3))
    assert not fit.success and not fit
    assert "did not converge" in fit.message
    assert np.all(np.isnan(fit.values)) and np.all(np.isnan(fit.stderr))


def test_deterministic(shell, shell_fit):
    again = fit_shape(shell, SIGMA, GAMMA, model="shell")
    assert np.array_equal(again.values, shell_fit.values)


@pytest.mark.parametrize("kwargs, name", [
    ({"sigma": math.nan}, "sigma"),
    ({"sigma": -1.0}, "sigma"),
    ({"gamma": -0.1}, "gamma"),
    ({"gamma": "x"}, "gamma"),
    ({"model": "liquid"}, "model"),
    ({"poisson": 1.0}, "poisson"),
    ({"start": (-1.0, 1e-3)}, "start"),
])
def test_bad_inputs_raise(shell, kwargs, name):
    arguments = {"contour_result": shell, "sigma": SIGMA, "gamma": GAMMA, "model": "shell"} | kwargs
    with pytest.raises(ValueError, match=name):
        fit_shape(**arguments)


def test_failed_contour_raises():
    with pytest.raises(ValueError, match="contour_result"):
        fit_shape(ContourResult(success=False, message="no capsule"), SIGMA, GAMMA)


def test_reported_errors_match_the_scatter_over_noise_seeds():
    # Statistical check with fixed seeds (10 noise realisations): the errors in
    # units of the reported standard error should scatter with sd ~1 and no bias.
    # With 10 samples the sd itself is known to ~25%, hence the band 0.6-1.4.
    # Observed: sd 0.89 (Y), 0.99 (E_B); without the correlation-time correction
    # of the residual variance it was 2.0 and 2.2.
    scores = []
    for seed in range(10, 20):
        fit = fit_shape(_extract("shell", BENDING, seed), SIGMA, GAMMA, model="shell")
        assert fit.success, fit.message
        scores.append([(fit.values[0] - 1.0) / fit.stderr[0], (fit.values[1] - BENDING) / fit.stderr[1]])
    scores = np.array(scores)
    assert np.all((scores.std(axis=0) > 0.6) & (scores.std(axis=0) < 1.4)), scores.std(axis=0)
    assert np.all(np.abs(scores.mean(axis=0)) < 1.0), scores.mean(axis=0)  # bias below one standard error


def test_correlation_time_of_white_and_smoothed_noise():
    rng = np.random.default_rng(0)
    white = rng.normal(size=20000)
    assert shape_fit.correlation_time(white) == pytest.approx(1.0, abs=0.1)
    # a 5-point moving average of white noise has tau = 5 (sum of its autocorrelation)
    smoothed = np.convolve(white, np.ones(5) / 5, mode="valid")
    assert shape_fit.correlation_time(smoothed) == pytest.approx(5.0, rel=0.1)


def test_a_wrong_model_is_flagged_by_systematic_residuals(shell):
    # a membrane cannot bend smoothly at the rim: fitted to a shell's outline its residuals
    # are correlated over ~40 points, while the shell's own fit shows edge noise (~5)
    wrong = fit_shape(shell, SIGMA, GAMMA, model="membrane")
    assert wrong.success
    assert any("systematic" in warning for warning in wrong.warnings), wrong.warnings
    assert shape_fit.correlation_time(wrong.residuals[0]) > shape_fit.SYSTEMATIC_RESIDUALS


def test_the_right_model_has_no_misfit_warning(shell_fit):
    assert not any("systematic" in warning for warning in shell_fit.warnings)
    assert shape_fit.correlation_time(shell_fit.residuals[0]) < 10


def _membrane_image(sigma, gamma, rest_radius, noise, seed=1):
    solution = solve_shape(ShapeParameters(model="membrane", sigma=sigma, surface_tension=gamma, young_modulus=1.0))
    geometry = ImageGeometry(rest_radius=rest_radius, width=int(3.8 * rest_radius), height=int(2.4 * rest_radius))
    result = extract_contour(render_shape(solution, geometry, Appearance(blur=1.5, noise=noise, seed=seed)).image)
    assert result.success, result.message
    return result


def test_gamma_dominated_membrane_with_gamma_given():
    # gamma/Y = 10: the elastic part of the tension is a tenth of the whole, so the
    # outline moves little with Y_2D and the finite-difference Jacobian needs outlines
    # that move smoothly with the moduli. On the solver's adaptive mesh they jumped by
    # ~1e-3 px between solves and the fit stopped at Y = 1.285 (16 standard errors off);
    # on a fixed mesh it recovers Y within its standard error (~1.5%), hence 3 SE / 5%
    contour = _membrane_image(5.0, 10.0, 150.0, 0.02)
    fit = fit_shape(contour, 5.0, 10.0, model="membrane")
    assert fit.success, fit.message
    assert abs(fit.young_modulus - 1.0) < min(3 * fit.error("young_modulus"), 0.05)


def test_gamma_free_far_from_every_start():
    # truth gamma = 2 sigma; the best of the gamma starts begins at Y = 1.33 and the fit
    # must travel along the strongly correlated Y-gamma valley (correlation -0.99)
    contour = _membrane_image(5.0, 10.0, 150.0, 0.02)
    fit = fit_shape(contour, 5.0, None, model="membrane")
    assert fit.success, fit.message
    assert abs(fit.young_modulus - 1.0) < 3 * fit.error("young_modulus")
    assert abs(fit.surface_tension - 10.0) < 3 * fit.error("surface_tension")


def test_an_undetermined_young_modulus_is_said_plainly():
    # sigma = gamma = 10 Y_2D, a small noisy image: the shape is nearly the liquid lens,
    # and Y_2D (with gamma free) is not determined; the fit must say so and name the remedy.
    # (At noise 0.05 this 60 px image's outline halves differ by 12 px: an extraction failure.)
    contour = _membrane_image(10.0, 10.0, 60.0, 0.03)
    fit = fit_shape(contour, 10.0, None, model="membrane")
    assert fit.success, fit.message
    assert fit.error("young_modulus") > 0.5 * fit.young_modulus
    notes = " ".join(fit.warnings)
    assert "Y_2D is not determined" in notes and "--gamma" in notes and "--sigma" in notes


def test_reported_edge_bias_shift_matches_refits_of_biased_outlines(shell):
    # The fit reports the largest linearised change of each value under smooth edge-bias
    # patterns (1, cos k phi, sin k phi, k <= 12) of 0.01 px. Check it by brute force:
    # move the extracted points 0.01 px along the model's outward normal with each
    # pattern, refit from the converged values, and take the largest change of Y_2D.
    # A 0.01 px change is deep in the linear regime, so the two agree to ~1% (the
    # refits' own convergence); 10% allows for that.
    from dataclasses import replace

    from capsule_elastometry.fitting.outline_model import signed_distances

    fit = fit_shape(shell, SIGMA, None, model="shell")
    assert fit.success, fit.message
    _, nx, ny, _, _ = signed_distances(shell.outline_x, shell.outline_y, *fit.model_outlines[0])
    phi = np.arctan2(fit.value("interface_y") - shell.outline_y, shell.outline_x - fit.value("axis_x"))
    patterns = [np.ones_like(phi)] + [f(k * phi) for k in range(1, shape_fit.BIAS_HARMONICS + 1)
                                      for f in (np.cos, np.sin)]
    start = (fit.young_modulus, fit.value("reduced_bending"), fit.surface_tension)
    changes = []
    for pattern in patterns:
        moved = replace(shell, outline_x=shell.outline_x + 0.01 * pattern * nx,
                        outline_y=shell.outline_y + 0.01 * pattern * ny)
        refit = fit_shape(moved, SIGMA, None, model="shell", start=start)
        assert refit.success, refit.message
        changes.append(refit.young_modulus - fit.young_modulus)
    worst = changes[int(np.argmax(np.abs(changes)))]
    reported = fit.edge_bias_shift[fit.names.index("young_modulus")]
    print(f"edge bias: refit {worst:+.3e}, reported {reported:+.3e}")
    assert reported == pytest.approx(worst, rel=0.10)


def test_thick_shell_with_gamma_free_converges_within_its_errors():
    # issue 11: E_B/(Y R0^2) = 0.1, gamma/Y = 0.1, sigma/Y = 1 with gamma free once stopped on the
    # evaluation limit: stage 1 starts E_B a factor ~10 low and the fit needs ~80 evaluations to get
    # there. Tolerance: 3 standard errors (the image noise is the only random error here, and a
    # 3-sigma band misses a correct fit with probability 0.3% per modulus), and at most 2%.
    solution = solve_shape(ShapeParameters(model="shell", sigma=1.0, surface_tension=0.1, young_modulus=1.0,
                                           bending_modulus=0.1))
    image = render_shape(solution, ImageGeometry(rest_radius=150.0, width=700, height=500),
                         Appearance(noise=0.01, seed=3)).image
    fit = fit_shape(extract_contour(image), 1.0, model="shell")
    assert fit.success, fit.message
    truths = {"young_modulus": 1.0, "reduced_bending": 0.1, "surface_tension": 0.1}
    for name, truth in truths.items():
        error = fit.value(name) - truth
        print(f"{name}: {fit.value(name):.5g} (truth {truth}), stderr {fit.error(name):.2g}")
        assert abs(error) < 3.0 * fit.error(name) and abs(error) < 0.02 * truth


def test_a_poisson_ratio_other_than_one_half_is_fitted_and_matters():
    # issue 11: --poisson in the fit. An image of a nu = 0.3 shell fitted with nu = 0.3 recovers
    # Y_2D and E_B within 3 standard errors (the noise is the only random error, 0.3% two-sided
    # miss rate) and 2%; fitted with nu = 1/2 instead, Y_2D moves by more than 5 of them, so the
    # ratio is really used.
    solution = solve_shape(ShapeParameters(model="shell", sigma=SIGMA, surface_tension=GAMMA, young_modulus=1.0,
                                           bending_modulus=BENDING, poisson=0.3))
    contour = extract_contour(render_shape(solution, GEOMETRY, Appearance(blur=1.5, noise=0.02, seed=8)).image)
    fit = fit_shape(contour, SIGMA, GAMMA, model="shell", poisson=0.3)
    assert fit.success, fit.message
    for name, truth in (("young_modulus", 1.0), ("reduced_bending", BENDING)):
        error = fit.value(name) - truth
        print(f"nu = 0.3: {name} {fit.value(name):.5g} (truth {truth}), stderr {fit.error(name):.2g}")
        assert abs(error) < 3.0 * fit.error(name) and abs(error) < 0.02 * truth
    wrong = fit_shape(contour, SIGMA, GAMMA, model="shell", poisson=0.5)
    print(f"fitted with nu = 1/2: Y_2D {wrong.young_modulus:.5g}")
    assert abs(wrong.young_modulus - fit.young_modulus) > 5.0 * fit.error("young_modulus")


def test_cramer_rao_bound_at_the_truth_matches_the_fits_own_errors():
    # the bound is (J^T J)^-1 sigma_e^2 tau at the truth, the fit's standard errors the same at the
    # fitted point: on a clean rendering (fit within ~1 SE of the truth) the two agree to ~10%;
    # and the bound scales with the edge noise: four times the image noise, ~four times the bound
    # (2.5-5.5: the edge noise is not exactly proportional, 8-bit quantisation adds a floor)
    solution = solve_shape(ShapeParameters(model="shell", sigma=SIGMA, surface_tension=GAMMA, young_modulus=1.0,
                                           bending_modulus=BENDING))
    bounds = []
    for noise in (0.01, 0.04):
        rendered = render_shape(solution, GEOMETRY, Appearance(blur=1.5, noise=noise, seed=5))
        contour = extract_contour(rendered.image)
        truth = {"young_modulus": 1.0, "reduced_bending": BENDING, "surface_tension": GAMMA,
                 "axis_x": rendered.axis_x, "interface_y": rendered.interface_y, "rest_radius": rendered.rest_radius}
        names, covariance = shape_fit.cramer_rao_covariance(contour, SIGMA, truth, model="shell")
        bound = np.sqrt(np.diag(covariance))
        bounds.append(bound)
        if noise == 0.01:
            fit = fit_shape(contour, SIGMA, GAMMA, model="shell")
            assert names == fit.names
            np.testing.assert_allclose(bound[:2], fit.stderr[:2], rtol=0.1)
    ratio = bounds[1][:2] / bounds[0][:2]
    print("bound ratio for 4x the noise:", ratio)
    assert np.all((ratio > 2.5) & (ratio < 5.5))


def test_the_model_outline_has_no_zero_length_edge_at_either_apex():
    # a degenerate edge (the closing one at the lower apex, or where the halves meet at the upper)
    # has no normal: points whose nearest vertex is an apex then jumped between 0 and their real
    # distance, which wrecked the Jacobian of a half-profile contour's fit (it stopped far from the truth)
    from capsule_elastometry.fitting.outline_model import _outline

    solution = solve_shape(ShapeParameters(model="shell", sigma=SIGMA, surface_tension=GAMMA, young_modulus=1.0,
                                           bending_modulus=BENDING))
    contour = solution.contour
    x, y = _outline(contour.r, contour.z, (100.0, 80.0), 50.0, 0.02)
    edges = np.hypot(np.diff(np.append(x, x[0])), np.diff(np.append(y, y[0])))
    assert edges.min() > 1e-9


def test_the_jacobian_matches_central_differences_on_a_half_profile():
    # the shipped exact half profile of shell_clean: the analytic geometric columns and the
    # forward-difference moduli columns must match central differences of the residuals (1e-2:
    # the forward difference's truncation and the solver's tolerance)
    import json
    from pathlib import Path

    from capsule_elastometry.fitting.pipeline import FitTask, extract

    samples = Path(__file__).resolve().parent.parent / "sample_contours"
    truth = json.loads((samples / "shell_clean.json").read_text())["physical"]
    task = FitTask(str(samples / "shell_clean_profile.csv"), truth["sigma_N_per_m"], gamma=truth["gamma_N_per_m"])
    contour = extract(task)
    layout = shape_fit._Layout(shell=True, free_bending=True, free_gamma=False, images=1)
    problem = shape_fit._JointProblem([contour], [truth["sigma_N_per_m"]], truth["gamma_N_per_m"], None, layout,
                                      "shell", 0.5, None, shape_fit._material("hooke", 1.0, 0.5))
    x = problem.origin(truth["young_2d_N_per_m"] * 1.01, 1.1e-3, 0.0)
    jacobian = problem.jacobian(x)
    for column in range(x.size):
        step = np.zeros_like(x)
        step[column] = 1e-4 if column < layout.moduli else 1e-3
        central = (problem.residuals(x + step) - problem.residuals(x - step)) / (2 * step[column])
        assert np.linalg.norm(jacobian[:, column] - central) < 1e-2 * np.linalg.norm(central), column
