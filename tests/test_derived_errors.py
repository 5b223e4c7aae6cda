"""Standard errors of the derived values (E_B in N m, thickness H, Y_3D, Foppl-von Karman number).

`fitting.report` propagates them linearly (central differences) through the
fit's full covariance. They are checked here against a Monte Carlo of that
covariance: samples of (Y_2D, E_B/(Y_2D R0^2), R0) drawn from it, the derived
values computed from their definitions (written here again, not taken from the
report), and the spread of the samples compared with the reported stderr.

The covariance is replaced by a designed one with relative errors of 1-3% and
strong correlations, so that a propagation that ignored the correlations would
be off by more than 25% (checked too), while the linearisation error stays
below 0.5% (the largest is that of 1 / b with b 3% uncertain: about
3 * 0.03^2 = 0.3%). With 200,000 samples the sample sd has a relative standard
error of 1 / sqrt(2 * 200,000) = 0.16%, so the 1% tolerance holds both.
"""

import dataclasses
import math

import numpy as np
import pytest

from capsule_elastometry.contour import extract_contour
from capsule_elastometry.fitting.report import FitContext, fit_record
from capsule_elastometry.fitting.shape_fit import fit_shape
from capsule_elastometry.imaging.rendering import Appearance, ImageGeometry, render_shape
from capsule_elastometry.shape.parameters import ShapeParameters
from capsule_elastometry.shape.solver import solve_shape

PIXEL_SIZE = 1.0e-7
POISSON = 0.4
SAMPLES = 200_000
#: relative standard errors of Y_2D, E_B/(Y_2D R0^2), R0 and their correlations
RELATIVE = np.array([0.02, 0.03, 0.01])
CORRELATION = np.array([[1.0, -0.8, -0.5],
                        [-0.8, 1.0, 0.6],
                        [-0.5, 0.6, 1.0]])


@pytest.fixture(scope="module")
def designed_fit():
    solution = solve_shape(ShapeParameters(model="shell", sigma=0.5, surface_tension=0.1, young_modulus=1.0,
                                           bending_modulus=1e-3, poisson=POISSON))
    image = render_shape(solution, ImageGeometry(rest_radius=120.0, width=460, height=300),
                         Appearance(noise=0.01, seed=11)).image
    fit = fit_shape(extract_contour(image), 0.5, 0.1, model="shell", poisson=POISSON)
    assert fit.success, fit.message
    chosen = [fit.names.index(name) for name in ("young_modulus", "reduced_bending", "rest_radius")]
    sd = RELATIVE * fit.values[chosen]
    covariance = np.diag(np.diag(fit.covariance)).astype(float)
    covariance[np.ix_(chosen, chosen)] = CORRELATION * np.outer(sd, sd)
    return dataclasses.replace(fit, covariance=covariance, stderr=np.sqrt(np.diag(covariance))), chosen


def _derived_samples(fit, chosen):
    rng = np.random.default_rng(2026)
    draws = rng.multivariate_normal(fit.values[chosen], fit.covariance[np.ix_(chosen, chosen)], SAMPLES)
    young, reduced, radius_px = draws.T
    radius = radius_px * PIXEL_SIZE
    thickness = radius * np.sqrt(12.0 * (1.0 - POISSON**2) * reduced)
    return {"bending_modulus": reduced * young * radius**2, "thickness": thickness,
            "young_modulus_3d": young / thickness, "foppl_von_karman_number": 1.0 / reduced}


def test_propagated_errors_match_a_monte_carlo_of_the_covariance(designed_fit):
    fit, chosen = designed_fit
    record = fit_record(fit, FitContext(pixel_size=PIXEL_SIZE, poisson=POISSON))
    reported = {"bending_modulus": record["bending_modulus"], **record["derived"]}
    for name, samples in _derived_samples(fit, chosen).items():
        print(f"{name}: reported stderr {reported[name]['stderr']:.4g}, Monte Carlo sd {np.std(samples):.4g}")
        assert reported[name]["stderr"] == pytest.approx(np.std(samples), rel=0.01)
        assert reported[name]["value"] == pytest.approx(np.median(samples), rel=0.01)


def test_the_correlations_matter_here(designed_fit):
    # the check above can fail: without the correlations the same propagation is far off
    fit, chosen = designed_fit
    uncorrelated = dataclasses.replace(fit, covariance=np.diag(np.diag(fit.covariance)))
    record = fit_record(uncorrelated, FitContext(pixel_size=PIXEL_SIZE, poisson=POISSON))
    samples = _derived_samples(fit, chosen)
    ratios = [record["derived"][name]["stderr"] / np.std(samples[name]) for name in ("thickness", "young_modulus_3d")]
    ratios.append(record["bending_modulus"]["stderr"] / np.std(samples["bending_modulus"]))
    print("uncorrelated / Monte Carlo:", [f"{r:.2f}" for r in ratios])
    assert max(abs(math.log(r)) for r in ratios) > math.log(1.25)
