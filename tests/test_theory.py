"""Tests of the closed-form theory (symmetric case), against limits and independent checks."""

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from capsule_elastometry.shape import theory

TOUCHING = np.cbrt(4.0)
MONOTONE_POISSON = 4.0 / np.pi - 1.0
# Closed forms of a few operations: a handful of ulp (2.2e-16 each) is the honest error.
CLOSED_FORM_RTOL = 1e-14


def test_sphere_limits():
    # h = 1 is the undeformed sphere: every closed form must give its exact value.
    assert theory.cap_radius(1.0) == pytest.approx(1.0, rel=CLOSED_FORM_RTOL)
    assert theory.cap_contact_angle(1.0) == pytest.approx(np.pi / 2, rel=CLOSED_FORM_RTOL)
    assert theory.cap_base_radius(1.0) == pytest.approx(1.0, rel=CLOSED_FORM_RTOL)
    assert theory.cap_height_from_angle(np.pi / 2) == pytest.approx(1.0, rel=CLOSED_FORM_RTOL)
    assert theory.liquid_lens_height(0.0) == pytest.approx(1.0, rel=CLOSED_FORM_RTOL)
    assert theory.liquid_lens_contact_angle(0.0) == pytest.approx(np.pi / 2, rel=CLOSED_FORM_RTOL)
    assert theory.liquid_lens_pressure(0.0) == pytest.approx(2.0, rel=CLOSED_FORM_RTOL)
    assert theory.cap_theory_stretches(1.0) == pytest.approx((1.0, 1.0), rel=CLOSED_FORM_RTOL)
    # Unstrained sphere: tau = gamma in both directions, p0 = 2 gamma, no load.
    assert theory.cap_theory_tensions(1.0, 0.3) == pytest.approx((0.3, 0.3), rel=CLOSED_FORM_RTOL)
    assert theory.cap_theory_pressure(1.0, 0.3) == pytest.approx(0.6, rel=CLOSED_FORM_RTOL)
    assert theory.cap_theory_load(1.0, 0.3) == pytest.approx(0.0, abs=CLOSED_FORM_RTOL)


def test_vanishing_load_gives_sphere():
    # sigma -> 0 at gamma = 1: 1 - h = sigma / (4 gamma) to first order, so 2.5e-13 here;
    # 1e-12 leaves room for brentq's xtol of 1e-15 and that first-order offset.
    assert theory.cap_theory_height(1e-12, 1.0) == pytest.approx(1.0, abs=1e-12)


def test_touching_spheres_limit():
    # sigma = -2 gamma: two spheres of volume 2 pi / 3 (radius 2**(-1/3)) meeting at a point.
    assert theory.liquid_lens_height(-2.0) == pytest.approx(TOUCHING, rel=CLOSED_FORM_RTOL)
    assert theory.liquid_lens_contact_radius(-2.0) == pytest.approx(0.0, abs=1e-7)
    assert theory.cap_radius(TOUCHING) == pytest.approx(2 ** (-1 / 3), rel=CLOSED_FORM_RTOL)
    assert theory.cap_contact_angle(TOUCHING) == pytest.approx(np.pi, rel=CLOSED_FORM_RTOL)


def test_two_caps_hold_the_sphere_volume():
    h = np.linspace(0.05, TOUCHING, 200)
    radius = theory.cap_radius(h)
    # Independent cap-volume formula; 3R - h has no cancellation here (3R - h >= 2 / h^2),
    # so the error is a few ulp.
    volume = 2 * np.pi * h**2 * (3 * radius - h) / 3
    np.testing.assert_allclose(volume, 4 * np.pi / 3, rtol=CLOSED_FORM_RTOL)


def test_cap_angle_and_base_radius_match_sphere_geometry():
    h = np.linspace(0.05, 1.5, 200)
    radius = theory.cap_radius(h)
    theta = theory.cap_contact_angle(h)
    # cos(theta) = 1 - h / R is computed here from R, not from the h^3 form; the
    # arccos-free implementation agrees to rounding (absolute, as cos theta crosses 0).
    np.testing.assert_allclose(np.cos(theta), 1 - h / radius, atol=1e-14)
    np.testing.assert_allclose(theory.cap_base_radius(h), radius * np.sin(theta), rtol=1e-13)
    np.testing.assert_allclose(theory.cap_base_radius(h) ** 2, 2 * radius * h - h**2, rtol=1e-13)
    np.testing.assert_allclose(theory.cap_height_from_angle(theta), h, rtol=CLOSED_FORM_RTOL)


