"""The fit ends everywhere in parameter space, with a named reason where it cannot (issue 11, part 2).

A membrane fitted as a shell has no rim to resolve: the cost keeps falling as E_B
goes to 0, and without a floor the fit walked E_B / (Y_2D R0^2) down to ~1e-6,
where one solve takes 5-40 s, for minutes. A fit may also run out of wall time;
it then says so and reports no numbers.
"""

import math
import time

import numpy as np
import pytest

from capsule_elastometry.contour import extract_contour
from capsule_elastometry.fitting import shape_fit
from capsule_elastometry.fitting.report import FitContext, fit_record
from capsule_elastometry.fitting.shape_fit import fit_shape
from capsule_elastometry.imaging.rendering import Appearance, ImageGeometry, render_shape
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


def test_a_fit_out_of_time_says_so_and_reports_no_numbers(membrane, monkeypatch):
    monkeypatch.setattr(shape_fit, "TIME_PER_IMAGE_S", 0.0)
    fit = fit_shape(membrane, SIGMA, GAMMA, model="membrane")
    assert not fit.success
    assert "did not converge: the time budget of 0 s was exceeded" in fit.message
    assert np.all(np.isnan(fit.values)) and np.all(np.isnan(fit.stderr))
    assert math.isnan(fit.young_modulus)
