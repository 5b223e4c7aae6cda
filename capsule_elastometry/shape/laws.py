"""Hookean constitutive law of the shell (paper eq. constitutive-laws).

Dimensionless: lengths in units of R0, tensions in units of Y_2D, bending moments
in units of Y_2D R0, so the rest curvatures are 1. Strains are linearised,
e = lambda - 1, and the tensions are Cauchy tensions (per deformed length), which
makes the law nonlinear in the stretches. The capsule-liquid tension gamma adds
isotropically to both tensions.

All functions are compiled with numba so the shape equations can call them; as
plain Python (``func.py_func``) they serve the scipy reference path and, since
they are elementwise arithmetic, numpy arrays (cap theory in `theory`).
"""

from numba import njit


@njit(cache=True, error_model="numpy")
def meridional_stretch(tau_s, lambda_phi, gamma, poisson):
    """lambda_s from the meridional tension tau_s and the hoop stretch lambda_phi.

    Inverts tau_s = (e_s + nu e_phi) / ((1 - nu^2) lambda_phi) + gamma.
    """
    return 1.0 - poisson * (lambda_phi - 1.0) + (1.0 - poisson * poisson) * lambda_phi * (tau_s - gamma)


@njit(cache=True, error_model="numpy")
def meridional_tension(lambda_s, lambda_phi, gamma, poisson):
    """tau_s = (e_s + nu e_phi) / ((1 - nu^2) lambda_phi) + gamma (the inverse of `meridional_stretch`)."""
    return (lambda_s - 1.0 + poisson * (lambda_phi - 1.0)) / ((1.0 - poisson * poisson) * lambda_phi) + gamma


@njit(cache=True, error_model="numpy")
def hoop_tension(lambda_s, lambda_phi, gamma, poisson):
    """tau_phi = (e_phi + nu e_s) / ((1 - nu^2) lambda_s) + gamma."""
    return (lambda_phi - 1.0 + poisson * (lambda_s - 1.0)) / ((1.0 - poisson * poisson) * lambda_s) + gamma


@njit(cache=True, error_model="numpy")
def isotropic_tension(stretch, gamma, poisson):
    """Tension of an isotropic stretch lambda_s = lambda_phi = stretch (the apex state)."""
    return (stretch - 1.0) / ((1.0 - poisson) * stretch) + gamma


@njit(cache=True, error_model="numpy")
def meridional_bending_strain(m_s, hoop_bending_strain, lambda_phi, bending, poisson):
    """K_s from the meridional moment: inverts m_s = E_B (K_s + nu K_phi) / lambda_phi."""
    return lambda_phi * m_s / bending - poisson * hoop_bending_strain


@njit(cache=True, error_model="numpy")
def hoop_moment(meridional_strain, hoop_strain, lambda_s, bending, poisson):
    """m_phi = E_B (K_phi + nu K_s) / lambda_s."""
    return bending * (hoop_strain + poisson * meridional_strain) / lambda_s


@njit(cache=True, error_model="numpy")
def stretching_energy_density(lambda_s, lambda_phi, poisson):
    """Stretching energy per rest area, (e_s^2 + 2 nu e_s e_phi + e_phi^2) / (2 (1 - nu^2))."""
    e_s = lambda_s - 1.0
    e_phi = lambda_phi - 1.0
    return 0.5 * (e_s * e_s + 2.0 * poisson * e_s * e_phi + e_phi * e_phi) / (1.0 - poisson * poisson)


@njit(cache=True, error_model="numpy")
def bending_energy_density(meridional_strain, hoop_strain, bending, poisson):
    """Bending energy per rest area, E_B (K_s^2 + 2 nu K_s K_phi + K_phi^2) / 2."""
    k_s = meridional_strain
    k_phi = hoop_strain
    return 0.5 * bending * (k_s * k_s + 2.0 * poisson * k_s * k_phi + k_phi * k_phi)