def test_small_cap_angle_keeps_precision():
    # At h = 1e-6, 1 - cos(theta) = 1.5e-18 is below double precision: an arccos of
    # cos(theta) would give 0. theta ~ sqrt(3 h^3) to leading order, corrections O(h^3).
    h = 1e-6
    assert theory.cap_contact_angle(h) == pytest.approx(np.sqrt(3 * h**3), rel=1e-9)
    assert theory.cap_height_from_angle(np.sqrt(3 * h**3)) == pytest.approx(h, rel=1e-9)


def test_liquid_lens_obeys_neumann():
    s = np.linspace(-1.99, 1.99, 101)
    theta = theory.cap_contact_angle(theory.liquid_lens_height(s))
    # Absolute: cos(theta) is O(1) and computed through cbrt and arcsin, a few ulp each.
    np.testing.assert_allclose(2 * np.cos(theta), s, atol=1e-13)
    np.testing.assert_allclose(theory.liquid_lens_contact_angle(s), theta, atol=1e-7)


def _lens_energy(h, sigma_over_gamma):
    # E / gamma = A - (sigma / gamma) A_B for two caps of height h holding 4 pi / 3.
    # The paper writes A = 2 pi (R^2 + h^2); a cap's area is pi (R_B^2 + h^2) = 2 pi R h,
    # so the R there is the base radius R_B (with R the paper's minimum is not eqn:h_app).
    radius = (2 / h**2 + h) / 3
    base_squared = 2 * radius * h - h**2
    return 2 * np.pi * (base_squared + h**2) - sigma_over_gamma * np.pi * base_squared


@pytest.mark.parametrize("sigma_over_gamma", [-1.5, -0.5, 0.3, 1.0, 1.5, 1.9])
def test_liquid_lens_minimises_energy(sigma_over_gamma):
    found = minimize_scalar(
        _lens_energy, bounds=(1e-3, TOUCHING - 1e-9), args=(sigma_over_gamma,),
        method="bounded", options={"xatol": 1e-12},
    )
    assert found.success
    # At a smooth minimum E changes by O(dh^2): with E ~ 10 and rounding 1e-15 the
    # minimiser is fixed only to ~sqrt(1e-16) ~ 1e-8 in h; 1e-6 is a safe margin.
    assert found.x == pytest.approx(theory.liquid_lens_height(sigma_over_gamma), abs=1e-6)


def test_liquid_lens_pressure_is_laplace():
    s = np.linspace(-1.9, 1.9, 41)
    radius = theory.cap_radius(theory.liquid_lens_height(s))
    np.testing.assert_allclose(theory.liquid_lens_pressure(s), 2 / radius, rtol=CLOSED_FORM_RTOL)


@pytest.mark.parametrize("sigma_over_gamma", [2.0, 2.5, -2.1, np.nan, np.inf])
def test_liquid_lens_rejects_loads_without_a_lens(sigma_over_gamma):
    with pytest.raises(ValueError, match="sigma_over_gamma"):
        theory.liquid_lens_height(sigma_over_gamma)


