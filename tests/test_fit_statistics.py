"""Statistics of the shape fit on rendered images: coverage with gamma free, the joint fit, the precision floor.

Rendered shells (R0 = 150 px, blur 1.5 px, noise 2%) at sigma/Y = 0.5, gamma/Y = 0.1,
E_B/(Y R0^2) = 1e-3 (Y_2D = 1 sets the tension unit). Seeds are fixed, so each
test is deterministic; the bands are what a correct fitter passes with high
probability, and each says where it comes from.
"""

import math

import numpy as np
import pytest

from capsule_elastometry.contour import extract_contour
from capsule_elastometry.fitting.shape_fit import fit_joint, fit_shape
from capsule_elastometry.shape.parameters import ShapeParameters
from capsule_elastometry.imaging.rendering import Appearance, ImageGeometry, render_shape
from capsule_elastometry.shape.solver import solve_shape

GAMMA, BENDING = 0.1, 1e-3
GEOMETRY = ImageGeometry(rest_radius=150.0, width=560, height=340)


def _solution(sigma):
    return solve_shape(ShapeParameters(model="shell", sigma=sigma, surface_tension=GAMMA, young_modulus=1.0,
                                       bending_modulus=BENDING))


def _extract(sigma, seed):
    rendered = render_shape(_solution(sigma), GEOMETRY, Appearance(blur=1.5, noise=0.02, seed=seed))
    result = extract_contour(rendered.image)
    assert result.success, result.message
    return result


@pytest.fixture(scope="module")
def gamma_free_fits():
    return [fit_shape(_extract(0.5, seed), 0.5, None, model="shell") for seed in range(30, 40)]


def test_gamma_free_truth_within_two_standard_errors(gamma_free_fits):
    # For a Gaussian estimate |z| < 2 holds with probability 95.4%; asking for >= 9 of
    # 10 fails a correct fitter with probability ~8% per parameter, but the seeds are
    # fixed, and an error bar wrong by a factor 2 would fail (P(|z| < 2) drops to 68%).
    truths = {"young_modulus": 1.0, "surface_tension": GAMMA, "reduced_bending": BENDING}
    for fit in gamma_free_fits:
        assert fit.success, fit.message
        assert fit.fitted("surface_tension")
    for name, truth in truths.items():
        scores = np.array([(fit.value(name) - truth) / fit.error(name) for fit in gamma_free_fits])
        print(name, np.round(scores, 2))
        assert np.sum(np.abs(scores) < 2) >= 9, (name, scores)


def test_gamma_free_correlation_is_reported(gamma_free_fits):
    # docs/fit_statistics.md section 5: Y_2D and gamma correlate at -0.9 to -0.9997 for one image
    fit = gamma_free_fits[0]
    young, gamma = fit.names.index("young_modulus"), fit.names.index("surface_tension")
    assert -0.9999 < fit.correlation[young, gamma] < -0.9


def test_joint_two_sigma_fit_recovers_young_and_gamma():
    sigmas = (0.5, 0.25)
    contours = [_extract(sigma, seed) for sigma, seed in zip(sigmas, (41, 42))]
    joint = fit_joint(contours, sigmas, gamma=None, model="shell")
    assert joint.success, joint.message
    print(f"joint: Y {joint.young_modulus:.5f} +- {joint.error('young_modulus'):.1e}, gamma "
          f"{joint.surface_tension:.5f} +- {joint.error('surface_tension'):.1e}")
    assert joint.young_modulus == pytest.approx(1.0, rel=0.05)
    assert joint.surface_tension == pytest.approx(GAMMA, rel=0.05)
    assert abs(joint.young_modulus - 1.0) < 3 * joint.error("young_modulus")
    assert joint.names[3:] == ("axis_x[0]", "interface_y[0]", "rest_radius[0]",
                               "axis_x[1]", "interface_y[1]", "rest_radius[1]")
    # docs/fit_statistics.md section 2: two sigmas fitted jointly recover most of what freeing gamma
    # costs; the joint error of Y_2D must be clearly below a single image's
    single = fit_shape(contours[0], sigmas[0], None, model="shell")
    assert joint.error("young_modulus") < 0.7 * single.error("young_modulus")


