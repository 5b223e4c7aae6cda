"""One image through the fit pipeline: model choice, fixed thickness, units and propagated errors, failures."""

import json
import math
import pickle
from pathlib import Path

import numpy as np
import pytest

from capsule_elastometry.fitting import shape_fit
from capsule_elastometry.fitting.pipeline import FitTask, run_task
from capsule_elastometry.imaging.rendering import Appearance, ImageGeometry, render_shape, write_image
from capsule_elastometry.shape import ShapeParameters, solve_shape

SAMPLES = Path(__file__).resolve().parent.parent / "sample_contours"


def _truth(name):
    return json.loads((SAMPLES / f"{name}.json").read_text())["physical"]


def _task(name, **options):
    truth = _truth(name)
    arguments = {"sigma": truth["sigma_N_per_m"], "gamma": truth["gamma_N_per_m"]} | options
    return FitTask(str(SAMPLES / f"{name}.png"), **arguments)


@pytest.fixture(scope="module")
def shell_metric():
    return run_task(_task("shell_clean", pixel_size=_truth("shell_clean")["pixel_size_m"]))


def test_auto_model_is_a_shell_with_a_resolved_rim(shell_metric):
    truth = _truth("shell_clean")
    record = shell_metric.record
    assert shell_metric.status == "ok" and record["model"] == "shell"
    # gamma given: the issue asks for Y_2D within 1% and E_B within 10%
    assert record["young_modulus"]["value"] == pytest.approx(truth["young_2d_N_per_m"], rel=0.01)
    assert record["bending_modulus"]["value"] == pytest.approx(truth["bending_modulus_N_m"], rel=0.10)
    assert record["bending_modulus"]["unit"] == "N m" and record["units"] == "m"
    assert record["rest_radius"]["value"] == pytest.approx(truth["rest_radius_m"], rel=0.005)


def test_propagated_bending_error_matches_the_linear_formula(shell_metric):
    # E_B = b Y R0^2 with R0 = R0px * pixel: d ln E_B = d ln b + d ln Y + 2 d ln R0px,
    # written out here from the covariance; the record's value comes by numerical
    # differences through the same covariance, so they agree to rounding (1e-4)
    record = shell_metric.record
    names = record["fit"]["parameters"]
    values, covariance = shell_metric.arrays["values"], shell_metric.arrays["covariance"]
    y, b, r = (names.index(n) for n in ("young_modulus", "reduced_bending", "rest_radius"))
    gradient = np.zeros(len(names))
    gradient[[y, b, r]] = 1 / values[y], 1 / values[b], 2 / values[r]
    relative = math.sqrt(gradient @ covariance @ gradient)
    bending = record["bending_modulus"]
    pixel = _truth("shell_clean")["pixel_size_m"]
    assert bending["value"] == pytest.approx(values[b] * values[y] * (values[r] * pixel) ** 2, rel=1e-12)
    assert bending["stderr"] / bending["value"] == pytest.approx(relative, rel=1e-4)


def test_derived_values_follow_eq_eb(shell_metric):
    record = shell_metric.record
    young, bending = record["young_modulus"]["value"], record["bending_modulus"]["value"]
    radius = record["rest_radius"]["value"]
    derived = record["derived"]
    thickness = math.sqrt(12 * (1 - 0.5**2) * bending / young)
    assert derived["thickness"]["value"] == pytest.approx(thickness, rel=1e-9)
    assert derived["young_modulus_3d"]["value"] == pytest.approx(young / thickness, rel=1e-9)
    assert derived["foppl_von_karman_number"]["value"] == pytest.approx(young * radius**2 / bending, rel=1e-6)


def test_auto_model_falls_back_to_a_membrane_without_a_resolved_rim():
    truth = _truth("membrane_clean")
    result = run_task(_task("membrane_clean"))
    record = result.record
    assert result.status == "ok" and record["model"] == "membrane"
    assert any("not resolved" in warning and "membrane" in warning for warning in record["warnings"])
    assert record["reduced_bending"]["bound"] == "upper" and record["reduced_bending"]["fitted"] is False
    assert record["bending_modulus"]["value"] is None  # no --pixel-size: no E_B in N m
    assert record["young_modulus"]["value"] == pytest.approx(truth["young_2d_N_per_m"], rel=0.01)


def test_known_thickness_fixes_the_bending_modulus():
    truth = _truth("shell_clean")
    pixel = truth["pixel_size_m"]
    thickness = math.sqrt(12 * (1 - 0.5**2) * truth["bending_modulus_N_m"] / truth["young_2d_N_per_m"])
    result = run_task(_task("shell_clean", pixel_size=pixel, thickness=thickness))
    record = result.record
    assert result.status == "ok"
    assert record["bending_modulus"]["fitted"] is False
    assert "reduced_bending" not in record["fit"]["parameters"]
    assert record["young_modulus"]["value"] == pytest.approx(truth["young_2d_N_per_m"], rel=0.01)
    # E_B follows from the fitted Y_2D and the given H by eq. eb: its error is Y_2D's
    # (~1e-4 here) plus twice the relative difference between the extracted R0 (which
    # fixes E_B/(Y R0^2)) and the fitted one (< 0.1%); 2% is the margin for that
    assert record["bending_modulus"]["value"] == pytest.approx(truth["bending_modulus_N_m"], rel=0.02)
    assert record["derived"]["thickness"]["value"] == pytest.approx(thickness, rel=0.005)


