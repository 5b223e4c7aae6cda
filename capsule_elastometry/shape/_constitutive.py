"""Compiled constitutive kernels: the stretching laws (selected here by their code) and the bending law.

Units of Y_2D (the small-strain 2D Young's modulus) and stretches lambda_s
(``ls``), lambda_phi (``lp``). Every law is given by its energy density per
rest area w(ls, lp); the Cauchy tensions are

    tau_s = gamma + (1 / lp) dw/dls,      tau_phi = gamma + (1 / ls) dw/dlp,

and every kernel has the signature of its quantity whatever the law, so that
the shape equations call one function per quantity with the law's code and
its two constants (the Poisson ratio nu and the Mooney-Rivlin fraction psi;
a law ignores the constant it does not have).

Why a code and not a function argument: numba's on-disk cache keys on argument
types, and a compiled function passed as an argument gets a new type in every
process, so kernels taking laws as arguments would recompile on every run.

The inversion for lambda_s at given tau_s and lambda_phi is closed-form for
Hooke. For the nonlinear laws it is a safeguarded Newton iteration on the
branch where tau_s grows with lambda_s: Mooney-Rivlin (and neo-Hookean) is
monotone for all ls > 0 and always has one solution; Skalak is monotone above
ls_min (where dtau_s/dls = 0) and has no solution on that branch for a
tension below tau_s(ls_min), which is then NaN: an unphysical state, which the
integrator treats like a negative stretch.
"""

import math

from numba import njit

from .laws import HOOKE_KERNELS as HOOKE, MOONEY_RIVLIN_KERNELS as MOONEY_RIVLIN, SKALAK_KERNELS as SKALAK
#: Newton iterations of the inversion (quadratic convergence needs ~6 from the Hookean guess)
MAX_NEWTON = 60


# ---- Hooke (paper eq. constitutive-laws): linearised strains e = lambda - 1 -----------------------

@njit(cache=True, error_model="numpy")
def _hooke_energy(ls, lp, nu):
    e_s = ls - 1.0
    e_phi = lp - 1.0
    return 0.5 * (e_s * e_s + 2.0 * nu * e_s * e_phi + e_phi * e_phi) / (1.0 - nu * nu)


@njit(cache=True, error_model="numpy")
def _hooke_meridional_tension(ls, lp, gamma, nu):
    return (ls - 1.0 + nu * (lp - 1.0)) / ((1.0 - nu * nu) * lp) + gamma


@njit(cache=True, error_model="numpy")
def _hooke_hoop_tension(ls, lp, gamma, nu):
    return (lp - 1.0 + nu * (ls - 1.0)) / ((1.0 - nu * nu) * ls) + gamma


@njit(cache=True, error_model="numpy")
def _hooke_isotropic_tension(stretch, gamma, nu):
    return (stretch - 1.0) / ((1.0 - nu) * stretch) + gamma


@njit(cache=True, error_model="numpy")
def _hooke_meridional_stretch(tau_s, lp, gamma, nu):
    return 1.0 - nu * (lp - 1.0) + (1.0 - nu * nu) * lp * (tau_s - gamma)


# ---- Mooney-Rivlin, G = Y_2D / 3 (nu = 1/2); psi = 1 is neo-Hookean --------------------------------

MOONEY_RIVLIN_SHEAR = 1.0 / 3.0


@njit(cache=True, error_model="numpy")
def _mooney_rivlin_energy(ls, lp, psi):
    neo = ls * ls + lp * lp + 1.0 / (ls * ls * lp * lp) - 3.0
    other = 1.0 / (ls * ls) + 1.0 / (lp * lp) + ls * ls * lp * lp - 3.0
    return 0.5 * MOONEY_RIVLIN_SHEAR * (psi * neo + (1.0 - psi) * other)


@njit(cache=True, error_model="numpy")
def _mooney_rivlin_derivative(a, b, psi):
    """dw/da at stretches (a, b): the same function serves both directions by symmetry."""
    return MOONEY_RIVLIN_SHEAR * (psi * (a - 1.0 / (a * a * a * b * b)) + (1.0 - psi) * (a * b * b - 1.0 / (a * a * a)))


@njit(cache=True, error_model="numpy")
def _mooney_rivlin_slope(a, b, psi):
    """d2w/da2 (> 0 for all a, b > 0: the inversion is monotone)."""
    return MOONEY_RIVLIN_SHEAR * (psi * (1.0 + 3.0 / (a**4 * b * b)) + (1.0 - psi) * (b * b + 3.0 / a**4))


# ---- Skalak: w = (G / 4) [I1^2 + 2 I1 - 2 I2 + C I2^2], C = nu / (1 - nu) --------------------------

@njit(cache=True, error_model="numpy")
def _skalak_constants(nu):
    """(C, G) with G = Y_2D (1 + C) / (2 (1 + 2 C)), so that the small-strain modulus is Y_2D."""
    c = nu / (1.0 - nu)
    return c, (1.0 + c) / (2.0 * (1.0 + 2.0 * c))


@njit(cache=True, error_model="numpy")
def _skalak_energy(ls, lp, nu):
    c, g = _skalak_constants(nu)
    i1 = ls * ls + lp * lp - 2.0
    i2 = ls * ls * lp * lp - 1.0
    return 0.25 * g * (i1 * i1 + 2.0 * i1 - 2.0 * i2 + c * i2 * i2)


@njit(cache=True, error_model="numpy")
def _skalak_derivative(a, b, nu):
    """dw/da = G a [a^2 - 1 + C b^2 (a^2 b^2 - 1)]."""
    c, g = _skalak_constants(nu)
    return g * a * (a * a - 1.0 + c * b * b * (a * a * b * b - 1.0))