def _normal_displacements(solution, moved, rest_px, spacing=1.0):
    """Normal displacement (px) of a solved outline when the shape changes, one sample per px of arc.

    Independent of the fitter: each outline is a cubic spline in its own
    normalised chord length (a tangential slip between the two parametrisations
    does not move a smooth curve normally to first order), and the difference is
    projected on the unperturbed normal.
    """
    from scipy.interpolate import CubicSpline

    def curve(sol):
        r, z = sol.contour.r, sol.contour.z
        keep = np.concatenate([[True], np.hypot(np.diff(r), np.diff(z)) > 0])
        r, z = r[keep], z[keep]
        arc = np.concatenate([[0], np.cumsum(np.hypot(np.diff(r), np.diff(z)))])
        return CubicSpline(arc / arc[-1], r), CubicSpline(arc / arc[-1], z), arc[-1]

    r0, z0, length = curve(solution)
    r1, z1, _ = curve(moved)
    samples = np.linspace(0, 1, int(length * rest_px / spacing))
    x0, y0 = r0(samples), z0(samples)
    tx, ty = r0(samples, 1), z0(samples, 1)
    norm = np.hypot(tx, ty)
    nx, ny = ty / norm, -tx / norm
    return ((r1(samples) - x0) * nx + (z1(samples) - y0) * ny) * rest_px, (x0, y0, nx, ny)


def test_standard_errors_near_the_precision_floor():
    # docs/fit_statistics.md section 7: the Cramer-Rao floor for one independent edge sample per px
    # of outline with normal noise sd_n, nuisance scale and shifts fitted. Here it is
    # computed from finite differences of solved outlines (no fitter code), for both
    # halves, with sd_n the fit's residual RMS. The fitter's errors must lie within ~2x
    # of it: they are larger by ~sqrt(tau / 2) ~ 1.6 because the extracted points are
    # 0.5 px apart with correlation time tau ~ 5 (0.4 independent samples per px).
    contour = _extract(0.5, 43)
    fit = fit_shape(contour, 0.5, GAMMA, model="shell")
    assert fit.success, fit.message
    base = _solution(0.5)
    step = 1e-5
    # gamma is given in the unit of sigma: d/dlog(sigma/Y) scales sigma/Y and gamma/Y together
    columns = []
    for load, bending in ((math.exp(step), BENDING), (1.0, BENDING * math.exp(step))):
        moved = solve_shape(ShapeParameters(model="shell", sigma=0.5 * load, surface_tension=GAMMA * load,
                                            young_modulus=1.0, bending_modulus=bending), start=base)
        shift, (r, z, nr, nz) = _normal_displacements(base, moved, 150.0)
        columns.append(shift / step)
    # nuisance, px per px: axis shift (normal component nr), interface shift (nz), scale ((r, z) . n)
    half = np.column_stack(columns + [nr, nz, r * nr + z * nz])
    # the two halves: mirror r (the r-shift flips sign there, the rest do not)
    other = half.copy()
    other[:, 2] *= -1
    design = np.vstack([half, other])
    sd_n = fit.residual_rms_px
    floor = np.sqrt(np.diag(np.linalg.inv(design.T @ design))) * sd_n
    # relative floors of Y (d log Y = -d log(sigma/Y)) and E_B/(Y R0^2)
    ratio_young = (fit.error("young_modulus") / fit.young_modulus) / floor[0]
    ratio_bending = (fit.error("reduced_bending") / fit.value("reduced_bending")) / floor[1]
    print(f"stderr / floor: Y {ratio_young:.2f}, E_B {ratio_bending:.2f}")
    assert 1.0 < ratio_young < 2.5 and 1.0 < ratio_bending < 2.5
