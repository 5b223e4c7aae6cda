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
linear) and the one with the lowest Akaike criterion is kept: the extra
parameters of a richer profile (a halo, a rim) must earn their keep, or they
trade off against a shifted step.

What the mean profile can tell: a rim (or a halo) whose decay length is well
below the blur looks, at the spatial frequencies the blur lets through, like a
shift of the step by its darkened (or brightened) area over the step's height.
The two separate only at frequencies ~ step / area, so a rim decaying faster
than about half the blur's sd is not told from a shifted step, and the step's
position is then uncertain by up to that area / height (~0.8 w px for the
default levels). The stretched-exponential family with widths >= 1 px is
what this estimator can resolve; a narrower rim ends up in the step.

Pixel convention: x right, y down, pixel centres at integers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: fine grid of the 1D model, px
GRID = 0.2
#: sizes (px) allowed for each PSF: Gaussian sd, disk radius, Airy first dark ring
PSF_SIZES = {"gaussian": (0.4, 4.0), "disk": (0.8, 8.0), "airy": (0.8, 6.0)}
#: support of each line spread in units of its size (the Airy pattern truncated where its rings are ~1e-4)
PSF_REACH = {"gaussian": 5.0, "disk": 1.0, "airy": 4.5}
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
#: the columns (see `_scene_columns`) whose coefficients are >= 0: a halo is bright, a rim and a band are dark
#: (a bright rim just inside the step, or a dark halo just outside, would mimic a shifted step)
SIGNED = {"halo rim": (1, 3), "rim": (2,), "halo": (1,), "dark": (), "band": (2,)}
#: a rim whose interior differs from the background by less than this fraction has no step (`_no_step`); the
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
    """

    hypothesis: str
    psf: str
    psf_size: float
    step: float
    parameters: dict
    levels: tuple
    aic: float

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

    def image(self, offsets):
        """The model profile (blurred, pixel-integrated, not presmoothed) at ``offsets`` (px)."""
        grid, columns = _blurred_columns(self.hypothesis, self.psf, self.psf_size, self.parameters,
                                         np.asarray(offsets, float) - self.step)
        return np.asarray(self.levels) @ columns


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
    from scipy.optimize import least_squares

    offsets, profile = np.asarray(offsets, float), np.asarray(profile, float)
    fits = []
    for psf in PSF_SIZES:
        # the richest step hypothesis first: the others start where it ended
        known = dict(STARTS, step=start_step, size=start_sd * PSF_FROM_SD[psf])
        for hypothesis, names in HYPOTHESES.items():
            problem = _Problem(offsets, profile, hypothesis, psf)
            start = [known["step"], math.log(known["size"])] + [math.log(known[name]) for name, _, _ in names]
            low, high = problem.bounds()
            fit = least_squares(problem.residual, np.clip(start, low + 1e-9, high - 1e-9), bounds=(low, high),
                                diff_step=1e-3, xtol=1e-5)
            fits.append((problem, fit))
            if hypothesis == "halo rim":
                step, size, parameters = problem._unpack(fit.x)
                known.update(parameters, step=step, size=size)
    # residuals of neighbouring offsets are correlated (the profile is interpolated between pixels): count
    # one independent value per px, and take the noise from the best fit
    spacing = float(np.mean(np.diff(offsets)))
    independent = offsets.size * spacing
    chi2 = np.array([2.0 * fit.cost * spacing for _, fit in fits])
    noise = max(chi2.min() / max(independent - 9.0, 1.0), 1e-300)
    aic = chi2 / noise + 2.0 * np.array([problem.count for problem, _ in fits])
    best = int(np.argmin(aic))
    if _no_step(fits[best][0].package(fits[best][1].x, 0.0)):
        best = min((k for k, (problem, _) in enumerate(fits) if problem.hypothesis == "band"), key=lambda k: aic[k])
    problem, fit = fits[best]
    return problem.package(fit.x, float(aic[best]))


def _no_step(estimate):
    """Whether a rim fit's interior is the background's level: a dark band with no step across it.

    A uniform band narrower than the blur, starting at a step of no height, and a Gaussian band centred
    on the outline look alike; without a step there is nothing to put the outline on but the band's
    centre (a membrane's mid-surface), so the band hypothesis is taken.
    """
    if "rim" not in estimate.hypothesis:
        return False
    background, interior = estimate.levels[0], estimate.levels[-2]
    return abs(interior - background) < NO_STEP * abs(background)


def _signed_levels(columns, profile, signed):
    """Least-squares coefficients of ``columns`` (shape (n, K)) for ``profile``, those in ``signed`` >= 0.

    A signed coefficient that comes out negative is held at 0 and the rest refitted (the few columns
    make this active set exact in two passes).
    """
    active = np.ones(len(columns), bool)
    for _ in range(len(signed) + 1):
        chosen = columns[active]
        # normal equations with a tiny ridge: a column can vanish (a halo of no width)
        normal = chosen @ chosen.T
        levels = np.zeros(len(columns))
        levels[active] = np.linalg.solve(normal + 1e-12 * np.trace(normal) * np.eye(len(normal)), chosen @ profile)
        negative = [k for k in signed if active[k] and levels[k] < 0]
        if not negative:
            return levels
        active[negative] = False
    return levels


class _Problem:
    """One hypothesis and PSF fitted to a profile: residuals of the nonlinear parameters (levels projected out)."""

    def __init__(self, offsets, profile, hypothesis, psf):
        self.offsets, self.profile, self.hypothesis, self.psf = offsets, profile, hypothesis, psf
        self.names = [name for name, _, _ in HYPOTHESES[hypothesis]]
        linear = {"dark": 2, "halo": 3, "rim": 3, "halo rim": 4, "band": 3}[hypothesis]
        self.count = 2 + len(self.names) + linear

    def bounds(self):
        size_low, size_high = PSF_SIZES[self.psf]
        low = [self.offsets[0] / 2, math.log(size_low)] + [math.log(lo) for _, lo, _ in HYPOTHESES[self.hypothesis]]
        high = [self.offsets[-1] / 2, math.log(size_high)] + [math.log(hi) for _, _, hi in
                                                              HYPOTHESES[self.hypothesis]]
        return np.array(low), np.array(high)

    def _unpack(self, p):
        return float(p[0]), math.exp(p[1]), dict(zip(self.names, np.exp(p[2:])))

    def _solve(self, p):
        step, size, parameters = self._unpack(p)
        _, columns = _blurred_columns(self.hypothesis, self.psf, size, parameters, self.offsets - step)
        return _signed_levels(columns, self.profile, SIGNED[self.hypothesis]), columns

    def residual(self, p):
        levels, columns = self._solve(p)
        return levels @ columns - self.profile

    def package(self, p, aic):
        step, size, parameters = self._unpack(p)
        levels, _ = self._solve(p)
        return EdgeProfile(self.hypothesis, self.psf, size, step, parameters, tuple(map(float, levels)), aic)


def _blurred_columns(hypothesis, psf, size, parameters, at):
    """The hypothesis's scene columns (step at 0) blurred by the line spread and the pixel, read at ``at`` (px)."""
    spread = line_spread(psf, size)
    reach = spread.size // 2
    first, last = int(math.floor(np.min(at) / GRID)) - 1, int(math.ceil(np.max(at) / GRID)) + 1
    grid = np.arange(first, last + 1) * GRID
    wide = np.arange(first - reach, last + reach + 1) * GRID
    columns = _scene_columns(hypothesis, parameters, wide)
    blurred = [np.convolve(column, spread, mode="valid") for column in columns]
    return grid, np.array([np.interp(at, grid, column) for column in blurred])


def _scene_columns(hypothesis, parameters, grid):
    """Scene profiles (step at t = 0) whose combination with the levels is T(t), on the fine grid.

    Order: background outside, [halo], interior inside, [rim darkening or dark band]; the halo, the
    darkening and the band enter with coefficients >= 0 (`SIGNED`). The node at the step holds the mean
    over its cell (half of each side), so that the step sits at 0 exactly.
    """
    index = np.rint(grid / GRID)
    outside = np.where(index > 0, 1.0, np.where(index == 0, 0.5, 0.0))
    inside = 1.0 - outside
    columns = [outside]
    if "halo" in hypothesis:
        columns.append(outside * np.exp(-np.maximum(grid, 0.0) / parameters["halo_width"]))
    columns.append(inside)
    if "rim" in hypothesis:
        columns.append(-inside * np.exp(-(np.maximum(-grid, 0.0) / parameters["width"]) ** parameters["shape"]))
    elif hypothesis == "band":
        columns.append(-np.exp(-0.5 * (grid / parameters["band_width"]) ** 2))
    return columns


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
    reach = int(math.ceil(PSF_REACH[psf] * size / GRID))
    x = np.arange(-reach, reach + 1) * GRID
    if psf == "gaussian":
        spread = np.exp(-0.5 * (x / size) ** 2)
    elif psf == "disk":
        spread = np.sqrt(np.clip(size**2 - x**2, 0.0, None))
    else:
        spread = np.interp(np.abs(x) / size, *_airy_line_spread())
    spread = np.convolve(spread, _pixel())
    return spread / spread.sum()


def _pixel():
    """The pixel's width (a 1 px box) on the fine grid: each node's weight is its hat function's overlap."""
    reach = int(math.ceil(0.5 / GRID))
    node = np.arange(-reach, reach + 1) * GRID

    def covered(x):  # integral of the unit hat of half-width GRID from -inf to x, over GRID
        u = np.clip(x / GRID, -1.0, 1.0)
        return np.where(u < 0, 0.5 * (1.0 + u) ** 2, 1.0 - 0.5 * (1.0 - u) ** 2)

    weights = covered(0.5 - node) - covered(-0.5 - node)
    return weights / weights.sum()


_AIRY = {}


def _airy_line_spread():
    """The line spread of an Airy pattern with its first dark ring at 1, on [0, PSF_REACH['airy']] (unnormalised)."""
    if "table" not in _AIRY:
        from scipy.special import j1

        first_zero = 3.8317059702075125
        step = 0.005
        x = np.arange(0.0, PSF_REACH["airy"] + step / 2, step)
        radius = np.hypot(x[:, None], x[None, :]) * first_zero
        safe = np.where(radius == 0, 1.0, radius)
        intensity = np.where(radius == 0, 1.0, (2.0 * j1(safe) / safe) ** 2)
        intensity[np.hypot(x[:, None], x[None, :]) > PSF_REACH["airy"]] = 0.0
        weights = np.full(x.size, 2.0)
        weights[0] = 1.0
        _AIRY["table"] = (x, intensity @ weights)
    return _AIRY["table"]
