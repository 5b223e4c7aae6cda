"""Physics checks of the symmetric forward solver against closed forms and limits.

Every tolerance is stated with its reason. The integrator runs at rtol = 1e-10
by default, so observables carry global errors of ~1e-10; Newton stops at a
residual of 1e-11. Tests that need more digits tighten the settings.
"""

import math

import numpy as np
import pytest

from capsule_elastometry.shape import theory
from capsule_elastometry.shape.parameters import ShapeParameters
from capsule_elastometry.shape.solver import SolverSettings, solve_shape

TIGHT = SolverSettings(rtol=1e-12, atol=1e-14)
MODELS = {
    "liquid": dict(model="liquid", surface_tension=1.0),
    "membrane": dict(model="membrane", young_modulus=1.0, surface_tension=0.1),
    "shell": dict(model="shell", young_modulus=1.0, surface_tension=0.1, bending_modulus=1e-3),
}


def solve(sigma, settings=None, **kwargs):
    solution = solve_shape(ShapeParameters(sigma=sigma, **kwargs), settings)
    assert solution.success, solution.message
    return solution


@pytest.mark.parametrize("name", MODELS)
def test_sphere_at_zero_load(name):
    # sigma = 0: the unit sphere with lambda = 1, tau = gamma, p0 = 2 gamma is exact.
    # The integration runs at rtol = 1e-12, so 1e-11 is machine level for a
    # quantity integrated over ~100 steps.
    kwargs = dict(MODELS[name], radius=2.0)
    sol = solve(0.0, TIGHT, **kwargs)
    c = sol.contour
    radius, gamma = 2.0, kwargs["surface_tension"]
    assert np.max(np.abs(np.hypot(c.r, c.z) - radius)) < 1e-11 * radius
    assert sol.height == pytest.approx(radius, rel=1e-11)
    assert sol.contact_radius == pytest.approx(radius, rel=1e-11)
    assert sol.pressure == pytest.approx(2 * gamma / radius, abs=1e-11)
    assert sol.volume == pytest.approx(4 / 3 * math.pi * radius**3, rel=1e-11)
    assert abs(sol.adsorption_energy) < 1e-10
    if name != "liquid":
        assert np.max(np.abs(c.lambda_s - 1)) < 1e-11
        assert np.max(np.abs(c.lambda_phi - 1)) < 1e-11
        assert np.max(np.abs(c.tau_s - gamma)) < 1e-11
    if name == "shell":
        assert sol.edge_curvature == pytest.approx(1 / radius, abs=1e-10)
        assert np.max(np.abs(c.m_s)) < 1e-13
        assert np.max(np.abs(c.q)) < 1e-11


@pytest.mark.parametrize("ratio", [-1.5, -0.5, 0.2, 0.5, 1.0, 1.5, 1.9])
def test_liquid_matches_exact_lens(ratio):
    # The Laplace-Young lens is two spherical caps (eqns h_app, p0_app); the shooting
    # result carries only integration error (rtol 1e-12), so 1e-9 is generous.
    gamma = 0.03
    sol = solve(ratio * gamma, TIGHT, model="liquid", surface_tension=gamma)
    assert sol.height == pytest.approx(theory.liquid_lens_height(ratio), abs=1e-9)
    assert sol.contact_angle == pytest.approx(theory.liquid_lens_contact_angle(ratio), abs=1e-9)
    assert sol.pressure == pytest.approx(theory.liquid_lens_pressure(ratio) * gamma, rel=1e-9)
    assert sol.contact_radius == pytest.approx(theory.liquid_lens_contact_radius(ratio), abs=1e-9)
    # energy of the lens, gamma (A - A0) - sigma pi R_B^2, from the cap geometry:
    # a cap of height h and base radius a has area pi (a^2 + h^2)
    h, a = theory.liquid_lens_height(ratio), theory.liquid_lens_contact_radius(ratio)
    exact = gamma * (2 * math.pi * (a**2 + h**2) - 4 * math.pi) - ratio * gamma * math.pi * a**2
    assert sol.adsorption_energy == pytest.approx(exact, abs=1e-9 * gamma)