def test_cap_theory_tensions_and_pressure_by_hand():
    # An independent route at h = 0.8: theta by arccos, R_B = R sin(theta), the Hookean
    # law of eqn:constitutive-laws written out. Same arithmetic to rounding: 1e-13.
    h, gamma, poisson = 0.8, 0.2, 0.4
    radius = (2 / h**2 + h) / 3
    theta = np.arccos(1 - h / radius)
    stretch_s, stretch_phi = 2 * theta * radius / np.pi, radius * np.sin(theta)
    compliance = 1 - poisson**2
    tau_s = ((stretch_s - 1) + poisson * (stretch_phi - 1)) / (compliance * stretch_phi) + gamma
    tau_phi = ((stretch_phi - 1) + poisson * (stretch_s - 1)) / (compliance * stretch_s) + gamma
    assert theory.cap_theory_stretches(h) == pytest.approx((stretch_s, stretch_phi), rel=1e-13)
    tensions = theory.cap_theory_tensions(h, gamma, poisson)
    assert tensions == pytest.approx((tau_s, tau_phi), rel=1e-13)
    # Laplace: p0 = kappa_s tau_s + kappa_phi tau_phi with both curvatures 1 / R.
    assert theory.cap_theory_pressure(h, gamma, poisson) == pytest.approx(
        (tau_s + tau_phi) / radius, rel=1e-13)
    assert theory.cap_theory_load(h, gamma, poisson) == pytest.approx(
        2 * tau_s * np.cos(theta), rel=1e-13)
    # The paper's remark below eqn:spherical-strain_app: lambda_s < lambda_phi, tau_s < tau_phi.
    assert stretch_s < stretch_phi and tau_s < tau_phi


@pytest.mark.parametrize("poisson", [MONOTONE_POISSON, 0.3, 0.5, 0.9])
def test_cap_theory_elastic_tension_is_non_negative_and_decreasing(poisson):
    # This is the monotonicity argument of cap_theory_height's docstring: with
    # t(h) = tau_s - gamma >= 0 and decreasing, sigma(h) = 2 cos(theta) (gamma + t) is
    # strictly decreasing for every gamma >= 0. The grid reaches h = 1e-9, and 1 - h = 1e-6,
    # where t >= (pi/4) 1e-12 still dwarfs the 1e-16 rounding of lambda - 1 (closer to
    # h = 1 at nu = 4/pi - 1, where t = O((1 - h)^2), rounding decides the sign).
    h = np.unique(np.concatenate([np.logspace(-9, -1, 400), np.linspace(0.1, 0.999, 4000),
                                  1 - np.logspace(-3, -6, 400)]))
    elastic = theory.cap_theory_tensions(h, 0.0, poisson)[0]
    assert np.all(elastic > 0)
    assert np.all(np.diff(elastic) < 0)
    for gamma in (0.0, 0.1, 10.0):
        assert np.all(np.diff(theory.cap_theory_load(h, gamma, poisson)) < 0)


def test_cap_theory_height_solves_the_load():
    sigma = np.array([[1e-3], [0.1], [1.0], [2.5]])
    gamma = np.array([0.0, 0.1, 3.0])
    h = theory.cap_theory_height(sigma, gamma)
    assert h.shape == (4, 3)
    # brentq stops at xtol 1e-15 in h; |dsigma/dh| is O(1-10) here, so 1e-12 in sigma.
    np.testing.assert_allclose(
        theory.cap_theory_load(h, gamma), np.broadcast_to(sigma, h.shape), rtol=1e-12, atol=1e-13)


@pytest.mark.parametrize("sigma_over_gamma", [0.1, 0.5, 1.0, 1.5])
def test_cap_theory_reaches_liquid_lens_at_large_gamma(sigma_over_gamma):
    lens = theory.liquid_lens_height(sigma_over_gamma)

    def offset(gamma):
        return theory.cap_theory_height(sigma_over_gamma * gamma, gamma) - lens

    # tau_s = gamma + O(Y_2D): the elastic part shifts h by O(Y / gamma) = O(1e-6) at
    # gamma = 1e6 Y, upwards since it adds tension. 1e-5 allows an O(10) coefficient.
    assert 0 < offset(1e6) < 1e-5
    # First-order perturbation: gamma * offset tends to a constant; the second order is
    # O(1 / gamma) = 1e-5 relative, and brentq's 1e-15 on an offset of 1e-6 is 1e-9.
    assert 1e6 * offset(1e6) == pytest.approx(1e5 * offset(1e5), rel=1e-3)


