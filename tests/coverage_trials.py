"""Coverage trials of the fit's error bars, shared by tests/test_coverage.py, benchmarks/coverage.py,
tests/test_extraction_systematic.py and benchmarks/extraction_systematic.py.

Images of one capsule from the independent microscope model (by default dark
edge, Gaussian PSF 1 px, read noise 4 grey levels; R0 = 100 px), one noise seed
each, fitted with gamma given (`trial_fits`; a shell extracted and fitted again
with its fitted shape's contact rounding, as capsule-fit does); z = (value - truth) / stderr per
free modulus (`z_scores`). The sd of z is judged by a two-sided chi-square test
at `LEVEL`.
"""

import math

import numpy as np
from scipy import stats

from independent.microscope import microscope_image

from capsule_elastometry.contour import extract_contour
from capsule_elastometry.fitting.contact_rounding import refit_rounded
from capsule_elastometry.fitting.shape_fit import fit_shape
from capsule_elastometry.shape import ShapeParameters, solve_shape

LEVEL = 0.01
REST_RADIUS_PX = 100.0


def band(trials, conservative=1.0):
    """The sample sd of z that the two-sided test at `LEVEL` accepts for a true sd of 1; with ``conservative``
    c > 1 (error bars known to be c times too large), its lower end that for a true sd of 1 / c."""
    dof = trials - 1
    low, high = stats.chi2.ppf([LEVEL / 2, 1 - LEVEL / 2], dof)
    return math.sqrt(low / dof) / conservative, math.sqrt(high / dof)


def power(trials, true_sd, conservative=1.0):
    """Probability that the test (`band`) rejects when the true sd of z is ``true_sd``."""
    low, high = band(trials, conservative)
    dof = trials - 1
    return float(stats.chi2.cdf(low**2 * dof / true_sd**2, dof) + stats.chi2.sf(high**2 * dof / true_sd**2, dof))


def z_scores(point, trials):
    """Names of the free moduli, z of each per converged fit (array (fits, moduli)), and the failures.

    ``point`` is (model, sigma/Y, gamma/Y, E_B/(Y R0^2)).
    """
    truths, fits, failures = trial_fits(point, range(trials))
    scores = [[(fit.value(name) - truth) / fit.error(name) for name, truth in truths.items()] for fit in fits]
    return list(truths), np.array(scores), failures


def trial_fits(point, seeds, image=None, rest_radius_px=REST_RADIUS_PX):
    """The true moduli, the converged fits of one image per seed, and the failures' messages.

    Parameters
    ----------
    point : tuple
        (model, sigma/Y, gamma/Y, E_B/(Y R0^2)).
    seeds : iterable of int
        Noise seeds, one image each.
    image : dict, optional
        Options of `microscope_image` in place of the defaults (dark edge, Gaussian PSF
        1 px, read noise 4 grey levels), for example ``edge``, ``psf``, ``camera``.
    rest_radius_px : float
        R0 in the images, px.

    Returns
    -------
    truths : dict
        Name -> true value of each free modulus (Y_2D = 1, and E_B / (Y R0^2) of a shell).
    fits : list of ShapeFit
    failures : list of str
    """
    model, sigma, gamma, bending = point
    contour = solve_shape(ShapeParameters(model, sigma, surface_tension=gamma, young_modulus=1.0,
                                          bending_modulus=bending)).contour
    size = (int(2 * contour.r.max() * rest_radius_px + 120), int(np.ptp(contour.z) * rest_radius_px + 120))
    options = {"camera": {"bits": 8, "read_noise": 4.0}} | dict(image or {})
    truths = {"young_modulus": 1.0} | ({"reduced_bending": bending} if model == "shell" else {})
    fits, failures = [], []
    for seed in seeds:
        picture, _ = microscope_image(contour.r, contour.z, outline_psi=contour.psi, rest_radius_px=rest_radius_px,
                                      size=size, seed=seed, **options)
        extracted = extract_contour(picture)
        fit = fit_shape(extracted, sigma, gamma, model=model) if extracted.success else None
        if fit is not None and fit.success:
            # a shell again with its fitted shape's contact rounding, as capsule-fit does
            extracted, fit = refit_rounded(extracted, fit,
                                           lambda rounding: extract_contour(picture, contact_rounding=rounding),
                                           lambda rounded: fit_shape(rounded, sigma, gamma, model=model))
        if fit is None or not fit.success:
            failures.append(extracted.message if fit is None else fit.message)
        else:
            fits.append(fit)
    return truths, fits, failures
