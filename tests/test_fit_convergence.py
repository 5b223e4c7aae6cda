"""The fit ends everywhere in parameter space, with a named reason where it cannot, from good starts (issue 11).

A membrane fitted as a shell has no rim to resolve: the cost keeps falling as E_B
goes to 0, and without a floor the fit walked E_B / (Y_2D R0^2) down to ~1e-6,
where one solve takes 5-40 s, for minutes. A fit may also run out of wall time;
it then says so and reports no numbers.
"""

import math
import time

import numpy as np
import pytest

from grid_trials import design, extracted, fit_point

from capsule_elastometry.contour import extract_contour
from capsule_elastometry.fitting import pipeline, shape_fit
from capsule_elastometry.fitting.pipeline import FitTask, run_task
from capsule_elastometry.fitting.report import FitContext, fit_record
from capsule_elastometry.fitting.shape_fit import fit_shape
from capsule_elastometry.imaging.rendering import Appearance, ImageGeometry, render_shape, write_image
from capsule_elastometry.shape.parameters import ShapeParameters
from capsule_elastometry.shape.solver import solve_shape

SIGMA, GAMMA = 0.5, 0.1
REST_RADIUS_PX = 150.0


@pytest.fixture(scope="module")
def membrane():
    """A rendered membrane (a kinked rim: E_B = 0) at R0 = 150 px, blur 1.5 px."""
    solution = solve_shape(ShapeParameters(model="membrane", sigma=SIGMA, surface_tension=GAMMA, young_modulus=1.0))
    geometry = ImageGeometry(rest_radius=REST_RADIUS_PX, width=560, height=340)
    result = extract_contour(render_shape(solution, geometry, Appearance(blur=1.5, noise=0.02, seed=4)).image)
    assert result.success, result.message
    return result


def test_a_membrane_fitted_as_a_shell_ends_on_the_bending_floor_saying_so(membrane):
    began = time.perf_counter()
    fit = fit_shape(membrane, SIGMA, GAMMA, model="shell")
    elapsed = time.perf_counter() - began
    assert fit.success, fit.message
    assert fit.bending_at_floor
    assert any(w.startswith("E_B is not resolved") for w in fit.warnings), fit.warnings
    # the floor, checked against the solver's own rim curvature rather than the scaling law that sets it: the
    # law's local prefactor runs 1.1-2.7 against C_E = 1.79 (docs/fit_statistics.md section 10), so the rim
    # radius at the floor lies within a factor 1.25 of RIM_FLOOR_PX; below a pixel is what the floor is for
    rim_px = fit.value("rest_radius") / fit.solution.edge_curvature
    assert 0.5 * shape_fit.RIM_FLOOR_PX < rim_px < 1.0
    # 2-5 s on this machine with the floor; without it the fit ran for minutes (solves of 5-40 s each)
    assert elapsed < 30.0
    record = fit_record(fit, FitContext())
    assert record["reduced_bending"]["bound"] == "upper"


@pytest.mark.parametrize("model", ["membrane", "shell"])
def test_a_fit_out_of_time_says_so_and_reports_no_numbers(membrane, monkeypatch, model):
    # as a shell, the fit out of time is one gone astray, whose E_B scan must not run past the budget either
    monkeypatch.setattr(shape_fit, "TIME_PER_IMAGE_S", 0.0)
    fit = fit_shape(membrane, SIGMA, GAMMA, model=model)
    assert not fit.success
    assert "did not converge: the time budget of 0 s was exceeded" in fit.message
    assert np.all(np.isnan(fit.values)) and np.all(np.isnan(fit.stderr))
    assert math.isnan(fit.young_modulus)