def test_cap_theory_small_load_scaling_in_elastic_regime():
    # The paper states tau_s ~ Y (1 - h)^2 and so 1 - h ~ sigma^(1/3) for gamma = 0. Series
    # expansion of cap theory instead gives, with eps = 1 - h,
    #   tau_s / Y = (nu + 1 - 4/pi) / (1 - nu^2) eps + eps^2 / (1 + nu) + O(eps^3),
    # and sigma = 4 eps tau_s + O(eps^3): eps ~ sigma^(1/2) for nu = 1/2, and the paper's
    # sigma^(1/3) only at nu = 4/pi - 1, where eps = (sigma / pi)^(1/3).
    # Over sigma in [1e-6, 1e-4], eps is 1e-3 to 1e-2, so the next order shifts the local
    # slope by O(eps) < 0.02 and the prefactor by O(eps) < 3 %.
    sigma = np.logspace(-6, -4, 9)
    for poisson, exponent, leading in [
        (0.5, 1 / 2, np.sqrt(sigma / (4 * (1.5 - 4 / np.pi) / 0.75))),
        (MONOTONE_POISSON, 1 / 3, np.cbrt(sigma / np.pi)),
    ]:
        eps = 1 - theory.cap_theory_height(sigma, 0.0, poisson)
        slope = np.polyfit(np.log(sigma), np.log(eps), 1)[0]
        assert slope == pytest.approx(exponent, abs=0.02)
        np.testing.assert_allclose(eps, leading, rtol=0.03)


def test_cap_theory_height_has_no_lens_beyond_flat_limit():
    # h -> 0 limit of sigma at gamma = 0, nu = 1/2: 2 (2/pi + 1/2) / (3/4) = 3.03.
    with pytest.raises(ValueError, match="sigma"):
        theory.cap_theory_height(3.1, 0.0)


def test_young_modulus_inverts_cap_theory_height():
    young = np.array([0.8, 2.0, 50.0])  # N/m
    sigma, gamma = 0.5, 0.3  # N/m
    for poisson in (0.3, 0.5):
        h = theory.cap_theory_height(sigma / young, gamma / young, poisson)
        # h is good to ~1e-15; dY/dh relative is O(1 / (h_cap - h_lens)) <~ 1e3 at
        # Y = 50 N/m, where the lens is nearly liquid, so 1e-10 is a safe margin.
        np.testing.assert_allclose(
            theory.cap_theory_young_modulus(h, sigma, gamma, poisson), young, rtol=1e-10)


def test_young_modulus_needs_height_above_liquid_lens():
    sigma, gamma = 0.5, 0.3
    lens = theory.liquid_lens_height(sigma / gamma)
    with pytest.raises(ValueError, match="height"):
        theory.cap_theory_young_modulus(lens - 0.01, sigma, gamma)
    assert theory.cap_theory_young_modulus(lens + 0.01, sigma, gamma) > 0


def test_edge_curvature_round_trip_and_exponents():
    bending, young, sigma = 1e-15, 0.2, 0.01  # N m, N/m, N/m
    c = theory.PAPER_CURVATURE_PREFACTOR
    kappa = theory.edge_curvature(bending, young, sigma, prefactor=c)
    # Two closed forms of a few powers: 1e-12 is many ulp.
    assert theory.bending_from_curvature(kappa, young, sigma, prefactor=c) == pytest.approx(
        bending, rel=1e-12)
    # eq:kappas exponents: E_B^-1/2, sigma^2/3, Y^-1/6.
    assert theory.edge_curvature(4 * bending, young, sigma, prefactor=c) == pytest.approx(
        kappa / 2, rel=CLOSED_FORM_RTOL)
    assert theory.edge_curvature(bending, young, 8 * sigma, prefactor=c) == pytest.approx(
        4 * kappa, rel=CLOSED_FORM_RTOL)
    assert theory.edge_curvature(bending, 64 * young, sigma, prefactor=c) == pytest.approx(
        kappa / 2, rel=CLOSED_FORM_RTOL)


def test_prefactor_defaults_to_the_measured_one():
    default = theory.edge_curvature(1e-15, 0.2, 0.01)
    measured = theory.edge_curvature(1e-15, 0.2, 0.01, prefactor=theory.MEASURED_CURVATURE_PREFACTOR)
    assert default == measured
    assert theory.edge_curvature(1e-15, 0.2, 0.01, prefactor=theory.PAPER_CURVATURE_PREFACTOR) > default


