"""Closed-form results of the paper for the symmetric case gamma_A = gamma_B = gamma.

Conventions
-----------
* Lengths are in units of the rest radius R0; the capsule volume is fixed at
  4 pi / 3. ``h`` is the reduced height of one spherical cap above the liquid-liquid
  interface (h = 1 for the sphere, two touching spheres at h = 4**(1/3)).
* Tensions of the elastic-lens ("cap theory") functions are in units of the 2D
  Young's modulus Y_2D; pressures in units of Y_2D / R0.
* The liquid-lens functions take sigma / gamma; their pressure is in units of
  gamma / R0.
* Functions taking physical moduli (``cap_theory_young_modulus`` and the
  curvature relations) work in any consistent units, SI by convention:
  tensions and Y_2D in N/m, bending modulus E_B in N m, lengths in m,
  curvatures in 1/m.
* All functions broadcast over numpy arrays and return numpy scalars for scalar
  input. Malformed input raises ``ValueError`` naming the argument.

Paper references are the ``\\label`` names of ``paper/capsules-at-liquid-interfaces.tex``.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

__all__ = [
    "PAPER_CURVATURE_PREFACTOR",
    "cap_radius",
    "cap_contact_angle",
    "cap_base_radius",
    "cap_height_from_angle",
    "liquid_lens_height",
    "liquid_lens_contact_angle",
    "liquid_lens_pressure",
    "liquid_lens_contact_radius",
    "cap_theory_stretches",
    "cap_theory_tensions",
    "cap_theory_load",
    "cap_theory_height",
    "cap_theory_pressure",
    "cap_theory_young_modulus",
    "edge_curvature",
    "bending_from_curvature",
    "moduli_from_curvature_and_thickness",
    "thickness_from_moduli",
    "foppl_von_karman_number",
]

#: Constant C_E of eqn:EBkappa1, E_B = C_E Y_2D^(-1/3) sigma^(4/3) kappa_s^(-2), as
#: fitted in the paper (elastic regime gamma << Y_2D). It also fixes the paper's 9.3
#: and 84.1 of eqn:EBkappa, see ``moduli_from_curvature_and_thickness``.
PAPER_CURVATURE_PREFACTOR = 40.9

# Two caps of volume 2 pi / 3 each become two touching spheres (cos theta = -1).
_TOUCHING_SPHERES_HEIGHT = float(np.cbrt(4.0))

# Below this Poisson ratio the cap-theory meridional strain is compressive next to
# h = 1 (e_s + nu e_phi = (nu + 1 - 4/pi)(1 - h) + O((1 - h)^2)), sigma(h) is no
# longer monotone and the height is not unique.
_MONOTONE_POISSON = 4.0 / np.pi - 1.0

# Lower end of the root bracket of cap_theory_height (sigma(h) is finite at h -> 0).
_SMALLEST_HEIGHT = 1e-12


# ----------------------------------------------------------------------------- input


def _finite(value, name):
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"`{name}` must be a real number or array, got {value!r}") from None
    if not np.all(np.isfinite(array)):
        raise ValueError(f"`{name}` must be finite, got {value!r}")
    return array


def _positive(value, name):
    array = _finite(value, name)
    if np.any(array <= 0):
        raise ValueError(f"`{name}` must be positive, got {value!r}")
    return array


def _non_negative(value, name):
    array = _finite(value, name)
    if np.any(array < 0):
        raise ValueError(f"`{name}` must be non-negative, got {value!r}")
    return array


def _poisson(value):
    array = _finite(value, "poisson")
    if np.any((array <= -1) | (array >= 1)):
        raise ValueError(f"`poisson` must lie in (-1, 1), got {value!r}")
    return array


def _scalar(array, name):
    if array.ndim != 0:
        raise ValueError(f"`{name}` must be a single number, got shape {array.shape}")
    return float(array)


def _height(value, touching_allowed=True):
    array = _positive(value, "h")
    top = _TOUCHING_SPHERES_HEIGHT
    if np.any(array > top) or (not touching_allowed and np.any(array == top)):
        bound = "<=" if touching_allowed else "<"
        raise ValueError(
            f"`h` must be {bound} 4**(1/3) = {top:.6f} (two touching spheres), got {value!r}"
        )
    return array


def _lens_load(value):
    s = _finite(value, "sigma_over_gamma")
    if np.any(s >= 2):
        raise ValueError(
            f"`sigma_over_gamma` must be < 2, got {value!r}: at sigma >= 2 gamma the liquid "
            "wets the interface completely (no lens)"
        )
    if np.any(s < -2):
        raise ValueError(
            f"`sigma_over_gamma` must be >= -2, got {value!r}: below -2 the Neumann balance "
            "2 cos(theta) = sigma / gamma has no solution (the capsule is pinched in two)"
        )
    return s


# -------------------------------------------------------------------------- geometry


def _half_angle_sine_squared(h):
    # sin^2(theta / 2) = (1 - cos theta) / 2, without the cancellation at small h;
    # the clip only removes rounding above 1 at the touching-spheres height.
    return np.minimum(1.5 * h**3 / (2.0 + h**3), 1.0)


def _twice_cosine(h):
    # 2 cos(theta) of eqn:wetting-angle, the factor of the Neumann condition.
    return 4.0 * (1.0 - h**3) / (2.0 + h**3)


def cap_radius(h):
    """Radius of the spherical cap of height ``h`` holding half the volume.

    Volume constraint eqn:cap-volume-constraint_app, pi h^2 (3 R - h) / 3 = 2 pi / 3.

    Parameters
    ----------
    h : array_like
        Reduced cap height h / R0, in (0, 4**(1/3)].

    Returns
    -------
    ndarray or float
        Cap radius R / R0 = (2 / h^2 + h) / 3.
    """
    h = _height(h)
    return (2.0 / h**2 + h) / 3.0


def cap_contact_angle(h):
    """Contact angle of the cap of height ``h`` (eqn:wetting-angle).

    cos(theta) = 1 - h / R(h) = 2 (1 - h^3) / (2 + h^3). Applied to a measured
    height this is the effective contact angle theta_eff of the paper.

    Parameters
    ----------
    h : array_like
        Reduced cap height h / R0, in (0, 4**(1/3)].

    Returns
    -------
    ndarray or float
        theta in radians, in (0, pi]; pi / 2 for the sphere (h = 1).
    """
    h = _height(h)
    return 2.0 * np.arcsin(np.sqrt(_half_angle_sine_squared(h)))


def cap_base_radius(h):
    """Base (contact-line) radius R_B = R sin(theta) of the cap of height ``h``.

    Parameters
    ----------
    h : array_like
        Reduced cap height h / R0, in (0, 4**(1/3)].

    Returns
    -------
    ndarray or float
        R_B / R0 = sqrt(2 R h - h^2) = sqrt((4 - h^3) / (3 h)).
    """
    h = _height(h)
    # The clip only removes rounding below 0 at the touching-spheres height.
    return np.sqrt(np.maximum(4.0 - h**3, 0.0) / (3.0 * h))


def cap_height_from_angle(theta):
    """Reduced height of the half-volume cap with contact angle ``theta``.

    The inverse of `cap_contact_angle`.

    Parameters
    ----------
    theta : array_like
        Contact angle in radians, in (0, pi].

    Returns
    -------
    ndarray or float
        h / R0 = (2 (1 - cos theta) / (2 + cos theta))^(1/3).
    """
    angle = _positive(theta, "theta")
    if np.any(angle > np.pi):
        raise ValueError(f"`theta` must be <= pi, got {theta!r}")
    return np.cbrt(4.0 * np.sin(angle / 2.0) ** 2 / (2.0 + np.cos(angle)))


# ---------------------------------------------------------------------- liquid lens


def liquid_lens_height(sigma_over_gamma):
    """Reduced height of the liquid lens (eqn:wetting-height, eqn:h_app).

    Parameters
    ----------
    sigma_over_gamma : array_like
        Interface load sigma / gamma, in [-2, 2). sigma >= 2 gamma is complete
        wetting; sigma = -2 gamma gives two touching spheres.

    Returns
    -------
    ndarray or float
        h / R0 = (2 (2 - s) / (4 + s))^(1/3); 1 at s = 0.
    """
    s = _lens_load(sigma_over_gamma)
    return np.cbrt(2.0 * (2.0 - s) / (4.0 + s))


def liquid_lens_contact_angle(sigma_over_gamma):
    """Contact angle of the liquid lens from the Neumann condition 2 cos(theta) = sigma / gamma.

    Parameters
    ----------
    sigma_over_gamma : array_like
        Interface load sigma / gamma, in [-2, 2).

    Returns
    -------
    ndarray or float
        theta in radians, in (0, pi].
    """
    s = _lens_load(sigma_over_gamma)
    return np.arccos(s / 2.0)


def liquid_lens_pressure(sigma_over_gamma):
    """Laplace pressure of the liquid lens (eqn:p0_app).

    Parameters
    ----------
    sigma_over_gamma : array_like
        Interface load sigma / gamma, in [-2, 2).

    Returns
    -------
    ndarray or float
        p0 in units of gamma / R0: 2 / R(h) = 6 h^2 / (2 + h^3); 2 for the sphere.
    """
    h = liquid_lens_height(sigma_over_gamma)
    return 6.0 * h**2 / (2.0 + h**3)


def liquid_lens_contact_radius(sigma_over_gamma):
    """Contact-line radius of the liquid lens.

    Parameters
    ----------
    sigma_over_gamma : array_like
        Interface load sigma / gamma, in [-2, 2).

    Returns
    -------
    ndarray or float
        R_B / R0 of the lens (0 at s = -2, growing without bound as s -> 2).
    """
    return cap_base_radius(liquid_lens_height(sigma_over_gamma))


# ---------------------------------------------------------------------- cap theory


def _stretches(h):
    lambda_s = 2.0 * cap_contact_angle(h) * cap_radius(h) / np.pi
    return lambda_s, cap_base_radius(h)


def _tensions(h, gamma, poisson):
    # Hookean law eqn:constitutive-laws with e = lambda - 1, tensions per Y_2D.
    lambda_s, lambda_phi = _stretches(h)
    strain_s, strain_phi = lambda_s - 1.0, lambda_phi - 1.0
    compliance = 1.0 - poisson**2
    tau_s = (strain_s + poisson * strain_phi) / (compliance * lambda_phi) + gamma
    tau_phi = (strain_phi + poisson * strain_s) / (compliance * lambda_s) + gamma
    return tau_s, tau_phi


def _load(h, gamma, poisson):
    return _tensions(h, gamma, poisson)[0] * _twice_cosine(h)


def cap_theory_stretches(h):
    """Uniform stretches of a hemisphere deformed into the half-volume cap (eqn:spherical-strains).

    Parameters
    ----------
    h : array_like
        Reduced cap height h / R0, in (0, 4**(1/3)].

    Returns
    -------
    lambda_s, lambda_phi : ndarray or float
        Meridional stretch 2 theta R / pi and hoop stretch R sin(theta) = R_B.
    """
    return _stretches(_height(h))


def cap_theory_tensions(h, gamma, poisson=0.5):
    """Meridional and hoop tensions of the elastic lens in cap theory.

    Parameters
    ----------
    h : array_like
        Reduced cap height h / R0, in (0, 4**(1/3)).
    gamma : array_like
        Capsule-liquid surface tension gamma / Y_2D, >= 0.
    poisson : array_like, optional
        2D Poisson ratio, in (-1, 1).

    Returns
    -------
    tau_s, tau_phi : ndarray or float
        Tensions in units of Y_2D from eqn:constitutive-laws with the stretches of
        `cap_theory_stretches`.
    """
    h = _height(h, touching_allowed=False)
    return _tensions(h, _non_negative(gamma, "gamma"), _poisson(poisson))


def cap_theory_load(h, gamma, poisson=0.5):
    """Interface load that holds the elastic lens at height ``h`` (eqn:cap-theory).

    Parameters
    ----------
    h : array_like
        Reduced cap height h / R0, in (0, 4**(1/3)).
    gamma : array_like
        Capsule-liquid surface tension gamma / Y_2D, >= 0.
    poisson : array_like, optional
        2D Poisson ratio, in (-1, 1).

    Returns
    -------
    ndarray or float
        sigma / Y_2D = 2 tau_s cos(theta) = 4 tau_s (1 - h^3) / (2 + h^3); zero at
        h = 1, negative above.
    """
    h = _height(h, touching_allowed=False)
    return _load(h, _non_negative(gamma, "gamma"), _poisson(poisson))


def cap_theory_pressure(h, gamma, poisson=0.5):
    """Laplace pressure of the elastic lens in cap theory.

    Parameters
    ----------
    h : array_like
        Reduced cap height h / R0, in (0, 4**(1/3)).
    gamma : array_like
        Capsule-liquid surface tension gamma / Y_2D, >= 0.
    poisson : array_like, optional
        2D Poisson ratio, in (-1, 1).

    Returns
    -------
    ndarray or float
        p0 in units of Y_2D / R0: (tau_s + tau_phi) / R = 3 h^2 (tau_s + tau_phi) / (2 + h^3).
    """
    h = _height(h, touching_allowed=False)
    tau_s, tau_phi = _tensions(h, _non_negative(gamma, "gamma"), _poisson(poisson))
    return 3.0 * h**2 * (tau_s + tau_phi) / (2.0 + h**3)


def cap_theory_height(sigma, gamma, poisson=0.5):
    """Reduced height of the elastic lens: the root of eqn:cap-theory in h.

    For ``poisson`` >= 4/pi - 1 (about 0.273) and ``gamma`` >= 0, sigma(h) of
    `cap_theory_load` decreases strictly on the bracket (0, 1], from
    2 (gamma + (2/pi + nu) / (1 - nu^2)) at h -> 0 to 0 at h = 1: it is
    2 cos(theta) (gamma + t(h)), a product of positive decreasing factors, where
    t(h) = tau_s - gamma >= 0 is the elastic tension (tests/test_theory.py checks
    t on a dense grid). The root is therefore unique; it is found with
    `scipy.optimize.brentq` on [1e-12, 1]. Below that Poisson ratio t(h) < 0 near
    h = 1 and the root need not be unique.

    Parameters
    ----------
    sigma : array_like
        Interface load sigma / Y_2D, > 0.
    gamma : array_like
        Capsule-liquid surface tension gamma / Y_2D, >= 0; broadcasts with ``sigma``.
    poisson : float, optional
        2D Poisson ratio, in [4/pi - 1, 1).

    Returns
    -------
    ndarray or float
        h / R0, in (0, 1).

    Raises
    ------
    ValueError
        For bad input, or when ``sigma`` reaches the h -> 0 limit (no lens).
    """
    sigma = _positive(sigma, "sigma")
    gamma = _non_negative(gamma, "gamma")
    poisson = _scalar(_poisson(poisson), "poisson")
    if poisson < _MONOTONE_POISSON:
        raise ValueError(
            f"`poisson` must be >= 4/pi - 1 = {_MONOTONE_POISSON:.4f} for a unique cap-theory "
            f"height, got {poisson!r}"
        )
    sigma, gamma = np.broadcast_arrays(sigma, gamma)
    heights = [_cap_theory_root(s, g, poisson) for s, g in zip(sigma.ravel(), gamma.ravel())]
    return np.reshape(heights, sigma.shape)[()]


def _cap_theory_root(sigma, gamma, poisson):
    def excess(h):
        return _load(h, gamma, poisson) - sigma

    if excess(_SMALLEST_HEIGHT) <= 0:
        limit = 2.0 * (gamma + (2.0 / np.pi + poisson) / (1.0 - poisson**2))
        raise ValueError(
            f"`sigma` = {sigma!r} has no cap-theory lens for gamma = {gamma!r}, "
            f"poisson = {poisson!r}: the load must stay below its h -> 0 limit {limit:.6g}"
        )
    return brentq(excess, _SMALLEST_HEIGHT, 1.0, xtol=1e-15)


def cap_theory_young_modulus(height, sigma, gamma, poisson=0.5):
    """2D Young's modulus that makes cap theory give the measured reduced height.

    tau_s = Y_2D t(h) + gamma with the dimensionless elastic tension
    t(h) = (e_s + nu e_phi) / ((1 - nu^2) lambda_phi), so eqn:cap-theory,
    sigma = 2 cos(theta) tau_s, is affine in Y_2D and
    Y_2D = (sigma / (2 cos theta) - gamma) / t(h).

    Parameters
    ----------
    height : array_like
        Measured reduced height h / R0, in (0, 1).
    sigma : array_like
        Interface load, N/m (any tension unit), > 0.
    gamma : array_like
        Capsule-liquid surface tension in the unit of ``sigma``, >= 0.
    poisson : array_like, optional
        2D Poisson ratio, in (-1, 1).

    Returns
    -------
    ndarray or float
        Y_2D in the unit of ``sigma``.

    Raises
    ------
    ValueError
        For bad input, or when no positive Y_2D exists: the elastic tension must add
        to gamma, so (for poisson >= 4/pi - 1) the height must exceed the liquid-lens
        height of sigma / gamma.
    """
    h = _positive(height, "height")
    if np.any(h >= 1):
        raise ValueError(f"`height` must be < 1 for a lens (sigma > 0), got {height!r}")
    sigma = _positive(sigma, "sigma")
    gamma = _non_negative(gamma, "gamma")
    elastic = _tensions(h, 0.0, _poisson(poisson))[0]
    with np.errstate(divide="ignore", invalid="ignore"):
        young = (sigma / _twice_cosine(h) - gamma) / elastic
    if not np.all(np.isfinite(young) & (young > 0)):
        raise ValueError(
            f"no positive Young's modulus reproduces `height` = {height!r} at sigma = {sigma!r}, "
            f"gamma = {gamma!r}: the height must exceed the liquid-lens height of sigma / gamma"
        )
    return young


# --------------------------------------------------------------- edge curvature


def _prefactor(value):
    return _scalar(_positive(value, "prefactor"), "prefactor")


def edge_curvature(bending, young, sigma, *, prefactor):
    """Meridional curvature at the rim in the elastic regime gamma << Y_2D (eq:kappas).

    kappa_s = sqrt(C_E) E_B^(-1/2) sigma^(2/3) Y_2D^(-1/6), the inverse of eqn:EBkappa1.

    Parameters
    ----------
    bending : array_like
        Bending modulus E_B, N m, > 0.
    young : array_like
        2D Young's modulus Y_2D, N/m, > 0.
    sigma : array_like
        Interface load, N/m, > 0.
    prefactor : float
        C_E of eqn:EBkappa1 (`PAPER_CURVATURE_PREFACTOR` is the paper's fit).

    Returns
    -------
    ndarray or float
        kappa_s, 1/m.
    """
    bending = _positive(bending, "bending")
    young = _positive(young, "young")
    sigma = _positive(sigma, "sigma")
    return np.sqrt(_prefactor(prefactor) / bending) * sigma ** (2.0 / 3.0) * young ** (-1.0 / 6.0)


def bending_from_curvature(kappa, young, sigma, *, prefactor):
    """Bending modulus from the rim curvature and a known Young's modulus (eqn:EBkappa1).

    Parameters
    ----------
    kappa : array_like
        Meridional curvature kappa_s at the rim, 1/m, > 0.
    young : array_like
        2D Young's modulus Y_2D, N/m, > 0.
    sigma : array_like
        Interface load, N/m, > 0.
    prefactor : float
        C_E of eqn:EBkappa1 (`PAPER_CURVATURE_PREFACTOR` is the paper's fit).

    Returns
    -------
    ndarray or float
        E_B = C_E Y_2D^(-1/3) sigma^(4/3) kappa_s^(-2), N m.
    """
    kappa = _positive(kappa, "kappa")
    young = _positive(young, "young")
    sigma = _positive(sigma, "sigma")
    return _prefactor(prefactor) * young ** (-1.0 / 3.0) * sigma ** (4.0 / 3.0) / kappa**2


def moduli_from_curvature_and_thickness(kappa, thickness, sigma, poisson=0.5, *, prefactor):
    """Bending and Young's moduli from the rim curvature and a known shell thickness (eqn:EBkappa).

    Eliminating Y_2D = 12 (1 - nu^2) E_B / H^2 (eqn:eb) from eqn:EBkappa1 gives
    E_B = (C_E^3 / (12 (1 - nu^2)))^(1/4) H^(1/2) sigma kappa_s^(-3/2) and
    Y_2D = (12 (1 - nu^2) C_E)^(3/4) H^(-3/2) sigma kappa_s^(-3/2). At nu = 1/2 and
    C_E = 40.9 the prefactors are 9.34 and 84.04 (the paper prints 9.3 and 84.1).

    Parameters
    ----------
    kappa : array_like
        Meridional curvature kappa_s at the rim, 1/m, > 0.
    thickness : array_like
        Shell thickness H, m, > 0.
    sigma : array_like
        Interface load, N/m, > 0.
    poisson : array_like, optional
        2D Poisson ratio, in (-1, 1).
    prefactor : float
        C_E of eqn:EBkappa1 (`PAPER_CURVATURE_PREFACTOR` is the paper's fit).

    Returns
    -------
    bending, young : ndarray or float
        E_B in N m and Y_2D in N/m.
    """
    kappa = _positive(kappa, "kappa")
    thickness = _positive(thickness, "thickness")
    sigma = _positive(sigma, "sigma")
    plate = 12.0 * (1.0 - _poisson(poisson) ** 2)
    bending = (_prefactor(prefactor) ** 3 / plate) ** 0.25 * np.sqrt(thickness) * sigma / kappa**1.5
    return bending, plate * bending / thickness**2


def thickness_from_moduli(bending, young, poisson=0.5):
    """Shell thickness of a thin isotropic shell, eqn:eb inverted.

    Parameters
    ----------
    bending : array_like
        Bending modulus E_B, N m, > 0.
    young : array_like
        2D Young's modulus Y_2D, N/m, > 0.
    poisson : array_like, optional
        2D Poisson ratio, in (-1, 1).

    Returns
    -------
    ndarray or float
        H = sqrt(12 (1 - nu^2) E_B / Y_2D), m.
    """
    bending = _positive(bending, "bending")
    young = _positive(young, "young")
    return np.sqrt(12.0 * (1.0 - _poisson(poisson) ** 2) * bending / young)


def foppl_von_karman_number(young, bending, radius):
    """Foppl-von Karman number Y_2D R0^2 / E_B, the inverse reduced bending modulus (eqn:EB).

    Parameters
    ----------
    young : array_like
        2D Young's modulus Y_2D, N/m, > 0.
    bending : array_like
        Bending modulus E_B, N m, > 0.
    radius : array_like
        Rest radius R0, m, > 0.

    Returns
    -------
    ndarray or float
        Dimensionless gamma_FvK.
    """
    young = _positive(young, "young")
    bending = _positive(bending, "bending")
    radius = _positive(radius, "radius")
    return young * radius**2 / bending