@pytest.fixture(scope="module")
def thick_shell(tmp_path_factory):
    """(image path, truth) of a rendered shell with gamma = Y_2D / 2 and E_B / (Y_2D R0^2) = 1e-3 at R0 = 150 px."""
    truth = {"sigma": 0.5, "gamma": 0.5, "bending": 1e-3}
    solution = solve_shape(ShapeParameters(model="shell", sigma=truth["sigma"], surface_tension=truth["gamma"],
                                           young_modulus=1.0, bending_modulus=truth["bending"]))
    geometry = ImageGeometry(rest_radius=REST_RADIUS_PX, width=480, height=380)
    path = tmp_path_factory.mktemp("thickness") / "shell.png"
    write_image(path, render_shape(solution, geometry, Appearance(blur=1.5, noise=0.02, seed=5)).image)
    # eq. eb: H = R0 (12 (1 - nu^2) E_B / (Y_2D R0^2))^(1/2), in px without a pixel size
    truth["thickness"] = REST_RADIUS_PX * math.sqrt(12 * (1 - 0.25) * truth["bending"])
    return path, truth


def test_with_a_thickness_the_start_is_the_height_based_young_modulus(thick_shell):
    path, truth = thick_shell
    task = FitTask(str(path), truth["sigma"], gamma=truth["gamma"], model="shell", thickness=truth["thickness"])
    contour = pipeline.extract(task)
    estimate = pipeline._estimate(task, contour)
    young, bending = pipeline._start(estimate, task, "shell", contour)
    # the solver table inverted at the fixed E_B is within -5%..+2% of the truth on exact geometry (section 10 of
    # docs/fit_statistics.md); 6% leaves 1% for the extracted height. Eq. EBkappa's Y_2D, the start before, ignores
    # gamma: it is 4x too large here, and the test checks that it still is (so that it tests something)
    assert young == pytest.approx(1.0, rel=0.06)
    assert estimate.young_modulus.value > 2.0
    assert bending == pytest.approx(pipeline.fixed_bending(task, contour))
    fit = run_task(task)
    assert fit.status == "ok", fit.message
    # the fit itself: Y_2D within 1%, as the rendered shell of tests/test_shape_fit.py with E_B free
    assert fit.record["young_modulus"]["value"] == pytest.approx(1.0, rel=0.01)


def test_a_fit_that_stops_unconverged_says_whether_the_data_determine_its_moduli_there(membrane, monkeypatch):
    # two evaluations stop the fit before its minimum, on a membrane whose Y_2D is determined to ~0.1%:
    # the stopping point's own covariance says so, rather than leaving the reader to guess
    monkeypatch.setattr(shape_fit, "EVALUATIONS_PER_PARAMETER", 0.5)
    fit = fit_shape(membrane, SIGMA, GAMMA, model="membrane", start=(0.5, 1e-3))
    assert not fit.success and "maximum number of function evaluations" in fit.message
    (note,) = fit.warnings
    assert note.startswith("where the fit stopped, the data determine every modulus"), note


def test_a_thick_shell_whose_rim_stage_one_misreads_starts_from_the_best_bending():
    # point 12 of the issue-11 grid: a shell at sigma/Y_2D = 0.15, E_B/(Y_2D R0^2) = 0.094 (eq. EBkappa1: a rim
    # radius ~0.8 R0) with a 3 px rim edge. Stage 1 reads its rim as 8.6e-5, and from there the fit walked to the
    # E_B floor with Y_2D 3.2x the truth; among the starts of BENDING_STARTS the outline at 1e-2 fits best, and the
    # fit finds the truth
    point = design(60)[12]
    prepared = extracted(point)
    outcome = fit_point(point, prepared["contour"], prepared["truth"], gamma_free=False)
    assert outcome["converged"] and not outcome["at_floor"], outcome["message"]
    # within 3 Cramer-Rao bounds (2.3% for Y_2D, 3.5% for E_B here; the error is 0.3 of them): a fit in the right
    # minimum, which the walk to the floor (errors of 95 and 28 bounds) was not
    for name in ("young_modulus", "reduced_bending"):
        assert abs(outcome["quantities"][name]["error_over_bound"]) < 3.0, (name, outcome["quantities"][name])


