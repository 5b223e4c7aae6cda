"""Sigma from the meniscus (issue 13, part 3): the traced line fitted with the exact meniscus, L_c free.

sigma = (rho_A - rho_B) g L_c^2. Checked three ways: on images of the independent
microscope model against the sigma the solver drew them with; on small-slope data made
by scipy's K0 (the closed form z = z_inf - A K0(r/L_c), no code under test), where the
exact meniscus must find the same L_c; and statistically, the reported standard error
against the scatter over noise seeds.
"""

import math

import numpy as np
import pytest
from scipy.special import k0

from capsule_elastometry.contour import extract_contour
from capsule_elastometry.contour.meniscus import MeniscusTrace
from capsule_elastometry.fitting.meniscus_tension import fit_meniscus_tension
from meniscus_cases import CASES, SHELL, meniscus_image


@pytest.mark.parametrize("name", list(CASES))
def test_sigma_from_the_meniscus_of_an_image(name):
    # Units: R0 = 1 (so the pixel size is 1 / R0_px) and g = 1. The fit's own standard error sets the
    # tolerance (|error| < 4 SE); the error must also be below 8 %, twice the largest SE expected here
    # (1.5 % at Bond 1 from ~160 points, 3 % at Bond 0.3), so a blown-up SE cannot pass the first test alone.
    densities, radius_px, _ = CASES[name]
    _, image, _ = meniscus_image(name)
    result = extract_contour(image)
    fit = fit_meniscus_tension(result.meniscus, 1.0 / radius_px, SHELL["gravity"], densities["density_lower"],
                               densities["density_upper"])
    assert fit.success, fit.message
    error = fit.surface_tension - SHELL["sigma"]
    assert abs(error) < 4 * fit.surface_tension_error
    assert abs(error) < 0.08 * SHELL["sigma"]
    assert fit.surface_tension_error < 0.04 * SHELL["sigma"]
    # the traced points scatter about the fitted meniscus as the line's position noise (~0.09 px)
    assert fit.residual_rms < 0.15


def closed_form_trace(length, amplitude, level, noise, seed, contact=50.0, outer=450.0, spacing=4.0):
    """A traced line (px) of the small-slope meniscus z = level - amplitude K0(r / length) on both sides."""
    r_side = np.arange(contact + 15.0, outer, spacing)
    rng = np.random.default_rng(seed)
    r = np.concatenate([r_side, r_side])
    z = level - amplitude * k0(r / length) + noise * rng.standard_normal(r.size)
    side = np.repeat([-1, 1], r_side.size)
    return MeniscusTrace(r, z, side, np.array([contact, contact]), np.array([-amplitude * k0(contact / length)] * 2))


@pytest.mark.parametrize("length", [40.0, 120.0])
def test_exact_meniscus_finds_the_closed_forms_length_at_small_slopes(length):
    # Slopes of at most amplitude K1 / L_c ~ 3e-3 here: the exact meniscus and the small-slope form differ by
    # ~slope^2 ~ 1e-5 of the depth (docs/gravity.md section 10), far below the 1e-4 asked of L_c. Noise-free data.
    amplitude = 0.3
    trace = closed_form_trace(length, amplitude, level=0.2, noise=0.0, seed=0)
    pixel, gravity, rho_a, rho_b = 1e-5, 9.81, 1000.0, 800.0
    fit = fit_meniscus_tension(trace, pixel, gravity, rho_a, rho_b)
    assert fit.success, fit.message
    assert fit.capillary_length == pytest.approx(length * pixel, rel=1e-4)
    assert fit.surface_tension == pytest.approx((rho_a - rho_b) * gravity * (length * pixel) ** 2, rel=2e-4)
    assert fit.far_field_level == pytest.approx(0.2 * pixel, rel=1e-3)


def test_standard_error_matches_the_scatter_over_noise_seeds():
    # 40 noisy closed-form traces (noise 0.1 px, the traced line's): the errors divided by the reported SE must
    # have mean ~0 and sd ~1. With 40 seeds the mean's sd is 0.16 (0.5 is 3 of them) and the sd's is 0.11
    # (0.7 to 1.35 holds it within 3 of them, with room for the non-Gaussian tail of a nonlinear fit).
    length, pixel = 80.0, 1.0
    scores = []
    for seed in range(40):
        fit = fit_meniscus_tension(closed_form_trace(length, 8.0, 0.0, 0.1, seed), pixel, 1.0, 1.0, 0.0)
        assert fit.success, fit.message
        scores.append((fit.surface_tension - length**2) / fit.surface_tension_error)
    assert abs(np.mean(scores)) < 0.5
    assert 0.7 < np.std(scores) < 1.35


@pytest.mark.parametrize("arguments, words", [
    ((0.0, 9.81, 1000.0, 800.0), "`pixel_size` must be a positive"),
    ((1e-6, -1.0, 1000.0, 800.0), "`gravity` must be a positive"),
    ((1e-6, 9.81, 800.0, 1000.0), "must exceed `density_upper`"),
    ((1e-6, 9.81, math.nan, 800.0), "`density_lower` must be"),
])
def test_bad_inputs_are_rejected(arguments, words):
    with pytest.raises(ValueError, match=words):
        fit_meniscus_tension(closed_form_trace(80.0, 5.0, 0.0, 0.0, 0), *arguments)
