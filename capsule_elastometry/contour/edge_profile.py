"""The capsule's edge profile estimated from the image: where, in the mean profile across the outline, the edge is.

The mean (trimmed) profile of the background-normalised image along the outline's
outward normals, at offsets t (px, > 0 outward) from the first-pass points, is
modelled as a scene profile T(t) convolved with the point-spread function's line
spread (and the pixel's width):

- a step at t = c from the background (1, with an optional bright halo
  ``H exp(-(t - c) / halo_width)`` outside) into the capsule;
- inside, ``interior - (interior - level) exp(-(depth / width)^shape)``: a
  stretched exponential, which is a dark silhouette (level = interior), an
  exponential rim darkening (shape 1) and a uniform band (large shape);
- or, without a step, a dark Gaussian band centred at c (a membrane's
  mid-surface), with a step of the interior level there.

The line spread is one of a Gaussian (sd), a defocus disk (radius) or an Airy
pattern (radius of its first dark ring), each with a fitted size. Every
hypothesis (profile x PSF) is fitted by variable projection (the levels are
linear; the halo's, the rim's and the band's amplitudes held >= 0: a bright rim
just inside the step or a dark halo just outside it would mimic a shifted step).
Whether there is a step at all is decided first (the interior's level against
the background's); among the hypotheses of that kind the one with the lowest
Akaike criterion is kept: the extra parameters of a richer profile (a halo, a
rim) must earn their keep, or they trade off against a shifted step (a dark
silhouette under a Gaussian PSF was otherwise fitted as a narrow disk with a
halo and a rim, its step 2.7 px out).

What the mean profile can tell: a rim (or a halo) whose decay length is well
below the blur looks, at the spatial frequencies the blur lets through, like a
shift of the step by its darkened (or brightened) area over the step's height.
The two separate only at frequencies ~ step / area, so a rim decaying faster
than about half the blur's sd is not told from a shifted step, and the step's
position is then uncertain by up to that area / height (~0.8 w px for the
default levels). The stretched-exponential family with widths >= 1 px is
what this estimator can resolve; a narrower rim ends up in the step. A
free-form interior is not identifiable at all at this noise: with a piecewise
linear interior on 1 px knots, the step of a 150 px capsule's mean profile
wandered +-1.5 px within the noise, the knots next to it making a ramp of the
step. Without a step, the PSF's size and a Gaussian band's width are one for a
Gaussian PSF (nearly so for a disk): the band's centre is found, its blur not (the
interface line's centre, which needs it, is then found with the blur free: `interface.fit_line_profile`).

Pixel convention: x right, y down, pixel centres at integers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: fine grid of the 1D model, px
GRID = 0.25
#: sizes (px) allowed for each PSF: Gaussian sd, disk radius, Airy first dark ring
PSF_SIZES = {"gaussian": (0.4, 4.0), "disk": (0.8, 8.0), "airy": (0.8, 6.0)}
#: codes of the compiled model (`_edge_profile_kernel`)
PSF_CODES = {"gaussian": 0, "disk": 1, "airy": 2}
HYPOTHESIS_CODES = {"halo rim": 0, "rim": 1, "halo": 2, "dark": 3, "band": 4}
#: forward-difference step of the Jacobian (px for the step, else in log units)
DIFFERENCE = 1e-4
#: iterations allowed per hypothesis: the right one converges in ~10; a wrong one wandering along a
#: degenerate direction is not worth more (it loses on AIC anyway)
MAX_EVALUATIONS = 60
#: the starting size of each PSF from a Gaussian sd of the same spread
PSF_FROM_SD = {"gaussian": 1.0, "disk": 2.0, "airy": 2.4}
#: nonlinear parameters of each hypothesis (after the step's offset and the PSF's size) with bounds, px
HYPOTHESES = {
    "halo rim": (("halo_width", 1.0, 20.0), ("width", 1.0, 30.0), ("shape", 1.0, 100.0)),
    "rim": (("width", 1.0, 30.0), ("shape", 1.0, 100.0)),
    "halo": (("halo_width", 1.0, 20.0),),
    "dark": (),
    "band": (("band_width", 0.5, 10.0),),
}
#: the columns (see `_edge_profile_kernel`) whose coefficients are >= 0: a halo is bright, a rim and a band are dark
#: (a bright rim just inside the step, or a dark halo just outside, would mimic a shifted step)
SIGNED = {"halo rim": (1, 3), "rim": (2,), "halo": (1,), "dark": (), "band": (2,)}
#: an interior that differs from the background by less than this fraction is no step (`_has_step`); the
#: capsules' interiors differ by 10-20%, a membrane's band has none
NO_STEP = 0.03
#: where to start the nonlinear parameters
STARTS = {"halo_width": 3.0, "width": 4.0, "shape": 2.0, "band_width": 2.0}


@dataclass(frozen=True)
class EdgeProfile:
    """The estimated edge profile.

    Attributes
    ----------
    hypothesis : str
        A key of `HYPOTHESES`.
    psf : str
        'gaussian', 'disk' or 'airy'.
    psf_size : float
        px (sd, radius, radius of the first dark ring).
    step : float
        Offset of the outline (the step, or the band's centre) from the profile's origin, px (+ outward).
    parameters : dict
        The hypothesis's nonlinear parameters, px.
    levels : tuple of float
        Its linear coefficients (background, halo or interior, ...).
    aic : float
        Akaike criterion of the fit.
    offsets, measured : ndarray of shape (K,)
        The mean profile fitted: offsets (px, + outward) and normalised levels.
    """

    hypothesis: str
    psf: str
    psf_size: float
    step: float
    parameters: dict
    levels: tuple
    aic: float
    offsets: np.ndarray
    measured: np.ndarray

    @property
    def blur(self):
        """sd (px) of the Gaussian blur whose edge (with the pixel's width) best matches the PSF's edge.

        Not the line spread's own sd: an Airy pattern's far rings add to that, not to the edge's steepness.
        """
        from scipy.optimize import minimize_scalar
        from scipy.special import ndtr

        spread = line_spread(self.psf, self.psf_size)
        x = (np.arange(spread.size) - spread.size // 2 + 0.5) * GRID
        edge = np.cumsum(spread)
        fit = minimize_scalar(lambda sd: np.sum((ndtr(x / sd) - edge) ** 2), bounds=(0.3, 10.0), method="bounded")
        return math.sqrt(max(fit.x**2 - 1.0 / 12.0, 0.0))

    def step_scene(self):
        """The scene of a step hypothesis relative to the background, before the blur and the pixel.

        Returns
        -------
        dict
            ``halo``, ``halo_width``, ``interior``, ``rim``, ``width``, ``shape`` (levels relative to the
            background, lengths px): the scene is ``1 + halo exp(-t / halo_width)`` at t px outside the step
            and ``interior - rim exp(-(d / width)^shape)`` at d px inside it; a part the hypothesis lacks has
            amplitude 0. None for the 'band' hypothesis, which has no step.
        """
        if self.hypothesis == "band":
            return None
        levels = np.asarray(self.levels) / self.levels[0]
        parameters = {"halo_width": 1.0, "width": 1.0, "shape": 1.0,
                      **{name: float(value) for name, value in self.parameters.items()}}
        halo = "halo" in self.hypothesis
        rim = "rim" in self.hypothesis
        return dict(halo=float(levels[1]) if halo else 0.0, interior=float(levels[1 + halo]),
                    rim=float(levels[2 + halo]) if rim else 0.0, **parameters)

    def image(self, offsets):
        """The model profile (blurred, pixel-integrated, not presmoothed) at ``offsets`` (px)."""
        columns = _columns(self.hypothesis, self.psf, self.psf_size, self.parameters,
                           np.asarray(offsets, float) - self.step)
        return np.asarray(self.levels) @ columns


def estimate_band(offsets, profile, psf, size, start_step=0.0):
    """Fit the dark band without a step ('band') to a mean profile across the outline under a known PSF.

    Without a step the band's width and the PSF's size are one (`estimate_profile`); a PSF measured
    elsewhere (the interface line's step: `line_shape.fit_line_shape`) separates them.

    Parameters
    ----------
    offsets, profile : ndarray of shape (K,)
        As `estimate_profile`'s.
    psf : str
        A key of `PSF_SIZES`.
    size : float
        The PSF's size, px (held).
    start_step : float
        Start of the band's centre, px.

    Returns
    -------
    EdgeProfile
    """
    offsets, profile = np.asarray(offsets, float), np.asarray(profile, float)
    fit = _fit(offsets, profile, "band", psf, dict(STARTS, step=start_step, size=size), held_size=True)
    return _best(offsets, [fit], ("band",))


def estimate_profile(offsets, profile, start_step=0.0, start_sd=1.5):
    """Fit every hypothesis and PSF to a mean profile across the outline and keep the best by AIC.

    Parameters
    ----------
    offsets : ndarray of shape (K,)
        Evenly spaced offsets along the outward normal, px.
    profile : ndarray of shape (K,)
        Mean normalised profile there.
    start_step : float
        Start of the step's offset, px.
    start_sd : float
        Start of the blur, as a Gaussian sd, px.

    Returns
    -------
    EdgeProfile
    """
    offsets, profile = np.asarray(offsets, float), np.asarray(profile, float)
    fits = [_fit(offsets, profile, "halo rim", psf, dict(STARTS, step=start_step, size=start_sd * PSF_FROM_SD[psf]))
            for psf in PSF_SIZES]
    # first whether there is a step at all: the richest step fit's interior against the background
    aic = _aic(offsets, fits)
    best = int(np.argmin(aic))
    if not _has_step(fits[best][0].package(fits[best][1].x, 0.0)):
        fits += [_fit(offsets, profile, "band", psf, dict(STARTS, step=start_step, size=start_sd * PSF_FROM_SD[psf]))
                 for psf in PSF_SIZES]
        return _best(offsets, fits, ("band",))
    # the simpler step hypotheses are nested in 'halo rim' (their amplitudes held at 0 or their shape fixed):
    # their chi-square is no lower, their AIC lower by at most twice the parameters they lack, so they are
    # fitted (from where 'halo rim' ended) only for a PSF whose 'halo rim' could still win then
    for k, (problem, fit) in enumerate(list(fits)):
        if aic[k] - 2.0 * (problem.count - 4) <= aic.min():
            step, size, parameters = problem._unpack(fit.x)
            start = dict(STARTS, **parameters, step=step, size=size)
            fits += [_fit(offsets, profile, hypothesis, problem.psf, start) for hypothesis in ("rim", "halo", "dark")]
    return _best(offsets, fits, ("halo rim", "rim", "halo", "dark"))


def _best(offsets, fits, hypotheses):
    """The estimate of the fit with the lowest AIC among those of ``hypotheses``."""
    aic = _aic(offsets, fits)
    best = min((k for k, (problem, _) in enumerate(fits) if problem.hypothesis in hypotheses), key=lambda k: aic[k])
    problem, fit = fits[best]
    return problem.package(fit.x, float(aic[best]))


def _fit(offsets, profile, hypothesis, psf, start, held_size=False):
    """(problem, least-squares result) of one hypothesis and PSF from ``start`` (px; keys as in `STARTS`), the
    PSF's size held at its start where ``held_size``."""
    from scipy.optimize import least_squares

    problem = _Problem(offsets, profile, hypothesis, psf)
    names = [name for name, _, _ in HYPOTHESES[hypothesis]]
    first = [start["step"], math.log(start["size"])] + [math.log(start[name]) for name in names]
    low, high = problem.bounds()
    if held_size:  # a box too narrow to move in (the trust region needs one)
        low[1], high[1] = first[1] - 1e-7, first[1] + 1e-7
    fit = least_squares(problem.residual, np.clip(first, low + 1e-9, high - 1e-9), jac=problem.jacobian,
                        bounds=(low, high), xtol=1e-4, max_nfev=MAX_EVALUATIONS)
    return problem, fit


def _aic(offsets, fits):
    """Akaike criterion of each fit, the noise taken from the best one.

    Residuals of neighbouring offsets are correlated (the profile is interpolated between pixels): one
    independent value is counted per px.
    """
    spacing = float(np.mean(np.diff(offsets)))
    chi2 = np.array([2.0 * fit.cost * spacing for _, fit in fits])
    noise = max(chi2.min() / max(offsets.size * spacing - 9.0, 1.0), 1e-300)
    return chi2 / noise + 2.0 * np.array([problem.count for problem, _ in fits])


def _has_step(estimate):
    """Whether the interior's level differs from the background's: a step into the capsule.

    Without one the profile is a dark band (a membrane's mid-surface) whose centre is the outline; a
    uniform band narrower than the blur at a step of no height looks just like it, and a band of no depth
    at a step just like a silhouette, so the step decides which (on the richest step fit), not the fits'
    residuals.
    """
    # the columns: background, [halo], interior, ... (see `_edge_profile_kernel`)
    background, interior = estimate.levels[0], estimate.levels[2 if "halo" in estimate.hypothesis else 1]
    return abs(interior - background) >= NO_STEP * abs(background)


class _Problem:
    """One hypothesis and PSF fitted to a profile: residuals of the nonlinear parameters (levels projected out)."""

    def __init__(self, offsets, profile, hypothesis, psf):
        self.offsets, self.profile, self.hypothesis, self.psf = offsets, profile, hypothesis, psf
        self.names = [name for name, _, _ in HYPOTHESES[hypothesis]]
        linear = {"dark": 2, "halo": 3, "rim": 3, "halo rim": 4, "band": 3}[hypothesis]
        self.count = 2 + len(self.names) + linear
        self.signed = np.isin(np.arange(4), SIGNED[hypothesis])

    def bounds(self):
        size_low, size_high = PSF_SIZES[self.psf]
        low = [self.offsets[0] / 2, math.log(size_low)] + [math.log(lo) for _, lo, _ in HYPOTHESES[self.hypothesis]]
        high = [self.offsets[-1] / 2, math.log(size_high)] + [math.log(hi) for _, _, hi in
                                                              HYPOTHESES[self.hypothesis]]
        return np.array(low), np.array(high)

    def _unpack(self, p):
        return float(p[0]), math.exp(p[1]), dict(zip(self.names, np.exp(p[2:])))

    def _batch(self, batch):
        from ._edge_profile_kernel import residuals

        return residuals(np.atleast_2d(batch), HYPOTHESIS_CODES[self.hypothesis], PSF_CODES[self.psf], self.signed,
                         self.offsets, self.profile, GRID, _pixel(), *_airy_line_spread())

    def residual(self, p):
        return self._batch(p)[0]

    def jacobian(self, p):
        """Forward differences of `residual`, all in one compiled call."""
        batch = np.tile(p, (p.size + 1, 1))
        batch[1:] += DIFFERENCE * np.eye(p.size)
        values = self._batch(batch)
        return ((values[1:] - values[0]) / DIFFERENCE).T

    def package(self, p, aic):
        from ._edge_profile_kernel import signed_levels

        step, size, parameters = self._unpack(p)
        columns = _columns(self.hypothesis, self.psf, size, parameters, self.offsets - step)
        levels = signed_levels(columns, self.profile, self.signed)
        return EdgeProfile(self.hypothesis, self.psf, size, step, parameters, tuple(map(float, levels)), aic,
                           self.offsets, self.profile)


def _columns(hypothesis, psf, size, parameters, at):
    """The hypothesis's columns (see `_edge_profile_kernel`) blurred and read at ``at`` (px from the step)."""
    from ._edge_profile_kernel import blurred_columns

    values = np.array([parameters[name] for name, _, _ in HYPOTHESES[hypothesis]], float)
    return blurred_columns(HYPOTHESIS_CODES[hypothesis], PSF_CODES[psf], float(size), values,
                           np.asarray(at, float), GRID, _pixel(), *_airy_line_spread())


def line_spread(psf, size):
    """The PSF's line spread convolved with the pixel's width (1 px), on the fine grid, unit sum.

    Parameters
    ----------
    psf : {'gaussian', 'disk', 'airy'}
    size : float
        Gaussian sd, disk radius or radius of the Airy pattern's first dark ring, px.

    Returns
    -------
    ndarray of shape (2 n + 1,)
        Centred on the middle sample; spacing `GRID`.
    """
    from ._edge_profile_kernel import line_spread as compiled

    return compiled(PSF_CODES[psf], float(size), GRID, _pixel(), *_airy_line_spread())


#: tables computed once: the pixel's weights, the Airy pattern's line spread
_TABLES = {}


def _pixel():
    """The pixel's width (a 1 px box) on the fine grid: each node's weight is its hat function's overlap."""
    if "pixel" in _TABLES:
        return _TABLES["pixel"]
    reach = int(math.ceil(0.5 / GRID))
    node = np.arange(-reach, reach + 1) * GRID

    def covered(x):  # integral of the unit hat of half-width GRID from -inf to x, over GRID
        u = np.clip(x / GRID, -1.0, 1.0)
        return np.where(u < 0, 0.5 * (1.0 + u) ** 2, 1.0 - 0.5 * (1.0 - u) ** 2)

    weights = covered(0.5 - node) - covered(-0.5 - node)
    _TABLES["pixel"] = weights / weights.sum()
    return _TABLES["pixel"]


def _airy_line_spread():
    """The line spread of an Airy pattern with its first dark ring at 1, on [0, its reach] (unnormalised)."""
    from ._edge_profile_kernel import REACH

    if "table" not in _TABLES:
        from scipy.special import j1

        first_zero = 3.8317059702075125
        step = 0.005
        x = np.arange(0.0, REACH[2] + step / 2, step)
        radius = np.hypot(x[:, None], x[None, :]) * first_zero
        safe = np.where(radius == 0, 1.0, radius)
        intensity = np.where(radius == 0, 1.0, (2.0 * j1(safe) / safe) ** 2)
        intensity[np.hypot(x[:, None], x[None, :]) > REACH[2]] = 0.0
        weights = np.full(x.size, 2.0)
        weights[0] = 1.0
        _TABLES["table"] = (x, intensity @ weights)
    return _TABLES["table"]
