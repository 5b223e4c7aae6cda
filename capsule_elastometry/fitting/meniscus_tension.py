"""The interface tension from the meniscus: fit the traced line with the exact axisymmetric meniscus.

Given the liquids' densities and g, the meniscus' shape measures its capillary length
L_c = (sigma / ((rho_A - rho_B) g))^(1/2), and with it sigma (docs/gravity.md section 3).
The model is the solver's meniscus (`shape.meniscus_profile`, the full
Young-Laplace equation, no small-slope form): the one-parameter family of menisci that
vanish far away, z(r; a, L_c), with a its small-slope depth at the first traced radius,
plus a free far-field level z_inf, since the extractor's straight line is fitted to
an image whose borders still see the meniscus' tails. Both sides of the capsule share
one axisymmetric meniscus about the outline's axis.

Three parameters (ln L_c, a, z_inf), fitted by least squares to the traced points'
heights; their standard errors are those of the linearised fit with the residual
variance estimated from the fit (the traced points come from disjoint blocks of
columns, so their noise is independent). Lengths are px inside, m outside.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: residual (px) of every point where the model meniscus turns vertical before reaching the data
VERTICAL_RESIDUAL = 1e3
#: trial capillary lengths of the start, as multiples of the first traced radius
START_LENGTHS = np.geomspace(0.1, 30.0, 40)
#: the fewest traced points the three parameters are fitted to
MIN_POINTS = 10


@dataclass(frozen=True)
class MeniscusTension:
    """The interface tension measured from the meniscus.

    Attributes
    ----------
    success : bool
    message : str
    surface_tension, surface_tension_error : float
        sigma = (rho_A - rho_B) g L_c^2 and its standard error, N/m.
    capillary_length, capillary_length_error : float
        L_c and its standard error, m.
    far_field_level : float
        The fitted far-field height z_inf above the extractor's straight line, m.
    residual_rms : float
        RMS of the heights' residuals, px.
    points : int
        Traced points fitted.
    """

    success: bool
    message: str
    surface_tension: float = math.nan
    surface_tension_error: float = math.nan
    capillary_length: float = math.nan
    capillary_length_error: float = math.nan
    far_field_level: float = math.nan
    residual_rms: float = math.nan
    points: int = 0

    def record(self) -> dict:
        """JSON record: value and stderr of sigma (N/m, with its unit), L_c (m), the far-field level (m), the residual (px)."""
        def plain(value):
            return float(value) if math.isfinite(value) else None

        return {"value": plain(self.surface_tension), "stderr": plain(self.surface_tension_error), "unit": "N/m",
                "capillary_length": plain(self.capillary_length),
                "capillary_length_stderr": plain(self.capillary_length_error),
                "far_field_level": plain(self.far_field_level), "residual_rms_px": plain(self.residual_rms),
                "points": self.points, "success": self.success, "message": self.message}


def meniscus_heights(r, depth, capillary_length, far_field_level, reference):
    """Heights (px) of the exact meniscus at radii r (px), or None if it turns vertical before reaching them.

    Parameters
    ----------
    r : ndarray of shape (N,)
        Radii from the axis, px, all >= ``reference``.
    depth : float
        Small-slope depth a = A K0(reference / L_c) of the far-field amplitude A, px.
    capillary_length, far_field_level : float
        L_c and z_inf, px.
    reference : float
        The radius the meniscus is integrated to (the smallest r), px.
    """
    from capsule_elastometry.shape import meniscus_profile

    radius, height = meniscus_profile(1.0, depth / reference, (reference / capillary_length) ** 2, subdivisions=16)
    if radius is None:
        return None
    return far_field_level + reference * np.interp(r / reference, radius, height)


def fit_meniscus_tension(trace, pixel_size, gravity, density_lower, density_upper) -> MeniscusTension:
    """Fit the traced meniscus and return sigma = (rho_A - rho_B) g L_c^2 with its standard error.

    Parameters
    ----------
    trace : MeniscusTrace
        The extractor's traced line (`ContourResult.meniscus`), px.
    pixel_size : float
        m per px.
    gravity : float
        g, m s^-2.
    density_lower, density_upper : float
        rho_A and rho_B, kg m^-3, rho_A > rho_B.

    Returns
    -------
    MeniscusTension
        ``success`` False with a message when the fit does not converge or the
        capillary length is not determined.

    Raises
    ------
    ValueError
        Non-positive pixel size or gravity, negative densities, rho_A <= rho_B.
    """
    _validate(pixel_size, gravity, density_lower, density_upper)
    r, z = np.asarray(trace.r, float), np.asarray(trace.z, float)
    if r.size < MIN_POINTS:
        return MeniscusTension(False, f"meniscus: {r.size} traced points, fewer than {MIN_POINTS}", points=r.size)
    reference = float(np.min(r))
    fit = _least_squares(r, z, reference, _start(r, z, reference))
    return _package(fit, r, pixel_size, gravity * (density_lower - density_upper))


def _validate(pixel_size, gravity, density_lower, density_upper):
    for name, value in (("pixel_size", pixel_size), ("gravity", gravity)):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"`{name}` must be a positive number, got {value!r}")
    for name, value in (("density_lower", density_lower), ("density_upper", density_upper)):
        if not (math.isfinite(value) and value >= 0):
            raise ValueError(f"`{name}` must be a non-negative number of kg m^-3, got {value!r}")
    if not density_lower > density_upper:
        raise ValueError(f"`density_lower` ({density_lower!r}) must exceed `density_upper` ({density_upper!r}): "
                         "the meniscus measures sigma only between liquids of different densities")


def _start(r, z, reference):
    """(ln L_c, a, z_inf) from the small-slope form z = z_inf - A K0(r / L_c) on a grid of L_c, linear in the rest."""
    from scipy.special import k0

    best = None
    for length in START_LENGTHS * reference:
        design = np.column_stack([np.ones_like(r), -k0(r / length)])
        coefficients, residual, *_ = np.linalg.lstsq(design, z, rcond=None)
        cost = float(residual[0]) if residual.size else float(np.sum((design @ coefficients - z) ** 2))
        if best is None or cost < best[0]:
            best = (cost, length, coefficients)
    _, length, (level, amplitude) = best
    return np.array([math.log(length), amplitude * k0(reference / length), level])


def _least_squares(r, z, reference, start):
    from scipy.optimize import least_squares

    def residuals(p):
        heights = meniscus_heights(r, p[1], math.exp(p[0]), p[2], reference)
        return np.full(r.size, VERTICAL_RESIDUAL) if heights is None else heights - z

    return least_squares(residuals, start, x_scale=np.array([0.1, 1.0, 1.0]), diff_step=1e-6)


def _package(fit, r, pixel_size, weight_density):
    """The tension and its error from the converged fit (delta method on sigma = weight L_c^2)."""
    points = r.size
    rms = float(np.sqrt(np.mean(fit.fun**2)))
    if not fit.success or rms >= VERTICAL_RESIDUAL / 2:
        return MeniscusTension(False, f"meniscus: the fit did not converge ({fit.message})", points=points)
    variance = float(np.sum(fit.fun**2)) / max(points - 3, 1)
    try:
        covariance = variance * np.linalg.inv(fit.jac.T @ fit.jac)
    except np.linalg.LinAlgError:
        return MeniscusTension(False, "meniscus: the capillary length is not determined (singular fit)",
                               points=points)
    log_error = math.sqrt(max(covariance[0, 0], 0.0))
    length = math.exp(fit.x[0]) * pixel_size
    sigma = weight_density * length**2
    return MeniscusTension(True, "meniscus fitted", sigma, 2.0 * sigma * log_error, length, length * log_error,
                           float(fit.x[2]) * pixel_size, rms, points)