def test_membrane_approaches_liquid_lens_at_large_gamma():
    # gamma / Y = 1e3: the elastic part of the tensions is O(Y / gamma) of gamma,
    # so the membrane lens differs from the liquid lens by O(1e-3) relative at most.
    # Observed (sigma/gamma = 0.5): |dh| = 2.3e-5, |dtheta| = 2.9e-6, i.e. a
    # prefactor ~0.02 on Y/gamma; the bound 1e-4 leaves a factor 4.
    gamma = 1e3
    sol = solve(0.5 * gamma, model="membrane", young_modulus=1.0, surface_tension=gamma)
    assert sol.height == pytest.approx(theory.liquid_lens_height(0.5), abs=1e-4)
    assert sol.contact_angle == pytest.approx(theory.liquid_lens_contact_angle(0.5), abs=1e-4)
    # and the deviation falls like Y / gamma (observed 2.3e-7 at gamma/Y = 1e5)
    closer = solve(0.5 * 1e5, model="membrane", young_modulus=1.0, surface_tension=1e5)
    assert abs(closer.height - theory.liquid_lens_height(0.5)) < 0.05 * abs(sol.height - theory.liquid_lens_height(0.5))


def test_shell_approaches_membrane_as_bending_vanishes():
    # The rim boundary layer has width ~ sqrt(E_B / tau), so the shell's global
    # shape converges to the membrane's like E_B^(1/2): check the differences
    # fall by about sqrt(10) per decade of E_B (between 2 and 5). Observed:
    # |dh| + |dr(l)| = 0.050, 0.0155, 0.0049 for E_B = 1e-3, 1e-4, 1e-5,
    # i.e. ~1.5 E_B^(1/2).
    common = dict(young_modulus=1.0, surface_tension=0.1)
    membrane = solve(0.5, model="membrane", **common)
    gaps = []
    for bending in (1e-3, 1e-4, 1e-5):
        shell = solve(0.5, model="shell", bending_modulus=bending, **common)
        gaps.append(abs(shell.height - membrane.height) + abs(shell.contact_radius - membrane.contact_radius))
    ratios = np.array(gaps[:-1]) / np.array(gaps[1:])
    assert np.all((ratios > 2) & (ratios < 5)), ratios
    assert gaps[-1] < 2 * math.sqrt(1e-5)


@pytest.mark.parametrize("name", MODELS)
def test_volume_is_conserved(name):
    # V is a shooting condition, met to the Newton tolerance 1e-11 (relative to R0^3).
    for sigma in (0.3, 1.0):
        sol = solve(sigma * MODELS[name]["surface_tension"] if name == "liquid" else sigma,
                    **dict(MODELS[name], radius=3e-6))
        assert sol.volume == pytest.approx(4 / 3 * math.pi * (3e-6) ** 3, rel=1e-9)


def test_hoop_stretch_at_contact_line_matches_paper():
    # Fig. lambdas: lambda_phi ~ 1.8 at the contact line for gamma = 0.1, sigma = 1,
    # E_B = 0. Read off a figure, +-0.1 is the reading precision.
    sol = solve(1.0, model="membrane", young_modulus=1.0, surface_tension=0.1)
    lambda_phi_contact = sol.contour.lambda_phi[np.argmax(sol.contour.r)]
    assert lambda_phi_contact == pytest.approx(1.8, abs=0.1)
    assert lambda_phi_contact == pytest.approx(sol.contact_radius, rel=1e-12)  # r0(l) = R0


@pytest.mark.parametrize("name", MODELS)
def test_adsorption_energy_obeys_envelope_theorem(name):
    # G(sigma) = min over shapes of [E_elastic - sigma pi r(l)^2] at fixed V, so
    # dG/dsigma = -pi r(l)^2 and dG/dgamma = A - A0 (the envelope theorem). This
    # checks the energy integrals, the equilibrium and the matching conditions
    # together. Central differences with step 1e-4 have error ~1e-8 relative.
    kwargs = MODELS[name]
    sigma = 0.5 * kwargs["surface_tension"] if name == "liquid" else 0.5
    step = 1e-4 * (kwargs["surface_tension"] if name == "liquid" else 1.0)
    mid = solve(sigma, TIGHT, **kwargs)
    lower, upper = (solve(sigma + d, TIGHT, **kwargs).adsorption_energy for d in (-step, step))
    assert (upper - lower) / (2 * step) == pytest.approx(-math.pi * mid.contact_radius**2, rel=1e-7)
    gamma = kwargs["surface_tension"]
    lower, upper = (solve(sigma, TIGHT, **dict(kwargs, surface_tension=gamma + d)).adsorption_energy
                    for d in (-step, step))
    assert (upper - lower) / (2 * step) == pytest.approx(mid.energy.surface / gamma, rel=1e-6)


