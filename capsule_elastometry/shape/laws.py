"""Constitutive laws of the shell: the stretching law as an object, and the bending law.

Dimensionless: lengths in units of R0, tensions in units of Y_2D, bending moments
in units of Y_2D R0, so the rest curvatures are 1. Tensions are Cauchy tensions
(per deformed length); the capsule-liquid tension gamma adds isotropically to
both.

A stretching law is a `StretchingLaw`: its energy density per rest area w, the
two tensions tau_s = gamma + (1/lambda_phi) dw/dlambda_s and
tau_phi = gamma + (1/lambda_s) dw/dlambda_phi, their isotropic value, and the
inversion for lambda_s at given tau_s and lambda_phi, which the shape equations
need. `HOOKE` (paper eq. constitutive-laws) is the law of the paper and of
every model today: strains are linearised, e = lambda - 1,

    w = (e_s^2 + 2 nu e_s e_phi + e_phi^2) / (2 (1 - nu^2)),

which makes the Cauchy tensions nonlinear in the stretches. A new law is a new
`StretchingLaw` entry of `LAWS`.

The law functions are compiled with numba so the shape equations can call
them; as plain Python (``func.py_func``) they serve the scipy reference path
and, being elementwise arithmetic, numpy arrays (cap theory in `theory`).
"""

from dataclasses import dataclass
from typing import Callable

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


@dataclass(frozen=True)
class StretchingLaw:
    """A 2D stretching law, in units of Y_2D (the small-strain 2D Young's modulus).

    Attributes
    ----------
    name : str
    energy_density : callable
        ``(lambda_s, lambda_phi, nu) -> w``, energy per rest area.
    meridional_tension, hoop_tension : callable
        ``(lambda_s, lambda_phi, gamma, nu) -> tau_s`` and ``-> tau_phi``.
    isotropic_tension : callable
        ``(lambda, gamma, nu) -> tau`` for lambda_s = lambda_phi = lambda (the apex).
    meridional_stretch : callable
        ``(tau_s, lambda_phi, gamma, nu) -> lambda_s``, the inverse of
        ``meridional_tension`` in lambda_s.
    poisson_range : (float, float)
        The open interval of Poisson ratios the law admits.
    """

    name: str
    energy_density: Callable
    meridional_tension: Callable
    hoop_tension: Callable
    isotropic_tension: Callable
    meridional_stretch: Callable
    poisson_range: tuple = (-1.0, 1.0)


HOOKE = StretchingLaw(name="hooke", energy_density=stretching_energy_density, meridional_tension=meridional_tension,
                      hoop_tension=hoop_tension, isotropic_tension=isotropic_tension,
                      meridional_stretch=meridional_stretch)

#: law name -> law
LAWS = {law.name: law for law in (HOOKE,)}