@njit(cache=True, error_model="numpy")
def _skalak_slope(a, b, nu):
    """d2w/da2 = G [3 a^2 - 1 + C b^2 (3 a^2 b^2 - 1)]: positive above a_min."""
    c, g = _skalak_constants(nu)
    return g * (3.0 * a * a - 1.0 + c * b * b * (3.0 * a * a * b * b - 1.0))


@njit(cache=True, error_model="numpy")
def _skalak_branch_start(lp, nu):
    """a_min where d2w/da2 = 0; tau_s grows with lambda_s above it."""
    c, _ = _skalak_constants(nu)
    return math.sqrt((1.0 + c * lp * lp) / (3.0 * (1.0 + c * lp**4)))


# ---- the laws by code -------------------------------------------------------------------------

@njit(cache=True, error_model="numpy")
def _derivative(law, a, b, nu, psi):
    if law == MOONEY_RIVLIN:
        return _mooney_rivlin_derivative(a, b, psi)
    return _skalak_derivative(a, b, nu)


@njit(cache=True, error_model="numpy")
def _slope(law, a, b, nu, psi):
    if law == MOONEY_RIVLIN:
        return _mooney_rivlin_slope(a, b, psi)
    return _skalak_slope(a, b, nu)


@njit(cache=True, error_model="numpy", inline="always")
def energy_density(law, ls, lp, nu, psi):
    """Stretching energy per rest area w(lambda_s, lambda_phi), units of Y_2D."""
    if law == MOONEY_RIVLIN:
        return _mooney_rivlin_energy(ls, lp, psi)
    if law == SKALAK:
        return _skalak_energy(ls, lp, nu)
    return _hooke_energy(ls, lp, nu)


@njit(cache=True, error_model="numpy")
def meridional_tension(law, ls, lp, gamma, nu, psi):
    """tau_s = gamma + (1 / lambda_phi) dw/dlambda_s."""
    if law == HOOKE:
        return _hooke_meridional_tension(ls, lp, gamma, nu)
    return gamma + _derivative(law, ls, lp, nu, psi) / lp


@njit(cache=True, error_model="numpy", inline="always")
def hoop_tension(law, ls, lp, gamma, nu, psi):
    """tau_phi = gamma + (1 / lambda_s) dw/dlambda_phi."""
    if law == HOOKE:
        return _hooke_hoop_tension(ls, lp, gamma, nu)
    return gamma + _derivative(law, lp, ls, nu, psi) / ls


@njit(cache=True, error_model="numpy")
def isotropic_tension(law, stretch, gamma, nu, psi):
    """The tension at lambda_s = lambda_phi = stretch (the apex state)."""
    if law == HOOKE:
        return _hooke_isotropic_tension(stretch, gamma, nu)
    return gamma + _derivative(law, stretch, stretch, nu, psi) / stretch


@njit(cache=True, error_model="numpy", inline="always")
def meridional_stretch(law, tau_s, lp, gamma, nu, psi):
    """lambda_s with meridional tension tau_s at hoop stretch lambda_phi (NaN where there is none)."""
    if law == HOOKE:
        return _hooke_meridional_stretch(tau_s, lp, gamma, nu)
    if not (lp > 0.0 and math.isfinite(tau_s)):
        return math.nan
    target = (tau_s - gamma) * lp  # dw/dls at the solution
    low = _skalak_branch_start(lp, nu) if law == SKALAK else 0.0
    if law == SKALAK and _derivative(law, low, lp, nu, psi) > target:
        return math.nan  # below the smallest tension of the monotone branch
    guess = max(_hooke_meridional_stretch(tau_s, lp, gamma, 0.5), 1.01 * low, 0.05)
    return _newton_on_branch(law, target, lp, nu, psi, low, guess)


@njit(cache=True, error_model="numpy")
def _newton_on_branch(law, target, lp, nu, psi, low, guess):
    """Root of dw/dls(ls) = target above ``low`` (where dw/dls increases), by Newton's method kept in a bracket."""
    high = guess
    while _derivative(law, high, lp, nu, psi) < target:
        low, high = high, 2.0 * high
    ls = high
    for _ in range(MAX_NEWTON):
        residual = _derivative(law, ls, lp, nu, psi) - target
        if residual > 0.0:
            high = ls
        else:
            low = ls
        step = residual / _slope(law, ls, lp, nu, psi)
        trial = ls - step
        if not (low < trial < high):
            trial = 0.5 * (low + high)  # Newton left the bracket: bisect
        if abs(trial - ls) <= 4e-16 * ls:
            return trial
        ls = trial
    return ls


# ---- bending (paper eq. constitutive-laws), the same for every stretching law ----------------------

@njit(cache=True, error_model="numpy", inline="always")
def meridional_bending_strain(m_s, hoop_bending_strain, lambda_phi, bending, poisson):
    """K_s from the meridional moment: inverts m_s = E_B (K_s + nu K_phi) / lambda_phi."""
    return lambda_phi * m_s / bending - poisson * hoop_bending_strain


@njit(cache=True, error_model="numpy", inline="always")
def hoop_moment(meridional_strain, hoop_strain, lambda_s, bending, poisson):
    """m_phi = E_B (K_phi + nu K_s) / lambda_s."""
    return bending * (hoop_strain + poisson * meridional_strain) / lambda_s


@njit(cache=True, error_model="numpy", inline="always")
def bending_energy_density(meridional_strain, hoop_strain, bending, poisson):
    """Bending energy per rest area, E_B (K_s^2 + 2 nu K_s K_phi + K_phi^2) / 2."""
    k_s = meridional_strain
    k_phi = hoop_strain
    return 0.5 * bending * (k_s * k_s + 2.0 * poisson * k_s * k_phi + k_phi * k_phi)