def test_thickness_with_an_unresolved_rim_fails_as_bad_input():
    result = run_task(_task("membrane_clean", thickness=2.0))
    assert result.status == "failed" and result.failure == "input" and "rim" in result.message


def test_a_fit_that_does_not_converge_reports_no_numbers(monkeypatch):
    monkeypatch.setattr(shape_fit, "EVALUATIONS_PER_PARAMETER", 0.2)
    result = run_task(_task("shell_clean", gamma=None))
    record = result.record
    assert result.status == "not_converged" and record["converged"] is False
    assert "did not converge" in record["message"]
    for key in ("young_modulus", "reduced_bending", "bending_modulus", "surface_tension"):
        assert record[key]["value"] is None and record[key]["stderr"] is None
    assert record["rest_radius"] is None and record["residual_rms_px"] is None


@pytest.mark.parametrize("options, text", [
    ({"sigma": math.nan}, "sigma"),
    ({"sigma": 0.0}, "sigma"),
    ({"gamma": -1.0}, "gamma"),
    ({"model": "membrane", "thickness": 1e-6}, "membrane"),
    ({"pixel_size": -1.0}, "pixel size"),
])
def test_bad_options_fail_the_task(options, text):
    result = run_task(_task("shell_clean", **options))
    assert result.status == "failed" and result.failure == "input" and text in result.message


def test_missing_file_fails_the_task(tmp_path):
    result = run_task(FitTask(str(tmp_path / "missing.png"), 0.05))
    assert result.status == "failed" and "no such file" in result.message


def test_results_survive_pickling_for_process_pools(shell_metric):
    again = pickle.loads(pickle.dumps(shell_metric))
    assert again.record == shell_metric.record and again.key == shell_metric.key
    assert np.array_equal(again.arrays["residuals"], shell_metric.arrays["residuals"])


@pytest.mark.parametrize("name", ["shell_clean_profile", "shell_clean_outline"])
def test_contour_files_are_fitted_like_images(name):
    # the shipped exact outline and half profile (r, z) of shell_clean: no extraction
    # noise, so the moduli come out to the solver's precision (1e-3 is generous)
    truth = _truth("shell_clean")
    result = run_task(FitTask(str(SAMPLES / f"{name}.csv"), truth["sigma_N_per_m"], gamma=truth["gamma_N_per_m"],
                              pixel_size=truth["pixel_size_m"]))
    assert result.status == "ok", result.message
    assert result.record["young_modulus"]["value"] == pytest.approx(truth["young_2d_N_per_m"], rel=1e-3)
    assert result.record["bending_modulus"]["value"] == pytest.approx(truth["bending_modulus_N_m"], rel=1e-3)


def test_an_internal_error_fails_the_image_not_the_batch(monkeypatch):
    def broken(*args, **kwargs):
        raise RuntimeError("boom")

    monkeypatch.setattr(shape_fit, "fit_joint", broken)
    result = run_task(_task("shell_clean"))
    assert result.status == "failed" and result.failure == "internal"
    assert "internal error" in result.message and "boom" in result.message


def test_the_wrong_model_is_flagged_twice(tmp_path):
    # a stiff shell (E_B/(Y_2D R0^2) = 0.01) fitted as a membrane: Y_2D comes out ~19% low (0.81 against 1), the
    # residuals are systematic, and stage 1 (solver table from the height and the resolved rim, within ~2% of the
    # truth) disagrees with the fit by more than STAGE_ONE_DISAGREEMENT (10%). shell_clean (E_B 1e-3) is ~10% low,
    # on that threshold, and flagged or not by the extractor's last hundredths of a px
    solution = solve_shape(ShapeParameters("shell", 0.5, surface_tension=0.1, young_modulus=1.0, bending_modulus=1e-2))
    path = tmp_path / "stiff_shell.png"
    write_image(str(path), render_shape(solution, ImageGeometry(rest_radius=150.0, width=640, height=400),
                                        Appearance(seed=1)).image)
    result = run_task(FitTask(str(path), 0.5, gamma=0.1, model="membrane"))
    warnings = " ".join(result.record["warnings"])
    assert result.status == "ok"
    assert "systematic" in warnings and "stage-1 estimate" in warnings


def test_fit_and_solve_records_share_their_names(shell_metric):
    # one vocabulary: a quantity that both records hold has one name in both
    from capsule_elastometry.shape_output.records import solution_record

    fit = shell_metric.record
    solve = solution_record(solve_shape(ShapeParameters("shell", 0.5, surface_tension=0.1, young_modulus=1.0,
                                                        bending_modulus=1e-3)))
    assert set(fit["dimensionless"]) == set(solve["dimensionless"]) - {"tension_scale"}
    assert solve["dimensionless"]["tension_scale"] == "young_modulus"
    for name in ("sigma", "young_modulus", "bending_modulus", "surface_tension"):
        assert name in solve["parameters"] and name in fit, name
    for name in ("height", "contact_radius", "edge_curvature"):
        assert name in solve and name in fit, name
    assert fit["bending_modulus"]["unit"] == "N m" and fit["reduced_bending"]["unit"] == "E_B/(Y_2D R0^2)"
    assert fit["dimensionless"]["reduced_bending"] == fit["reduced_bending"]["value"]