def test_bending_energy_obeys_envelope_theorem():
    # dG/dE_B = (bending energy) / E_B at fixed shape (envelope theorem).
    kwargs = dict(model="shell", young_modulus=1.0, surface_tension=0.1)
    mid = solve(0.5, TIGHT, bending_modulus=1e-3, **kwargs)
    lower, upper = (solve(0.5, TIGHT, bending_modulus=1e-3 * (1 + d), **kwargs).adsorption_energy for d in (-1e-4,
                                                                                                            1e-4))
    assert (upper - lower) / 2e-7 == pytest.approx(mid.energy.bending / 1e-3, rel=1e-6)


def test_hard_adsorption_energy():
    sol = solve(0.02, model="membrane", young_modulus=0.1, surface_tension=0.01, radius=5e-6)
    assert sol.hard_adsorption_energy == pytest.approx(-0.02 * math.pi * 25e-12, rel=1e-15)
    assert sol.adsorption_ratio == pytest.approx(sol.adsorption_energy / sol.hard_adsorption_energy)
    assert sol.adsorption_ratio > 1  # a soft capsule spreads and gains more than a hard sphere


def test_physical_units_scale_as_dimensional_analysis():
    # Only sigma/Y, gamma/Y and E_B/(Y R0^2) matter: scaling R0 and Y must scale
    # lengths, tensions and energies exactly as their dimensions say.
    base = solve(0.5, model="shell", young_modulus=1.0, surface_tension=0.1, bending_modulus=1e-3)
    radius, young = 7e-6, 0.04
    scaled = solve(0.5 * young, model="shell", young_modulus=young, surface_tension=0.1 * young,
                   bending_modulus=1e-3 * young * radius**2, radius=radius)
    assert scaled.height == pytest.approx(base.height * radius, rel=1e-12)
    assert scaled.edge_curvature == pytest.approx(base.edge_curvature / radius, rel=1e-12)
    assert scaled.pressure == pytest.approx(base.pressure * young / radius, rel=1e-12)
    assert scaled.adsorption_energy == pytest.approx(base.adsorption_energy * young * radius**2, rel=1e-12)
    assert np.allclose(scaled.contour.m_s, base.contour.m_s * young * radius, rtol=1e-12, atol=0)


def test_kinked_and_smooth_rims():
    # membranes and droplets have a kink (psi jumps to pi - theta), shells do not
    membrane = solve(0.5, model="membrane", young_modulus=1.0, surface_tension=0.1)
    lower_end = np.argmax(membrane.contour.s0 >= math.pi / 2)
    assert membrane.contour.psi[lower_end] == pytest.approx(membrane.contact_angle, abs=1e-12)
    assert membrane.contour.psi[lower_end + 1] == pytest.approx(math.pi - membrane.contact_angle, abs=1e-12)
    assert membrane.edge_curvature is None
    shell = solve(0.5, **MODELS["shell"])
    assert shell.contact_angle is None
    rim = np.isclose(shell.contour.s0, math.pi / 2)
    assert np.allclose(shell.contour.psi[rim], math.pi / 2, atol=1e-10)
    # q jumps by sigma at the contact line (jump conditions), tau_s is continuous
    assert np.ptp(shell.contour.q[rim]) == pytest.approx(0.5, abs=1e-10)
    assert np.ptp(shell.contour.tau_s[rim]) < 1e-12


def test_axial_force_balance_holds_along_the_contour():
    # F_z = 2 pi r (q cos psi + tau_s sin psi) - pi p0 r^2 = 0 on the lower branch
    # (eq. U): a first integral the integrator does not impose, so it measures the
    # integration error (rtol 1e-10 -> ~1e-9 here).
    sol = solve(0.7, **MODELS["shell"])
    c = sol.contour
    lower = c.s0 <= math.pi / 2
    balance = c.q * np.cos(c.psi) + c.tau_s * np.sin(c.psi) - 0.5 * sol.pressure * c.r
    assert np.max(np.abs(balance[lower])) < 1e-8