@pytest.mark.parametrize("poisson", [0.0, 0.3, 0.5])
def test_moduli_from_thickness_are_consistent(poisson):
    kappa, thickness, sigma = 2e5, 5e-8, 0.01  # 1/m, m, N/m
    c = theory.PAPER_CURVATURE_PREFACTOR
    bending, young = theory.moduli_from_curvature_and_thickness(
        kappa, thickness, sigma, poisson, prefactor=c)
    # The pair must satisfy both eqn:eb and eqn:EBkappa1; 1e-12 covers the fractional powers.
    thickness_again = theory.thickness_from_moduli(bending, young, poisson)
    assert thickness_again == pytest.approx(thickness, rel=1e-12)
    assert theory.bending_from_curvature(kappa, young, sigma, prefactor=c) == pytest.approx(
        bending, rel=1e-12)


def test_paper_thickness_prefactors_follow_from_curvature_prefactor():
    c = theory.PAPER_CURVATURE_PREFACTOR
    bending, young = theory.moduli_from_curvature_and_thickness(1.0, 1.0, 1.0, 0.5, prefactor=c)
    # All three paper numbers are rounded: half a unit of the last digit of the printed
    # value, plus the 3/4-power propagation of 40.9 +- 0.05 (relative 0.75 * 0.05 / 40.9).
    # At exactly 40.9 the values are 9.338 and 84.04; 84.1 needs C_E >= 40.94.
    propagated = 0.75 * 0.05 / 40.9
    assert bending == pytest.approx(9.3, abs=0.05 + propagated * 9.3)
    assert young == pytest.approx(84.1, abs=0.05 + propagated * 84.1)
    assert young / bending == pytest.approx(9.0, rel=CLOSED_FORM_RTOL)


def test_foppl_von_karman_number_of_thin_shell():
    bending, young, radius, poisson = 1e-15, 0.2, 5e-5, 0.5
    thickness = theory.thickness_from_moduli(bending, young, poisson)
    # eqn:EB: gamma_FvK = 12 (1 - nu^2) R0^2 / H^2 for a thin isotropic shell.
    assert theory.foppl_von_karman_number(young, bending, radius) == pytest.approx(
        12 * (1 - poisson**2) * radius**2 / thickness**2, rel=1e-12)


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda: theory.cap_radius(0.0), "h"),
        (lambda: theory.cap_radius(np.nan), "h"),
        (lambda: theory.cap_radius(1.6), "h"),
        (lambda: theory.cap_radius("one"), "h"),
        (lambda: theory.cap_height_from_angle(4.0), "theta"),
        (lambda: theory.cap_height_from_angle(-0.1), "theta"),
        (lambda: theory.cap_theory_tensions(TOUCHING, 0.1), "h"),
        (lambda: theory.cap_theory_tensions(0.9, -0.1), "gamma"),
        (lambda: theory.cap_theory_load(0.9, 0.1, 1.0), "poisson"),
        (lambda: theory.cap_theory_pressure(0.9, np.inf), "gamma"),
        (lambda: theory.cap_theory_height(0.0, 0.1), "sigma"),
        (lambda: theory.cap_theory_height(0.1, 0.1, 0.2), "poisson"),
        (lambda: theory.cap_theory_height(0.1, 0.1, [0.5, 0.6]), "poisson"),
        (lambda: theory.cap_theory_young_modulus(1.0, 0.5, 0.3), "height"),
        (lambda: theory.cap_theory_young_modulus(0.9, -0.5, 0.3), "sigma"),
        (lambda: theory.edge_curvature(0.0, 0.2, 0.01, prefactor=40.9), "bending"),
        (lambda: theory.edge_curvature(1e-15, 0.2, 0.01, prefactor=-1.0), "prefactor"),
        (lambda: theory.bending_from_curvature(-1.0, 0.2, 0.01, prefactor=40.9), "kappa"),
        (lambda: theory.moduli_from_curvature_and_thickness(
            1.0, 0.0, 0.01, prefactor=40.9), "thickness"),
        (lambda: theory.thickness_from_moduli(1e-15, 0.2, -1.0), "poisson"),
        (lambda: theory.foppl_von_karman_number(0.2, 1e-15, 0.0), "radius"),
    ],
)
def test_bad_input_raises_value_error_naming_argument(call, name):
    with pytest.raises(ValueError, match=f"`{name}`"):
        call()