def test_the_minimum_check_confirms_a_minimum_and_replaces_a_point_that_is_not_one(membrane):
    from scipy.optimize import OptimizeResult

    layout = shape_fit._Layout(shell=False, free_bending=False, free_gamma=False, images=1)
    problem = shape_fit._JointProblem([membrane], [SIGMA], GAMMA, None, layout, "membrane", 0.5, None,
                                      shape_fit._material("hooke", 1.0, 0.5))
    fit = shape_fit._least_squares(problem, problem.origin(1.0, 0.0, 0.0))
    same, sentence = shape_fit._checked_minimum(problem, fit)
    assert same is fit and sentence.endswith(": the same minimum"), sentence
    # a point 20 standard errors of Y_2D away posing as converged: restarts 3 standard errors either side of it
    # reach the true minimum, lower by at least 200 residual variances (20^2 / 2), far beyond SAME_COST
    x = fit.x.copy()
    x[0] += 20 * math.sqrt(shape_fit._uncertainty(fit.jac, (fit.fun,), layout.size)[0][0, 0])
    residuals = problem.residuals(x)
    posing = OptimizeResult(x=x, fun=residuals, jac=problem.jacobian(x), cost=0.5 * float(residuals @ residuals),
                            status=3, origin=x, floor=None)
    better, sentence = shape_fit._checked_minimum(problem, posing)
    assert better is not posing and sentence.endswith("the fit goes on from the lower one"), sentence
    # back at the minimum: the restarts stop at ftol 1e-6 of a cost of ~N/2 ~ 10^3 residual variances, so within
    # ~1e-3 variances of it, which is sqrt(2e-3) ~ 0.05 standard errors
    assert better.x[0] == pytest.approx(fit.x[0], abs=0.05 * (x[0] - fit.x[0]) / 20)


def test_a_fit_ended_where_its_trial_steps_stall_is_the_fit_run_to_its_step_tolerance(monkeypatch):
    # the stall rule (shape_fit.STALL_STEP) ends a fit whose trials, all within 1e-6 of its best point, find
    # nothing lower: the trust region would only go on shrinking to xtol around that same point. So the
    # values must be those of the fit with the rule off (1e-9 relative: a trial 1e-6 away that is lower by
    # the solves' noise could still move the end), in fewer evaluations. Which noise seeds end on the rule
    # (rather than on ftol) turns on the solves' last digits, so seeds are fitted until two have ended on it,
    # of at most 30 (three of the first five did when this was written; seeds 3 and 6 of the first 12 after
    # the background's step at the line became area-weighted; seeds 6, 13, 15 and 16 of the first 30 once the
    # contact curve's kink was written as half the slopes' jump times |t|: about one seed in seven)
    solution = solve_shape(ShapeParameters(model="shell", sigma=SIGMA, surface_tension=GAMMA, young_modulus=1.0,
                                           bending_modulus=1e-3))
    ended_on_rule = 0
    for seed in range(1, 31):
        if ended_on_rule == 2:
            break
        image = render_shape(solution, ImageGeometry(rest_radius=REST_RADIUS_PX, width=560, height=360),
                             Appearance(noise=0.01, seed=seed)).image
        contour = extract_contour(image)
        monkeypatch.setattr(shape_fit, "STALL_EVALUATIONS", 3)
        stalled = fit_shape(contour, SIGMA, GAMMA, model="shell")
        monkeypatch.setattr(shape_fit, "STALL_EVALUATIONS", 10**9)
        full = fit_shape(contour, SIGMA, GAMMA, model="shell")
        assert stalled.success and full.success, (seed, stalled.message, full.message)
        np.testing.assert_allclose(stalled.values, full.values, rtol=1e-9)
        # the standard errors come from the finite-difference Jacobian at the end, which the warm-started solves'
        # last digits move by ~1e-5 relative between end points 1e-12 apart; they are themselves known to ~5%
        np.testing.assert_allclose(stalled.stderr, full.stderr, rtol=1e-4)
        if stalled.message.startswith("converged: no lower cost"):
            ended_on_rule += 1
            assert stalled.iterations < full.iterations
    assert ended_on_rule >= 2
