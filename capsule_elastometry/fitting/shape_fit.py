"""Stage 2 of `capsule-fit`: least-squares fit of the solver's outline to extracted contours.

One image (`fit_shape`) or several images of the same capsule at different
interface tensions with shared moduli (`fit_joint`). The fit coordinates are

* ``q = log(sigma_1 / Y_2D)`` (the solver's dimensionless load of the first image;
  image i has load ``(sigma_i / sigma_1) e^q``);
* under gravity with sigma free, per image ``log(sigma_i / sigma_i,start)`` (each image
  keeps its own sigma, measured by its own meniscus; q stays the first image's load);
* for shells with a free bending modulus ``log(E_B / (Y_2D R0^2))`` (shared: the
  same capsule keeps its rest radius);
* with gamma free ``g = gamma / sigma_1`` (linear, bounded below by 0: gamma = 0 is
  a physical value, not an asymptote). Not gamma / Y_2D: where one image does not
  separate them, the valley of the cost runs at nearly constant gamma towards
  Y_2D -> 0, a straight line in (q, g) but a curve the trust region crawls along in
  (q, gamma / Y_2D);
* per image the axis position ``axis_x`` (px), the interface offset
  ``interface_y`` (px, where the axis meets the interface line) and the rest
  radius R0 in px (the image scale). The interface tilt stays at the extracted value.

The residuals are the signed orthogonal distances in px of every extracted
point to its image's model outline (`outline_model.ImageModel`). Jacobian
columns of the moduli are forward differences, each one warm-started solve per
image; the geometric columns are analytic.

Standard errors: the extracted points are 0.5 px apart and share noise through
the blur, so treating them as independent made the reported errors ~2.2x too
small (scatter over 10 noise seeds of a rendered shell). The residual variance is
therefore multiplied by the residuals' integrated autocorrelation time (~5 for
blur 1.5 px), measured on the fit's own residuals (`correlation_time`) without the
pattern of the interface tilt, which the fit holds at its extracted value: its
extraction error (~3e-4 rad) leaves a misfit as large as the edge noise that
inflated the errors of a third of the images by 1.5-7.7x (`_edge_noise`).

The extractor's systematic error is not in the standard errors: its calibrated
displacement modes (`fitting.systematic`) are propagated through the final
Jacobian into `ShapeFit.systematic` and `ShapeFit.systematic_covariance`.

Everywhere in parameter space the fit ends, or says why not (docs/fit_statistics.md
sections 2 and 12): it starts from the best-fitting of stage 1's moduli and a scan over
gamma (gamma free), and a fit that goes astray is fitted again from the best of a scan
over E_B (`BENDING_STARTS`); log E_B is bounded below where the rim
radius is `RIM_FLOOR_PX` (a fit ending there says E_B is not resolved); evaluations
(`EVALUATIONS_PER_PARAMETER`) and wall time (`TIME_PER_IMAGE_S`) are budgeted, and a fit
stopped by either says what its last Jacobian makes of the moduli there; every converged
fit is restarted from either side along its least determined direction, and what that
found is part of the result (`ShapeFit.minimum_check`).

Identifiability is reported, not hidden: a free modulus whose relative standard
error exceeds `UNDETERMINED` or a near-singular Jacobian (column-scaled condition
number above `NEAR_SINGULAR`) adds a warning that says what would fix it; a
rank-deficient Jacobian makes the fit a failure (no unique answer, no error bars).
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from . import systematic as extractor_systematic
from .gravity import Gravity
from .outline_model import ImageModel

__all__ = ["ShapeFit", "fit_shape", "fit_joint", "correlation_time", "cramer_rao_covariance"]

#: relative forward-difference step of the log moduli (absolute step of gamma / Y_2D)
MODULUS_STEP = 1e-5
#: residual (px) returned for every point when the solver fails at a trial point
FAILED_RESIDUAL = 1e3
#: a fit whose last `STALL_EVALUATIONS` trial points, all within `STALL_STEP` (fit coordinates, inf-norm) of the
#: best point, found no lower cost has converged there: its steps are below a tenth of the Jacobian's
#: difference step, which cannot resolve the cost's shape below them, and the cost scatters there with the
#: solves' warm starts (~1e-9 of itself). Without this least_squares shrinks its trust region ~10 times more
#: to its xtol of 1e-10, a solve each (~20% of a fit with gamma given)
STALL_STEP, STALL_EVALUATIONS = 0.1 * MODULUS_STEP, 3

#: least-squares evaluations allowed per fitted parameter (a thick shell started from the cap theory's
#: E_B, a factor ~10 low, needs ~80 for its 6 parameters)
EVALUATIONS_PER_PARAMETER = 30
#: the log moduli stay within this of their starting values (a factor e^2.5 ~ 12)
MODULUS_REACH = 2.5
#: a free modulus with relative standard error above this is "not determined"
UNDETERMINED = 0.5
#: column-scaled condition number of the Jacobian above which it counts as near-singular
NEAR_SINGULAR = 1e6
#: residual correlation time (points) above which the residuals count as systematic: edge
#: noise correlated by the blur gives ~5 (0.5 px spacing, blur 1.2-1.5 px), a wrong model 40-75
SYSTEMATIC_RESIDUALS = 20.0
#: systematic edge bias (px, outward) whose effect on the parameters is reported: the
#: extractor's measured bias is below ~0.02 px (issue 4), and docs/fit_statistics.md section 6 warns
#: that with gamma free such a bias can move Y_2D by several percent
EDGE_BIAS = 0.01
#: highest harmonic of the edge-bias patterns (`bias_patterns`)
BIAS_HARMONICS = 12
#: gamma / sigma tried as starting points when gamma is free (the best residual wins)
GAMMA_STARTS = (0.0, 0.2, 0.5, 1.0, 2.0)
#: E_B / (Y_2D R0^2) tried as starting points when the fit from stage 1's goes astray (`_suspect`), over the
#: paper's range (the best residual wins): stage 1's rim curvature can be far off (a thick shell's wide rim read as 8.6e-5 for a true 0.094,
#: from which the fit walked to its floor with Y_2D 3x too large; from 1e-2 it finds the truth)
BENDING_STARTS = (1e-4, 1e-3, 1e-2, 1e-1)
#: fits that end on a log-modulus bound are restarted there, at most this often
RESTARTS = 3
#: a converged fit whose last Gauss-Newton step would move it by more than this many standard errors
#: stopped short and is restarted (at a minimum the step is ~1e-5 of them and less)
STOPPED_SHORT = 0.1
#: shift of the log moduli for the second restart of a fit that stopped short
RESTART_SHIFT = 0.05
#: E_B / (Y_2D R0^2) is kept above the value at which eq. EBkappa1 puts the rim radius at this many px in
#: every image: a sharper rim than that is not resolved (the blur is ~1 px), and the solves grow costly
#: (a kappa_s R0 of ~800 takes 2 s, ~1000 fails after 17 s); a membrane fitted as a shell walked there
#: for minutes
RIM_FLOOR_PX = 0.5
#: a fit whose log E_B ends within this of the floor is on it
AT_FLOOR = 1e-3
#: the minimum check restarts a converged fit from this many standard errors either side of its end along
#: the least determined direction (`_weakest_direction`)
CHECK_STEP = 3.0
#: restarts that end within this many residual variances of the fit's cost reached the same minimum
SAME_COST = 0.1
#: tolerances of those restarts: the cost is ~N/2 residual variances (N ~ 10^3), so an ftol of 1e-6 stops
#: them within ~1e-3 variances of their minimum, far inside SAME_COST (the fit itself uses 1e-10)
CHECK_TOLERANCE = 1e-6
#: Gauss-Newton steps with the minimum's Jacobian that a restart of the minimum check tries first (`_chord_restart`)
CHORD_STEPS = 2
#: wall time (s) per image a fit may take before it stops, saying so: over the grid of docs/fit_statistics.md
#: section 12 the median fit took 1.2 s (gamma given) and 3.8 s (gamma free), 12 of 112 more than 30 s, and
#: the 4 stopped by it wandered where the data do not determine E_B
TIME_PER_IMAGE_S = 60.0

#: how the moduli are named in messages
LABELS = {"young_modulus": "Y_2D", "reduced_bending": "E_B", "surface_tension": "gamma",
          "interface_tension": "sigma"}


def _label(name: str) -> str:
    """How a parameter is named in messages: its label, with the image's suffix in a joint fit ('sigma[1]')."""
    base, bracket, suffix = name.partition("[")
    return LABELS[base] + bracket + suffix


_MESSAGES = {
    -1: "improper input to least_squares",
    -2: "the time budget was exceeded",
    0: "the maximum number of function evaluations was exceeded",
    1: "gtol termination condition is satisfied",
    2: "ftol termination condition is satisfied",
    3: "xtol termination condition is satisfied",
    4: "both ftol and xtol termination conditions are satisfied",
    5: f"converged: no lower cost within {STALL_STEP:g} (log moduli, px) of the fit",
    -3: "a solve of the shape equations failed next to the fit's point, while its Jacobian was evaluated",
}


@dataclass(frozen=True)
class ShapeFit:
    """Result of the full shape fit (stage 2) of one image or of several jointly.

    Parameters are named in ``names`` with units in ``units``: 'young_modulus'
    (Y_2D, in the unit of sigma), 'reduced_bending' (free shells only,
    E_B / (Y_2D R0^2)), 'surface_tension' (gamma free only, unit of sigma), then
    per image 'axis_x', 'interface_y', 'rest_radius' (px; suffixed '[i]' in a
    joint fit). On failure ``success`` is False, ``message`` says why, and values
    and errors are NaN.

    Attributes
    ----------
    success : bool
    message : str
    model : str
    names, units : tuple of str
    values, stderr : ndarray of shape (P,)
    covariance, correlation : ndarray of shape (P, P)
    rank : int
        Numerical rank of the Jacobian.
    condition_number : float
        Condition number of the Jacobian with unit-norm columns (independent of
        the parameters' units).
    residual_rms_px : float
        Over all images.
    iterations, jacobian_evaluations : int
    gamma : float
        The given gamma, or the fitted one.
    reduced_bending : float
        E_B / (Y_2D R0^2): fitted, given, or 0 for membranes. (The fit has no
        length scale in m; `fitting.report` gives E_B in N m with a pixel size.)
    law, mooney_rivlin_psi : str, float
        The stretching law of the model shapes.
    sigmas : tuple of float
    solutions : tuple
        Per image the solved shape at the fitted moduli (dimensionless: R0 = Y_2D = 1).
    residuals : tuple of ndarray
        Per image the signed distances (px) of its extracted points.
    model_outlines : tuple of (ndarray, ndarray)
        Per image the fitted outline (x, y) in px.
    edge_bias_shift : ndarray of shape (P,)
        Largest change of every value (linearised) under the smooth edge-bias
        patterns of `bias_patterns` at `EDGE_BIAS` px: a sensitivity to any smooth
        bias (the extractor's calibrated one is ``systematic``).
    systematic : ndarray of shape (P,)
        The extractor's systematic error of every value (`fitting.systematic`: its
        calibrated displacement modes through the Jacobian, in quadrature), in the
        value's unit; zero for outlines read from contour files.
    systematic_covariance : ndarray of shape (P, P)
        Its covariance (``systematic`` is the square root of the diagonal).
    systematic_modes : tuple of dict
        Per image the amplitude (px) of each mode of `fitting.systematic.MODES` used.
    warnings : tuple of str
    bending_at_floor : bool
        Whether E_B ended on its floor, where the rim radius is `RIM_FLOOR_PX`: E_B is
        then not resolved, an upper bound.
    minimum_check : str
        What restarts from either side of the end found (`_checked_minimum`).
    """

    success: bool
    message: str
    model: str
    names: tuple = ()
    units: tuple = ()
    values: np.ndarray = field(default_factory=lambda: np.zeros(0))
    stderr: np.ndarray = field(default_factory=lambda: np.zeros(0))
    covariance: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    correlation: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    rank: int = 0
    condition_number: float = math.nan
    residual_rms_px: float = math.nan
    iterations: int = 0
    jacobian_evaluations: int = 0
    gamma: float = math.nan
    reduced_bending: float = math.nan
    law: str = "hooke"
    mooney_rivlin_psi: float = 1.0
    sigmas: tuple = ()
    solutions: tuple = ()
    residuals: tuple = ()
    model_outlines: tuple = ()
    edge_bias_shift: np.ndarray = field(default_factory=lambda: np.zeros(0))
    systematic: np.ndarray = field(default_factory=lambda: np.zeros(0))
    systematic_covariance: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    systematic_modes: tuple = ()
    warnings: tuple = ()
    bending_at_floor: bool = False
    minimum_check: str = ""

    def __bool__(self) -> bool:
        return self.success

    def value(self, name: str) -> float:
        """Fitted value of parameter ``name`` (NaN if absent or not converged)."""
        return float(self.values[self.names.index(name)]) if name in self.names else math.nan

    def error(self, name: str) -> float:
        """Standard error of parameter ``name`` (NaN if absent)."""
        return float(self.stderr[self.names.index(name)]) if name in self.names else math.nan

    def systematic_error(self, name: str) -> float:
        """The extractor's systematic error of parameter ``name`` (NaN if absent)."""
        return float(self.systematic[self.names.index(name)]) if name in self.names else math.nan

    def total_error(self, name: str) -> float:
        """Standard error and systematic error of parameter ``name`` in quadrature (NaN if absent)."""
        return math.hypot(self.error(name), self.systematic_error(name))

    def fitted(self, name: str) -> bool:
        """Whether ``name`` was a free parameter."""
        return name in self.names

    @property
    def young_modulus(self) -> float:
        return self.value("young_modulus")

    @property
    def bending(self) -> float:
        """Deprecated name of `reduced_bending` (E_B / (Y_2D R0^2), not a modulus in N m)."""
        _warn_renamed("ShapeFit.bending", "ShapeFit.reduced_bending")
        return self.reduced_bending

    @property
    def bending_modulus(self) -> float:
        """Deprecated: the fitted E_B / (Y_2D R0^2), now ``value('reduced_bending')``."""
        _warn_renamed("ShapeFit.bending_modulus", "ShapeFit.value('reduced_bending')")
        return self.value("reduced_bending")

    @property
    def surface_tension(self) -> float:
        return self.value("surface_tension")

    @property
    def solution(self):
        """The first image's solved shape (None on failure)."""
        return self.solutions[0] if self.solutions else None


# -------------------------------------------------------------------------- validation


def _warn_renamed(old: str, new: str) -> None:
    warnings.warn(f"{old} is deprecated and will be removed in the next release; use {new}", DeprecationWarning,
                  stacklevel=3)


def _renamed_keyword(reduced_bending, deprecated: dict):
    """``reduced_bending``, or the value of its deprecated keyword ``bending`` (with a warning)."""
    unknown = set(deprecated) - {"bending"}
    if unknown:
        raise TypeError(f"unexpected keyword argument {sorted(unknown)[0]!r}")
    if "bending" not in deprecated:
        return reduced_bending
    _warn_renamed("the keyword bending=", "reduced_bending=")
    return deprecated["bending"]


def _positive(value, name):
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"`{name}` must be a positive finite number, got {value!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"`{name}` must be a positive finite number, got {value!r}")
    return value


def _non_negative(value, name):
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"`{name}` must be a finite number >= 0, got {value!r}") from None
    if not (math.isfinite(value) and value >= 0):
        raise ValueError(f"`{name}` must be a finite number >= 0, got {value!r}")
    return value


def _validate_contour(contour_result, name):
    if not getattr(contour_result, "success", False):
        raise ValueError(f"`{name}` must be a successful ContourResult, got "
                         f"{getattr(contour_result, 'message', contour_result)!r}")
    x, y = contour_result.outline_x, contour_result.outline_y
    if x is None or y is None or len(x) < 10 or len(x) != len(y) or not np.all(np.isfinite(x) & np.isfinite(y)):
        raise ValueError(f"`{name}` must carry a finite outline of >= 10 points")
    geometry = (contour_result.axis_x, contour_result.interface_y, contour_result.interface_tilt,
                getattr(contour_result.profile, "rest_radius", math.nan))
    if not all(math.isfinite(float(g)) for g in geometry):
        raise ValueError(f"`{name}` must carry a finite axis, interface line and rest radius")


def _validate_free_sigma(contours, gravity):
    """A free sigma needs gravity and a traced meniscus in every contour: its shape measures that image's sigma."""
    if gravity is None:
        raise ValueError("`sigma_free` needs `gravity`: the meniscus measures sigma only under gravity")
    lacking = [index for index, contour in enumerate(contours) if getattr(contour, "meniscus", None) is None]
    if lacking:
        which = "the contour" if len(contours) == 1 else f"contour {lacking[0]}"
        raise ValueError(f"`sigma_free` needs a traced meniscus in every contour (its shape measures sigma), and "
                         f"{which} has none")


def _material(law, psi, poisson) -> dict:
    """The stretching law as `ShapeParameters` takes it (ValueError for a law or nu it does not admit)."""
    from capsule_elastometry.shape.laws import LAWS

    if law not in LAWS:
        raise ValueError(f"`law` must be one of {', '.join(LAWS)}, got {law!r}")
    LAWS[law].check(poisson, psi)
    return {"law": law, "mooney_rivlin_psi": float(psi)}


def _validate(contours, sigmas, gamma, model, poisson, bending):
    if model not in ("shell", "membrane"):
        raise ValueError(f"`model` must be 'shell' or 'membrane', got {model!r}")
    if len(contours) == 0 or len(contours) != len(sigmas):
        raise ValueError(f"`sigmas` must give one sigma per contour ({len(contours)} contours, "
                         f"{len(sigmas)} sigmas)")
    sigmas = tuple(_positive(s, "sigma") for s in sigmas)
    gamma = None if gamma is None else _non_negative(gamma, "gamma")
    poisson = float(poisson)
    if not (math.isfinite(poisson) and -1 < poisson < 1):
        raise ValueError(f"`poisson` must be in (-1, 1), got {poisson!r}")
    if bending is not None:
        if model != "shell":
            raise ValueError("`reduced_bending` applies to shells, not to membranes")
        bending = _positive(bending, "reduced_bending")
    name = "contour_result" if len(contours) == 1 else "contours"
    for contour in contours:
        _validate_contour(contour, name)
    return sigmas, gamma, poisson, bending


# -------------------------------------------------------------------------- coordinates


@dataclass(frozen=True)
class _Layout:
    """Which moduli are free and where they sit in the fit vector."""

    shell: bool
    free_bending: bool
    free_gamma: bool
    images: int
    free_sigma: bool = False  # one free sigma per image

    @property
    def free_sigmas(self) -> int:
        """How many sigmas are free: one per image with sigma free, else none."""
        return self.images if self.free_sigma else 0

    @property
    def moduli(self) -> int:
        return 1 + self.free_bending + self.free_gamma + self.free_sigmas

    @property
    def gamma_index(self) -> int:
        """Where gamma / sigma_1 sits (when free)."""
        return 1 + self.free_bending

    def sigma_index(self, image=0) -> int:
        """Where ln(sigma_i / sigma_i,start) of image ``image`` sits (when free)."""
        return 1 + self.free_bending + self.free_gamma + image

    @property
    def size(self) -> int:
        return self.moduli + 3 * self.images

    def suffixes(self):
        """The suffix of each image's parameter names: none for one image, '[i]' in a joint fit."""
        return [""] if self.images == 1 else [f"[{i}]" for i in range(self.images)]

    def names(self):
        names = (["young_modulus"] + ["reduced_bending"] * self.free_bending + ["surface_tension"] * self.free_gamma
                 + [f"interface_tension{suffix}" for suffix in self.suffixes()[:self.free_sigmas]])
        for suffix in self.suffixes():
            names += [f"axis_x{suffix}", f"interface_y{suffix}", f"rest_radius{suffix}"]
        return tuple(names)

    def units(self):
        units = (["unit of sigma"] + ["E_B/(Y_2D R0^2)"] * self.free_bending + ["unit of sigma"] * self.free_gamma
                 + ["unit of sigma"] * self.free_sigmas)
        return tuple(units + ["px"] * (3 * self.images))


class _OutOfTime(Exception):
    """Raised by an evaluation of `_JointProblem` after its deadline."""


class _JacobianFailed(Exception):
    """Raised by `_JointProblem.jacobian` when a solve at the point or at a stepped modulus fails."""


class _Stalled(Exception):
    """Raised by an evaluation of `_JointProblem` when the fit has converged at its best point (`STALL_STEP`)."""


class _JointProblem:
    """Residuals and Jacobian of the fit of one or more images with shared moduli (under gravity, if given)."""

    def __init__(self, contours, sigmas, gamma, bending, layout, model, poisson, settings, material, gravity=None):
        self.layout = layout
        self.gravity = gravity
        self.ratios = np.array(sigmas) / sigmas[0]
        self.sigma_ref = sigmas[0]
        self.gamma, self.bending = gamma, bending
        self.images = [ImageModel(contour, model, poisson, settings, material) for contour in contours]
        if gravity is not None:  # the model meniscus is then part of the model: the traced one is data too
            for image, contour in zip(self.images, contours):
                image.use_meniscus(contour)
        self.mode_amplitudes = [extractor_systematic.mode_amplitudes(c.appearance, c.profile.rest_radius, c.source)
                                for c in contours]
        self.geometry = np.array([[c.axis_x, c.interface_y, c.profile.rest_radius] for c in contours], dtype=float)
        self.deadline = math.inf  # time.monotonic() after which an evaluation raises `_OutOfTime`
        self.best = (math.inf, None)  # (cost, fit vector) of the best evaluation
        self.stalled = 0  # trial points since the best one, all near it and none lower (`STALL_STEP`)
        self.in_least_squares = False  # only a least-squares run ends on a stall (`_Stalled`)
        self.evaluations = self.jacobians = 0  # residual and Jacobian evaluations since `restart`
        self.last_jacobian = None  # (fit vector, Jacobian, residuals) of the last Jacobian evaluated

    def origin(self, young, bending, gamma):
        """Fit coordinates of the starting point (the fit works in offsets to it)."""
        moduli = [math.log(self.sigma_ref / young)]
        if self.layout.free_bending:
            moduli.append(math.log(bending))
        if self.layout.free_gamma:
            moduli.append(gamma / self.sigma_ref)
        moduli += [0.0] * self.layout.free_sigmas
        return np.concatenate([moduli, self.geometry.ravel()])

    def loads(self, x):
        """sigma_i / Y_2D of every image at the fit vector x: (sigma_i / sigma_1) e^q, the ratio of the sigmas
        moved by the free sigmas' offsets in a joint fit with sigma free."""
        layout = self.layout
        loads = self.ratios * math.exp(float(x[0]))
        if layout.free_sigma and layout.images > 1:
            offsets = np.asarray(x[layout.sigma_index():layout.sigma_index(layout.images)], dtype=float)
            loads = loads * np.exp(offsets - offsets[0])
        return loads

    def moduli(self, x):
        """(sigma_i / Y_2D per image, E_B/(Y R0^2), gamma/Y, Y_2D) from the fit vector."""
        layout, q = self.layout, float(x[0])
        bending = math.exp(float(x[1])) if layout.free_bending else (self.bending or 0.0)
        gamma = float(x[layout.gamma_index]) * self.sigma_ref if layout.free_gamma else self.gamma
        sigma = self.sigma_ref * math.exp(float(x[layout.sigma_index()])) if layout.free_sigma else self.sigma_ref
        return self.loads(x), bending, gamma * math.exp(q) / sigma, sigma * math.exp(-q)

    def placement(self, x, image):
        axis_x, interface_y, scale = (float(v) for v in x[self.layout.moduli + 3 * image:][:3])
        return (axis_x, interface_y), scale

    def solve(self, image, moduli, scale=None):
        """The model shape of an image at `moduli`; under gravity it depends on R0 (``scale``, px) and Y_2D too."""
        loads, bending, gamma_ratio, young = moduli
        weight = None if self.gravity is None else self.gravity.solver_fields(scale, young)
        return self.images[image].solve(loads[image], gamma_ratio, bending, weight)

    def image_distances(self, x, image, moduli=None, solve_scale=None):
        """Distances of an image's points to its model; ``solve_scale`` (px) the R0 of the solve, if not x's."""
        centre, scale = self.placement(x, image)
        solution = self.solve(image, self.moduli(x) if moduli is None else moduli,
                              scale if solve_scale is None else solve_scale)
        if solution is None:
            return None
        return self.images[image].distances(solution, centre, scale)

    def image_meniscus(self, x, image, moduli=None, solve_scale=None):
        """`ImageModel.meniscus_heights` of an image's traced meniscus at x, or None (the solve failed)."""
        centre, scale = self.placement(x, image)
        solution = self.solve(image, self.moduli(x) if moduli is None else moduli,
                              scale if solve_scale is None else solve_scale)
        return None if solution is None else self.images[image].meniscus_heights(solution, centre, scale)

    def _check_time(self):
        if time.monotonic() > self.deadline:
            raise _OutOfTime

    def residual_parts(self, x):
        """The residuals in row order: per image its outline's, then its meniscus' (if it has one)."""
        parts = []
        for image, model in enumerate(self.images):
            distances = self.image_distances(x, image)
            parts.append(np.full(model.size, FAILED_RESIDUAL) if distances is None else distances[0])
            if model.meniscus_size:
                heights = self.image_meniscus(x, image)
                parts.append(np.full(model.meniscus_size, FAILED_RESIDUAL) if heights is None else heights[0])
        return parts

    def restart(self):
        """Forget the best point and the counts: a new least-squares run begins (`in_least_squares`)."""
        self.best, self.stalled, self.evaluations, self.jacobians = (math.inf, None), 0, 0, 0
        self.in_least_squares = True

    def residuals(self, x):
        self._check_time()
        residuals = np.concatenate(self.residual_parts(x))
        self.evaluations += 1
        cost = 0.5 * float(residuals @ residuals)
        best_cost, best_x = self.best
        if cost < best_cost:
            self.best, self.stalled = (cost, np.array(x, dtype=float)), 0
        elif self.in_least_squares and np.max(np.abs(np.asarray(x) - best_x)) <= STALL_STEP:
            self.stalled += 1
            jacobian_x = None if self.last_jacobian is None else self.last_jacobian[0]
            if self.stalled >= STALL_EVALUATIONS and jacobian_x is not None and np.array_equal(jacobian_x, best_x):
                raise _Stalled
        return residuals

    def outline_parts(self, parts):
        """The outlines' parts of a sequence of parts in row order (`residual_parts`), without the menisci's."""
        kinds = [flag for model in self.images for flag in ([True, False] if model.meniscus_size else [True])]
        return [part for part, outline in zip(parts, kinds) if outline]

    def outline_rows(self, blocks):
        """Per-image blocks of outline rows stacked in row order, with zero rows for the meniscus points."""
        stacked = []
        for block, model in zip(blocks, self.images):
            stacked.append(block)
            if model.meniscus_size:
                stacked.append(np.zeros((model.meniscus_size,) + block.shape[1:]))
        return np.concatenate(stacked)

    def _stepped_moduli(self, x, column):
        stepped = np.array(x, dtype=float)
        stepped[column] += MODULUS_STEP
        return self.moduli(stepped)

    def jacobian(self, x):
        self._check_time()
        self.jacobians += 1
        layout = self.layout
        rows = sum(model.rows for model in self.images)
        jacobian = np.zeros((rows, layout.size))
        row, bases = 0, []
        for image, model in enumerate(self.images):
            pieces = [(self.image_distances, slice(row, row + model.size), model.geometric_columns)]
            if model.meniscus_size:
                pieces.append((self.image_meniscus, slice(row + model.size, row + model.rows),
                               lambda heights, centre, scale: heights[1:]))
            for evaluate, block, geometric in pieces:
                base = self._fill_columns(jacobian, block, x, image, evaluate, geometric)
                if base is None:  # not a zero Jacobian, which reads as "the data determine nothing here"
                    raise _JacobianFailed
                bases.append(base)
            row += model.rows
        self.last_jacobian = (np.array(x, dtype=float), jacobian, np.concatenate(bases))
        return jacobian

    def _fill_columns(self, jacobian, block, x, image, evaluate, geometric):
        """One block of rows of the Jacobian (an image's outline or meniscus); its residuals, None if a solve fails.

        The moduli columns are forward differences; the geometric ones analytic; under
        gravity the R0 column adds the shape's change with R0 (the hydrostatic groups
        grow as R0^2), a forward difference too.
        """
        base = evaluate(x, image)
        if base is None:
            return None
        centre, scale = self.placement(x, image)
        for column in range(self.layout.moduli):
            stepped = evaluate(x, image, self._stepped_moduli(x, column))
            if stepped is None:
                return None
            jacobian[block, column] = (stepped[0] - base[0]) / MODULUS_STEP
        first = self.layout.moduli + 3 * image
        jacobian[block, first:first + 3] = np.column_stack(geometric(base, centre, scale))
        if self.gravity is not None:
            stepped = evaluate(x, image, solve_scale=scale * (1.0 + MODULUS_STEP))
            if stepped is None:
                return None
            jacobian[block, first + 2] += (stepped[0] - base[0]) / (scale * MODULUS_STEP)
        return base[0]


# -------------------------------------------------------------------------- statistics


def correlation_time(residuals, max_lag=100):
    """Integrated autocorrelation time of residuals in outline order (1 for white noise).

    tau = 1 + 2 sum_k rho_k, summed until the autocorrelation first drops to 0:
    neighbouring edge points share noise through the blur, so the residuals hold
    about n / tau independent samples.

    Parameters
    ----------
    residuals : ndarray of shape (N,)
    max_lag : int

    Returns
    -------
    float
    """
    centred = residuals - residuals.mean()
    variance = float(centred @ centred)
    tau = 1.0
    for lag in range(1, min(max_lag, residuals.size - 1)):
        rho = float(centred[:-lag] @ centred[lag:]) / variance
        if rho <= 0.0:
            break
        tau += 2.0 * rho
    return tau


def _tilt_columns(problem, x, parts):
    """Derivatives of the distances by the interface tilt of each image, one column per image.

    The fit holds the tilt at its extracted value. Turning the model about the
    axis-interface point c by dt moves an outline point m by dt (c_y - m_y, m_x - c_x)
    (the map of `outline_model`), so the distance changes by -n . dm at the foot point.

    Parameters
    ----------
    problem : _JointProblem
    x : ndarray of shape (P,)
        The fit vector.
    parts : sequence of tuple
        Per image `signed_distances` at ``x`` (distances, normals, foot points).

    Returns
    -------
    ndarray of shape (N, images)
        Zero on the rows of the other images, and on the meniscus' rows (the tilt is held for them too,
        its pattern there left out).
    """
    sizes = [part[0].size for part in parts]
    columns = np.zeros((sum(sizes), len(parts)))
    row = 0
    for image, (_, nx, ny, foot_x, foot_y) in enumerate(parts):
        (axis_x, interface_y), _ = problem.placement(x, image)
        columns[row:row + sizes[image], image] = nx * (foot_y - interface_y) - ny * (foot_x - axis_x)
        row += sizes[image]
    return problem.outline_rows(np.split(columns, np.cumsum(sizes)[:-1]))


def _edge_noise(jacobian, residual_parts, held):
    """The residuals without their components along the fitted and the held patterns, per image.

    A parameter held at an extracted value (the interface tilt) that is off by its
    extraction error leaves its pattern in the residuals: a misfit, not edge noise.
    The extracted tilt scatters by ~3e-4 rad, which turns the outline by ~0.05 px,
    as much as the edge noise, and correlated over the whole outline
    (docs/fit_statistics.md section 4).
    """
    residuals = np.concatenate(residual_parts)
    basis = np.column_stack([jacobian, held])
    noise = residuals - basis @ np.linalg.lstsq(basis, residuals, rcond=None)[0]
    return np.split(noise, np.cumsum([part.size for part in residual_parts])[:-1])


def _uncertainty(jacobian, residual_parts, parameters, held=None):
    """Covariance in fit coordinates, rank and column-scaled condition number from the SVD of J.

    The residual variance is inflated by the residuals' correlation time (per
    image, weighted by its number of points), since correlated edge points carry
    less information than their number suggests. Both are measured on the edge
    noise: the residuals without the patterns of the columns ``held``
    (ndarray (N, H), parameters held fixed, `_edge_noise`), if given.
    """
    norms = np.linalg.norm(jacobian, axis=0)
    norms = np.where(norms > 0, norms, 1.0)
    scaled = jacobian / norms
    _, singular, vt = np.linalg.svd(scaled, full_matrices=False)
    tolerance = singular[0] * max(jacobian.shape) * np.finfo(float).eps
    rank = int(np.sum(singular > tolerance))
    condition = float(singular[0] / singular[-1]) if singular[-1] > 0 else math.inf
    held_count = 0 if held is None else held.shape[1]
    if held is not None:
        residual_parts = _edge_noise(jacobian, residual_parts, held)
    residuals = np.concatenate(residual_parts)
    dof = max(residuals.size - parameters - held_count, 1)
    tau = sum(part.size * correlation_time(part) for part in residual_parts) / residuals.size
    variance = float(residuals @ residuals) / dof * tau
    if rank < parameters:
        return np.full((parameters,) * 2, np.nan), rank, condition
    inverse = 1.0 / singular**2
    covariance = (vt.T * inverse) @ vt * variance / np.outer(norms, norms)
    return covariance, rank, condition


# -------------------------------------------------------------------------- starting values


def _stage_one(contour, sigma, gamma, poisson):
    """(Y_2D, E_B/(Y R0^2)) from the solver-table estimates, NaN where none."""
    from .estimates import estimate_moduli

    estimate = estimate_moduli(contour, sigma, gamma=gamma, poisson=poisson)
    young = estimate.young_modulus.value if estimate.success and estimate.young_modulus else math.nan
    bending = estimate.reduced_bending.value if estimate.success and estimate.reduced_bending else math.nan
    return young, bending


def _starting_moduli(contours, sigmas, gamma, model, start, poisson):
    """(Y_2D in the unit of sigma, E_B / (Y R0^2), gamma) to start from."""
    if start is not None:
        young, bending, start_gamma = (tuple(start) + (None, None))[:3]
        young = _positive(young, "start[0] (Y_2D)")
        bending = _positive(bending, "start[1] (E_B / (Y R0^2))") if model == "shell" else 0.0
        if start_gamma is not None:
            start_gamma = _non_negative(start_gamma, "start[2] (gamma)")
        elif gamma is None:
            start_gamma = GAMMA_STARTS[1] * sigmas[0]
        else:
            start_gamma = gamma
        return young, bending, start_gamma
    estimates = np.array([_stage_one(c, s, gamma, poisson) for c, s in zip(contours, sigmas)])
    youngs = estimates[:, 0][np.isfinite(estimates[:, 0]) & (estimates[:, 0] > 0)]
    young = float(np.median(youngs)) if youngs.size else sigmas[0]  # neutral guess: sigma / Y = 1
    bendings = estimates[:, 1][np.isfinite(estimates[:, 1]) & (estimates[:, 1] > 0)]
    bending = min(float(np.median(bendings)), 0.1) if bendings.size else 1e-3
    return young, (bending if model == "shell" else 0.0), gamma


# -------------------------------------------------------------------------- the fit


def fit_shape(contour_result, sigma, gamma=None, model="shell", start=None, poisson=0.5, settings=None,
              reduced_bending=None, law="hooke", mooney_rivlin_psi=1.0, gravity=None, sigma_free=False,
              **deprecated) -> ShapeFit:
    """Fit the solver's outline to one extracted contour (stage 2).

    Parameters
    ----------
    contour_result : ContourResult
        A successful extraction: its outline (px, x right, y down), axis, interface
        line and rest radius give the data and the geometric starting values.
    sigma : float
        Interface tension, > 0; Y_2D and gamma come out in the same unit.
    gamma : float, optional
        Capsule-liquid surface tension, >= 0, same unit as ``sigma``; None: fitted.
    model : {'shell', 'membrane'}
    start : tuple (young_modulus, reduced_bending[, gamma]), optional
        Starting Y_2D (unit of sigma), E_B / (Y_2D R0^2) (ignored for membranes) and
        gamma; by default the stage-1 estimates (`estimate_moduli`).
    poisson : float
        2D Poisson ratio, fixed.
    settings : SolverSettings, optional
    reduced_bending : float, optional
        Fixed E_B / (Y_2D R0^2) of a shell (for example from a known thickness);
        None: fitted. (``bending=`` is its deprecated name.)
    law : str
        Stretching law of the model shapes (`shape.laws.LAWS`); Y_2D is its
        small-strain 2D Young's modulus.
    mooney_rivlin_psi : float
        The Mooney-Rivlin fraction psi (law 'mooney-rivlin').
    gravity : fitting.gravity.Gravity, optional
        Fit with gravity: the model shapes carry the hydrostatic pressures and the
        meniscus, and depend on R0 in m (px x its pixel size) and on Y_2D itself;
        ``sigma`` must then be in N/m. The extracted outline's z = 0 (the
        ``interface_y`` parameter) is the far-field interface. The contour's traced
        meniscus (`ContourResult.meniscus`), if any, is data too: its heights above
        the model's meniscus are residuals (px) next to the outline's distances.
    sigma_free : bool
        Under gravity: fit sigma too, as 'interface_tension' (``sigma`` is then its
        starting value). The meniscus' shape, through its capillary length, is what
        determines it, so the contour needs a traced meniscus.

    Returns
    -------
    ShapeFit
        ``success`` False with a message (and NaN values) if the solver or the
        least squares did not converge.

    Raises
    ------
    ValueError
        On a bad argument, naming it.
    """
    return fit_joint([contour_result], [sigma], gamma=gamma, model=model, start=start, poisson=poisson,
                     settings=settings, reduced_bending=_renamed_keyword(reduced_bending, deprecated), law=law,
                     mooney_rivlin_psi=mooney_rivlin_psi, gravity=gravity, sigma_free=sigma_free)


def fit_joint(contours, sigmas, gamma=None, model="shell", start=None, poisson=0.5, settings=None,
              reduced_bending=None, law="hooke", mooney_rivlin_psi=1.0, gravity=None, sigma_free=False,
              **deprecated) -> ShapeFit:
    """Fit several images of one capsule at different interface tensions with shared moduli.

    Y_2D, E_B / (Y_2D R0^2) and gamma are shared; each image keeps its own axis,
    interface offset, R0 in px and sigma. Different sigmas separate Y_2D from gamma,
    which one image determines only weakly together.

    Parameters
    ----------
    contours : sequence of ContourResult
    sigmas : sequence of float
        The interface tension of each image, > 0, one unit for all (with ``sigma_free``
        the starting values).
    gamma, model, start, poisson, settings, reduced_bending, law, mooney_rivlin_psi, gravity
        As in `fit_shape` (under gravity one pixel size for all images).
    sigma_free : bool
        Under gravity: fit each image's sigma too, as 'interface_tension[i]'
        ('interface_tension' for one image), each measured by its image's traced
        meniscus, which every contour then needs.

    Returns
    -------
    ShapeFit

    Raises
    ------
    ValueError
        On a bad argument, naming it.
    """
    contours = list(contours)
    bending = _renamed_keyword(reduced_bending, deprecated)
    sigmas, gamma, poisson, bending = _validate(contours, list(sigmas), gamma, model, poisson, bending)
    material = _material(law, mooney_rivlin_psi, poisson)
    if gravity is not None and not isinstance(gravity, Gravity):
        raise ValueError(f"`gravity` must be a fitting.gravity.Gravity or None, got {gravity!r}")
    if sigma_free:
        _validate_free_sigma(contours, gravity)
    layout = _Layout(shell=model == "shell", free_bending=model == "shell" and bending is None,
                     free_gamma=gamma is None, images=len(contours), free_sigma=bool(sigma_free))
    common = {"model": model, "names": layout.names(), "units": layout.units(), "sigmas": sigmas, **material}
    problem = _JointProblem(contours, sigmas, gamma, bending, layout, model, poisson, settings, material, gravity)
    origin = _best_start(problem, contours, sigmas, gamma, model, start, poisson)
    if origin is None:
        return _failure("the solver did not converge at the starting moduli", **common,
                        gamma=math.nan if gamma is None else gamma)
    problem.deadline = time.monotonic() + TIME_PER_IMAGE_S * layout.images
    fit = _fit_from(problem, origin, layout)
    if layout.free_bending and _suspect(fit, layout):
        fit = _lower(fit, _bending_multistart(problem, contours, sigmas, gamma, poisson, origin, layout))
    fit, notes = _confirmed_minimum(problem, fit, layout)
    fit, check = _checked_minimum(problem, fit)
    return _package(fit, problem, layout, common, notes, check)


def _fit_from(problem, origin, layout):
    """`_least_squares` from ``origin``, gone on from its end while it ends on its reach or out of evaluations."""
    fit = _least_squares(problem, origin)
    for _ in range(RESTARTS):
        if not (_on_bound(fit, layout) and fit.status > 0 or fit.status == 0):
            break
        # the reach around the start is a guard against wild solver inputs, not a prior: a fit that
        # ends on it moves its window and goes on; one that used up its evaluations crawling along
        # a valley goes on from its end with a fresh trust region
        fit = _least_squares(problem, fit.x.copy())
    return fit


def _suspect(fit, layout) -> bool:
    """Whether a fit from stage 1's start may have gone astray: not converged, on its reach or on the E_B floor.

    Stage 1 reads E_B from the rim, which can be far off (a thick shell's wide rim read
    as 8.6e-5 for a true 0.094), and from a start that far the fit can walk to the
    floor; a fit that converges in the interior was not led astray that way. Not converged
    includes a solve failing inside the Jacobian (status -3), not a minimum either: from a
    rim radius read as 5.5 px for a true 33 px (grid point 3 under read noise, gamma free)
    the fit walked to Y_2D 0.15 of the truth and stopped there.
    """
    return fit.status <= 0 or _on_bound(fit, layout) or _at_floor(fit)


def _bending_multistart(problem, contours, sigmas, gamma, poisson, origin, layout):
    """The fit from the best-fitting start among `BENDING_STARTS` (Y_2D from the height at each), or None.

    gamma starts where ``origin`` has it (the gamma given, or stage 1's scan).
    """
    start_gamma = gamma if gamma is not None else float(origin[layout.gamma_index]) * problem.sigma_ref
    variants = [trial for bending in BENDING_STARTS
                for trial in _height_starts(contours, sigmas, start_gamma, bending, poisson)]
    try:
        best = _cheapest(problem, variants, gamma)
    except _OutOfTime:  # the first fit used the time budget up
        return None
    if best is None:
        return None
    young, bending, trial_gamma = best
    return _fit_from(problem, problem.origin(young, bending, trial_gamma if gamma is None else 0.0), layout)


def _lower(fit, other):
    """Of two fits, the converged one with the lower cost (``fit`` if ``other`` is None or no better)."""
    if other is None or other.status <= 0:
        return fit
    return other if fit.status <= 0 or other.cost < fit.cost else fit


def _stopped_short(fit) -> float:
    """How far a full Gauss-Newton step from the fit's end would move it, in standard errors (0 at a minimum).

    The step's cost reduction is (1/2) |J step|^2; a step of k standard errors
    reduces the cost by (1/2) k^2 times the residual variance. A log E_B on its
    floor is held there: the step may not cross it.
    """
    jacobian = np.delete(fit.jac, 1, axis=1) if _at_floor(fit) else fit.jac
    step = np.linalg.lstsq(jacobian, fit.fun, rcond=None)[0]
    predicted = jacobian @ step
    variance = float(fit.fun @ fit.fun) / max(fit.fun.size - fit.x.size, 1)
    return math.sqrt(float(predicted @ predicted) / max(variance, 1e-300))


def _confirmed_minimum(problem, fit, layout):
    """The fit, checked to end at a minimum: else restarted, and the lowest cost kept.

    A converged fit whose last Jacobian still promises a step of more than
    `STOPPED_SHORT` standard errors stopped short (its trust region shrank on
    steps that did not pay): it is restarted from its end, then from its end
    with the log moduli moved by `RESTART_SHIFT`. Returns the fit and its
    notes: a warning if it still stops short.
    """
    if fit.status <= 0:
        return fit, ()
    best, short = fit, _stopped_short(fit)
    for shift in (0.0, RESTART_SHIFT):
        if short <= STOPPED_SHORT:
            return best, ()
        origin = best.x.copy()
        origin[:1 + layout.free_bending] += shift
        trial = _least_squares(problem, origin)
        if trial.status > 0 and trial.cost < best.cost:
            best, short = trial, _stopped_short(trial)
    if short <= STOPPED_SHORT:
        return best, ()
    return best, (f"the fit may have stopped short of the minimum: after two restarts its last step still "
                  f"points {short:.2g} standard errors on",)


def _weakest_direction(fit):
    """One standard error along the least determined combination of the parameters, in fit coordinates.

    The principal axis of the largest eigenvalue of the correlation matrix (independent of the
    parameters' units), scaled so that it spans one standard deviation of that combination.
    """
    covariance, rank, _ = _uncertainty(fit.jac, (fit.fun,), fit.x.size)
    if rank < fit.x.size:
        return None
    deviation = np.sqrt(np.diag(covariance))
    eigenvalues, eigenvectors = np.linalg.eigh(covariance / np.outer(deviation, deviation))
    return deviation * eigenvectors[:, -1] * math.sqrt(eigenvalues[-1])


def _checked_minimum(problem, fit):
    """The fit, checked to be a minimum by restarts from `CHECK_STEP` standard errors either side of it.

    The restarts go along `_weakest_direction`, where a valley can hide a second minimum.
    A restart that ends lower by more than `SAME_COST` residual variances replaces the
    fit; one that does not converge (the time budget, or a region where the solver fails)
    is said to. Returns the fit and a sentence saying what the restarts found (empty if
    the fit did not converge or its Jacobian is rank deficient).
    """
    step = _weakest_direction(fit) if fit.status > 0 else None
    if step is None:
        return fit, ""
    variance = float(fit.fun @ fit.fun) / max(fit.fun.size - fit.x.size, 1)
    best, differences = fit, []
    for sign in (1.0, -1.0):
        start = fit.x + sign * CHECK_STEP * step
        trial = _chord_restart(problem, fit, start, variance) or _least_squares(problem, start, CHECK_TOLERANCE)
        # a restart stranded where the solver fails (an image of FAILED_RESIDUAL) has not converged
        converged = trial.status > 0 and not np.any(trial.fun == FAILED_RESIDUAL)
        differences.append((trial.cost - fit.cost) / variance if converged else math.nan)
        if converged and trial.cost < best.cost - SAME_COST * variance:
            best = trial
    found = ", ".join("did not converge" if math.isnan(d) else f"{d:+.2g}" for d in differences)
    lead = (f"restarts from {CHECK_STEP:g} standard errors either side along the least determined direction ended "
            f"at cost differences of {found} residual variances")
    if best is not fit:
        return best, lead + "; the fit goes on from the lower one"
    same = all(abs(d) <= SAME_COST for d in differences)
    return fit, lead + (": the same minimum" if same else ": none lower, so the fit's is the lowest minimum found")


def _chord_restart(problem, fit, start, variance):
    """A restart from ``start`` by Gauss-Newton steps with the fit's own Jacobian (a chord method), if it is enough.

    From a few standard errors away the outline is still linear in the parameters
    to a good approximation, so one or two steps with the Jacobian of the minimum
    return to it, at one solve each, where a full restart (`_least_squares`) takes
    ~5 evaluations and as many Jacobians. Returns the end (status 1) if its cost is
    within `SAME_COST` residual variances of the fit's; else None, and the caller
    restarts fully: the chord steps found a lower point or did not get back.
    """
    from scipy.optimize import OptimizeResult

    x = np.array(start, dtype=float)
    try:
        for _ in range(CHORD_STEPS + 1):
            if not _within_bounds(x, fit, problem.layout):
                return None
            residuals = problem.residuals(x)
            if np.any(residuals == FAILED_RESIDUAL):
                return None
            cost = 0.5 * float(residuals @ residuals)
            if abs(cost - fit.cost) <= SAME_COST * variance:
                return OptimizeResult(x=x, cost=cost, status=1, fun=residuals)
            x = x - np.linalg.lstsq(fit.jac, residuals, rcond=None)[0]
    except _OutOfTime:
        return None
    return None


def _bounds(layout, origin, floor):
    """(lower, upper) of the fit coordinates: the log moduli within `MODULUS_REACH` of ``origin``, log E_B
    above ``floor`` (None: no floor), gamma >= 0; the rest free."""
    lower, upper = origin - np.inf, origin + np.inf
    logs = slice(0, 1 + layout.free_bending)
    lower[logs] = origin[logs] - MODULUS_REACH
    upper[logs] = origin[logs] + MODULUS_REACH
    if floor is not None:
        lower[1] = max(lower[1], floor)
    if layout.free_gamma:
        lower[layout.gamma_index] = 0.0
    return lower, upper


def _within_bounds(x, fit, layout) -> bool:
    """Whether fit coordinates ``x`` lie within the bounds (`_bounds`) of the `_least_squares` that gave ``fit``."""
    lower, upper = _bounds(layout, fit.origin, fit.floor)
    return bool(np.all((lower <= x) & (x <= upper)))


def _on_bound(fit, layout):
    """Whether a log modulus ended on the edge of its reach around the fit's start."""
    logs = slice(0, 1 + layout.free_bending)
    return bool(np.any(np.abs(np.abs(fit.x[logs] - fit.origin[logs]) - MODULUS_REACH) < 1e-6))


def _best_start(problem, contours, sigmas, gamma, model, start, poisson):
    """Fit coordinates of the starting point with the smallest residual, or None if none solves.

    With gamma given (or an explicit ``start``) the candidate is the stage-1
    estimate (or ``start``). With gamma free, stage 1 is inverted at each gamma / sigma
    in `GAMMA_STARTS` and the candidate whose outline fits best is kept (one solve each).
    Starts at other E_B are tried only if the fit from this one goes astray
    (`_suspect`, `_bending_multistart`).
    """
    if start is not None or gamma is not None:
        trials = [_starting_moduli(contours, sigmas, gamma, model, start, poisson)]
    else:
        # E_B as fixed, else from one full stage-1 estimate; Y_2D at each starting gamma from the height alone
        _, bending, _ = _starting_moduli(contours, sigmas, GAMMA_STARTS[1] * sigmas[0], model, None, poisson)
        bending = bending if problem.bending is None else problem.bending
        trials = [trial for ratio in GAMMA_STARTS
                  for trial in _height_starts(contours, sigmas, ratio * sigmas[0], bending, poisson)]
    best = _cheapest(problem, trials, gamma)
    return None if best is None else problem.origin(*best[:2], best[2] if gamma is None else 0.0)


def _height_starts(contours, sigmas, gamma, bending, poisson):
    """[(Y_2D, E_B / (Y_2D R0^2), gamma)] with Y_2D from the heights at that gamma and E_B ([] outside the table)."""
    from .estimates import young_from_height

    youngs = [young_from_height(c, s, gamma, bending, poisson) for c, s in zip(contours, sigmas)]
    youngs = [y for y in youngs if math.isfinite(y) and y > 0]
    return [(float(np.median(youngs)), bending, gamma)] if youngs else []


def _cheapest(problem, trials, gamma):
    """The trial (Y_2D, E_B / (Y_2D R0^2), gamma) whose outline fits best (one solve each), or None if none solves."""
    best, best_cost = None, math.inf
    for young, bending, start_gamma in trials:
        residuals = problem.residuals(problem.origin(young, bending, start_gamma if gamma is None else 0.0))
        cost = math.inf if np.any(residuals == FAILED_RESIDUAL) else float(residuals @ residuals)
        if cost < best_cost:
            best, best_cost = (young, bending, start_gamma), cost
    return best


def _least_squares(problem, origin, tolerance=1e-10):
    """scipy least_squares from ``origin`` (fit coordinates); the result's ``x`` is absolute.

    ``tolerance`` is its ftol, xtol and gtol. The log moduli are bounded to `MODULUS_REACH`
    around the start and log E_B from below by `_bending_floor` (a start below it is raised to it). The result carries
    ``origin`` (the start used) and ``floor`` (None without a free E_B). An evaluation
    past the problem's deadline ends the fit with status -2 at the best point evaluated.
    """
    from scipy.optimize import OptimizeResult, least_squares

    layout = problem.layout
    origin = np.array(origin, dtype=float)
    floor = _bending_floor(problem, origin) if layout.free_bending else None
    if floor is not None:
        origin[1] = max(origin[1], floor)
    if layout.free_gamma:
        origin[layout.gamma_index] = max(origin[layout.gamma_index], 0.0)
    scale = [0.05] * layout.moduli + [0.1] * (3 * layout.images)
    lower, upper = _bounds(layout, origin, floor)
    problem.restart()
    try:
        # the fit works in offsets to the start, so that least_squares' first trust
        # region is one x_scale wide rather than as wide as the start vector
        fit = least_squares(lambda p: problem.residuals(p + origin), np.zeros(layout.size),
                            jac=lambda p: problem.jacobian(p + origin), x_scale=scale,
                            bounds=(lower - origin, upper - origin), method="trf",
                            max_nfev=max(1, int(EVALUATIONS_PER_PARAMETER * layout.size)),
                            ftol=tolerance, xtol=tolerance, gtol=tolerance)
        fit.x = fit.x + origin
    except (_OutOfTime, _JacobianFailed) as stop:
        status = -2 if isinstance(stop, _OutOfTime) else -3
        cost, x = problem.best
        fit = OptimizeResult(x=origin if x is None else x, cost=cost, status=status, nfev=problem.evaluations,
                             njev=problem.jacobians, jac=None, message=_MESSAGES[status])
    except _Stalled:
        cost, x = problem.best
        _, jacobian, residuals = problem.last_jacobian
        fit = OptimizeResult(x=x, cost=cost, fun=residuals, jac=jacobian, status=5, nfev=problem.evaluations,
                             njev=problem.jacobians, message=_MESSAGES[5])
    finally:
        problem.in_least_squares = False
    fit.origin, fit.floor = origin, floor
    return fit


def _bending_floor(problem, x):
    """The smallest log(E_B / (Y_2D R0^2)) a fit from ``x`` may reach (`RIM_FLOOR_PX`).

    Eq. EBkappa1 puts the rim radius at R0px (b / C_E)^(1/2) s^(-2/3) px at the load
    s = sigma / Y_2D; the floor is the b where it is `RIM_FLOOR_PX` in every image
    (at the loads and scales of ``x``).
    """
    from capsule_elastometry.shape.theory import MEASURED_CURVATURE_PREFACTOR

    layout = problem.layout
    loads = problem.loads(x)
    scales = np.array([problem.placement(x, image)[1] for image in range(layout.images)])
    floors = MEASURED_CURVATURE_PREFACTOR * (RIM_FLOOR_PX / scales) ** 2 * loads ** (4.0 / 3.0)
    return math.log(float(np.min(floors)))


def _at_floor(fit) -> bool:
    """Whether the fit's log E_B ended on its floor (`_bending_floor`)."""
    return fit.floor is not None and float(fit.x[1]) - fit.floor < AT_FLOOR


def _failure(message, iterations=0, jacobian_evaluations=0, **common):
    size = len(common["names"])
    nan = np.full(size, np.nan)
    return ShapeFit(success=False, message=message, values=nan, stderr=nan.copy(), systematic=nan.copy(),
                    covariance=np.full((size, size), np.nan), correlation=np.full((size, size), np.nan),
                    systematic_covariance=np.full((size, size), np.nan),
                    iterations=iterations, jacobian_evaluations=jacobian_evaluations, **common)


def _transform(x, problem):
    """Reported values and d value / d fit coordinate (Y = sigma_1 e^-q, b = e^p, gamma = g sigma_1,start,
    sigma_i = sigma_i,start e^s_i = Y load_i)."""
    layout = problem.layout
    loads, bending, gamma_ratio, young = problem.moduli(x)
    derivative = np.eye(layout.size)
    values = np.array(x, dtype=float)
    values[0] = young
    derivative[0, 0] = -young
    if layout.free_bending:
        values[1] = bending
        derivative[1, 1] = bending
    if layout.free_gamma:
        g = layout.gamma_index
        values[g] = gamma_ratio * young
        derivative[g, g] = problem.sigma_ref
    for image in range(layout.free_sigmas):
        s = layout.sigma_index(image)
        values[s] = young * loads[image]
        derivative[s, s] = values[s]
    if layout.free_sigma:
        derivative[0, layout.sigma_index()] = young  # Y_2D = sigma_1 e^-q
    return values, derivative, bending, gamma_ratio * young


def _floor_notes(fit, values):
    """The warning of a fit whose E_B ended on its floor (`RIM_FLOOR_PX`): E_B is then an upper bound."""
    if not _at_floor(fit):
        return ()
    return (f"E_B is not resolved: the fit ended on its floor E_B/(Y_2D R0^2) = {values[1]:.3g}, where the rim "
            f"radius is {RIM_FLOOR_PX} px, below what the image resolves; the outline asks for a sharper rim, so "
            f"E_B is an upper bound (fit a membrane, or take a sharper image of the rim)",)


def _stopping_notes(problem, layout):
    """What the last Jacobian of a fit that did not converge says of the parameters where it stopped.

    Its covariance there (a local Cramer-Rao bound) tells a region the data do not
    determine, where a fit may wander (`_identifiability`'s warnings, or a rank-deficient
    Jacobian), from one where every modulus is determined and the fit should have converged.
    """
    if problem.last_jacobian is None:
        return ()
    x, jacobian, residuals = problem.last_jacobian
    covariance, rank, condition = _uncertainty(jacobian, (residuals,), layout.size)
    where = "where the fit stopped, "
    if rank < layout.size:
        return (f"{where}the Jacobian is rank deficient ({rank} of {layout.size}): the data do not determine the "
                f"parameters there; {_remedy(layout)}",)
    values, derivative, _, _ = _transform(x, problem)
    stderr = np.sqrt(np.diag(derivative @ covariance @ derivative.T))
    notes = _identifiability(values, stderr, condition, layout)
    if notes:
        return tuple(where + note for note in notes)
    relative = ", ".join(f"{_label(name)} {stderr[i] / abs(values[i]):.2g}"
                         for i, name in enumerate(layout.names()[:layout.moduli]) if values[i] != 0)
    return (f"{where}the data determine every modulus (relative standard errors {relative}): a fit that does not "
            f"converge there is a fault of the fit, please report it",)


def _package(fit, problem, layout, common, notes=(), check=""):
    message = _MESSAGES.get(fit.status, fit.message)
    if fit.status == -2:
        message = f"the time budget of {TIME_PER_IMAGE_S * layout.images:.0f} s was exceeded"
    counters = {"iterations": int(fit.nfev), "jacobian_evaluations": int(fit.njev or 0)}
    values, derivative, bending, gamma = _transform(fit.x, problem)
    if layout.free_sigma:
        common = dict(common, sigmas=tuple(float(values[layout.sigma_index(i)]) for i in range(layout.images)))
    solutions = [problem.solve(i, problem.moduli(fit.x), problem.placement(fit.x, i)[1])
                 for i in range(layout.images)]
    parts = [problem.image_distances(fit.x, i) for i in range(layout.images)]
    if fit.status <= 0 or any(s is None for s in solutions) or any(p is None for p in parts):
        reason = message if fit.status <= 0 else "the solver failed at the fitted moduli"
        return _failure(f"the shape fit did not converge: {reason}", **counters, **common, gamma=gamma,
                        warnings=_stopping_notes(problem, layout))
    residuals = tuple(part[0] for part in parts)
    held = _tilt_columns(problem, fit.x, parts)
    fitted_parts = problem.residual_parts(fit.x)  # the outlines' residuals, and the menisci's under gravity
    covariance_fit, rank, condition = _uncertainty(fit.jac, fitted_parts, layout.size, held=held)
    if rank < layout.size:
        return _failure(f"no unique fit: the Jacobian is rank deficient ({rank} of {layout.size}), so some "
                        f"parameters are not determined and have no error bars; {_remedy(layout)}",
                        **counters, **common, gamma=gamma)
    covariance = derivative @ covariance_fit @ derivative.T
    stderr = np.sqrt(np.diag(covariance))
    with np.errstate(invalid="ignore", divide="ignore"):
        correlation = covariance / np.outer(stderr, stderr)
    outlines = tuple(problem.images[i].outline(solutions[i], *problem.placement(fit.x, i))
                     for i in range(layout.images))
    everything = np.concatenate(residuals)
    bias = _edge_bias_shift(fit, problem, derivative)
    systematic_covariance = _systematic_covariance(fit, problem, derivative)
    systematic = np.sqrt(np.diag(systematic_covariance))
    modes = tuple(dict(zip(extractor_systematic.MODES, map(float, a))) for a in problem.mode_amplitudes)
    noise = problem.outline_parts(_edge_noise(fit.jac, fitted_parts, held))
    warnings = (_identifiability(values, stderr, condition, layout) + _misfit(noise)
                + _bias_warnings(values, np.hypot(stderr, systematic), bias, layout) + tuple(notes)
                + _floor_notes(fit, values))
    return ShapeFit(success=True, message=message, values=values, stderr=stderr, covariance=covariance,
                    correlation=correlation, rank=rank, condition_number=condition,
                    residual_rms_px=float(np.sqrt(np.mean(everything**2))), gamma=gamma, reduced_bending=bending,
                    solutions=tuple(solutions), residuals=residuals, model_outlines=outlines,
                    edge_bias_shift=bias, systematic=systematic,
                    systematic_covariance=systematic_covariance, systematic_modes=modes, warnings=warnings,
                    bending_at_floor=_at_floor(fit), minimum_check=check, **counters, **common)


def cramer_rao_covariance(contour_result, sigma, truth, gamma_free=False, model="shell", poisson=0.5,
                          law="hooke", mooney_rivlin_psi=1.0, settings=None):
    """Covariance an efficient fit of this contour would reach at the true parameters.

    The Cramer-Rao bound of the outline model: (J^T J)^-1 times the edge noise
    variance, with J the Jacobian of the distances of the extracted points at
    the truth and the noise taken from those distances themselves, without their
    components along the Jacobian and the held tilt (their variance times their
    correlation time, as the fit's own standard errors, `_edge_noise`).
    It is the floor the fit's errors are compared with (benchmarks/fit_grid.py).

    Parameters
    ----------
    contour_result : ContourResult
    sigma : float
        Interface tension (unit of the moduli).
    truth : dict
        ``young_modulus``, ``reduced_bending`` (shells), ``surface_tension``,
        and the image geometry ``axis_x``, ``interface_y``, ``rest_radius`` (px).
    gamma_free : bool
        Whether gamma is a fitted parameter (else it is given at its true value).
    model, poisson, law, mooney_rivlin_psi, settings
        As in `fit_shape`; a shell's E_B is fitted.

    Returns
    -------
    names : tuple of str
        The fit's parameter names (`ShapeFit.names`).
    covariance : ndarray of shape (P, P)
        In the reported units (Y_2D and gamma in the unit of sigma, E_B / (Y_2D R0^2), px);
        NaN if the Jacobian at the truth is rank deficient or a solve fails.
    """
    material = _material(law, mooney_rivlin_psi, poisson)
    layout = _Layout(shell=model == "shell", free_bending=model == "shell", free_gamma=gamma_free, images=1)
    given_gamma = None if gamma_free else float(truth["surface_tension"])
    problem = _JointProblem([contour_result], [sigma], given_gamma, None, layout, model, poisson, settings, material)
    problem.geometry = np.array([[truth["axis_x"], truth["interface_y"], truth["rest_radius"]]], dtype=float)
    x = problem.origin(truth["young_modulus"], truth.get("reduced_bending", 0.0), truth["surface_tension"])
    nan = np.full((layout.size, layout.size), np.nan)
    parts = problem.image_distances(x, 0)
    if parts is None:
        return layout.names(), nan
    # the noise is what no parameter and no tilt explains: at the truth the distances also hold the
    # extractor's bias, which moves the fit rather than scattering it
    held = _tilt_columns(problem, x, (parts,))
    try:
        jacobian = problem.jacobian(x)
    except _JacobianFailed:
        return layout.names(), nan
    covariance_fit, rank, _ = _uncertainty(jacobian, (parts[0],), layout.size, held=held)
    if rank < layout.size:
        return layout.names(), nan
    _, derivative, _, _ = _transform(x, problem)
    return layout.names(), derivative @ covariance_fit @ derivative.T


def bias_patterns(problem, x):
    """Smooth edge-bias patterns, one column each of amplitude 1 px: 1, cos k phi, sin k phi, k <= `BIAS_HARMONICS`.

    phi is the polar angle of a point around the image point where the axis
    meets the interface line. An extractor's bias is smooth along the outline
    (on rendered images it wiggles by ~0.002 px with a period of ~30 degrees), and
    where Y_2D and gamma are hard to separate such a wiggle alone can move
    Y_2D by several percent (docs/fit_statistics.md section 6).
    """
    columns = []
    for image, model in enumerate(problem.images):
        (axis_x, interface_y), _ = problem.placement(x, image)
        phi = np.arctan2(interface_y - model.points_y, model.points_x - axis_x)
        harmonics = [np.ones_like(phi)]
        for k in range(1, BIAS_HARMONICS + 1):
            harmonics += [np.cos(k * phi), np.sin(k * phi)]
        columns.append(np.column_stack(harmonics))
    return problem.outline_rows(columns)


def _edge_bias_shift(fit, problem, derivative):
    """Per value, the largest linearised change over `bias_patterns` of amplitude `EDGE_BIAS` px (signed).

    The points moving out by b change the residuals by +b, which the fit absorbs
    by dp = -J^+ b.
    """
    shifts = derivative @ np.linalg.lstsq(fit.jac, -EDGE_BIAS * bias_patterns(problem, fit.x), rcond=None)[0]
    worst = np.argmax(np.abs(shifts), axis=1)
    return shifts[np.arange(shifts.shape[0]), worst]


def _systematic_covariance(fit, problem, derivative):
    """Covariance of the values under the extractor's displacement modes (`fitting.systematic`).

    A mode moves the points of every image together (one capsule, one optics), each
    image's by its own calibrated amplitude.
    """
    displacements = []
    for image, model in enumerate(problem.images):
        centre, _ = problem.placement(fit.x, image)
        patterns = extractor_systematic.mode_patterns(model.points_x, model.points_y, centre, model.tilt,
                                                      model.contact_height)
        displacements.append(patterns * problem.mode_amplitudes[image])
    return extractor_systematic.systematic_covariance(fit.jac, problem.outline_rows(displacements), derivative)


def _bias_warnings(values, total, bias, layout):
    """One warning naming the moduli that a smooth edge bias of EDGE_BIAS px moves by more than their total errors.

    ``total`` is the standard and the systematic error in quadrature: the systematic
    error covers the extractor's calibrated modes, not every smooth pattern.
    """
    moved = [f"{_label(name)} by {bias[i] / values[i]:+.2%} (total error {total[i] / abs(values[i]):.2%})"
             for i, name in enumerate(layout.names()[:layout.moduli])
             if abs(bias[i]) > total[i] and values[i] != 0]
    if not moved:
        return ()
    return (f"a smooth systematic edge bias of {EDGE_BIAS} px can move " + ", ".join(moved)
            + ": more than the total error bars, whose systematic part covers only the extractor's calibrated "
              "error modes",)


def _misfit(residuals):
    """A warning when the residuals are systematic rather than edge noise (the model does not fit).

    ``residuals`` per image, without the held tilt's pattern (`_edge_noise`): an
    extraction error of the tilt is not the model's misfit.
    """
    notes = []
    for image, part in enumerate(residuals):
        tau = correlation_time(part)
        if tau > SYSTEMATIC_RESIDUALS:
            where = "" if len(residuals) == 1 else f"image {image}: "
            notes.append(f"{where}the residuals are systematic (correlated over {tau:.0f} points, edge noise gives "
                         f"~5): the model does not describe this outline within the noise; check the model "
                         f"(shell or membrane), the interface line and the image")
    return tuple(notes)


def _remedy(layout):
    """What would determine the moduli better."""
    if layout.free_gamma:
        return ("give gamma if it is known (--gamma), or fit several images of the same capsule at different "
                "sigma jointly (one --sigma per image)")
    return "more images of the same capsule, fitted jointly, or a sharper image of the rim"


def _identifiability(values, stderr, condition, layout):
    """Plain warnings for parameters the data determine poorly (a full-rank fit), with what would fix it."""
    remedy = _remedy(layout)
    notes = []
    if condition > NEAR_SINGULAR:
        notes.append(f"the Jacobian is near-singular (condition number {condition:.2g}): the parameters are "
                     f"strongly correlated; {remedy}")
    for index, name in enumerate(layout.names()[:layout.moduli]):
        relative = stderr[index] / abs(values[index]) if values[index] != 0 else math.inf
        if not relative <= UNDETERMINED:
            notes.append(f"{_label(name)} is not determined by the data (relative standard error "
                         f"{relative:.0%} > {UNDETERMINED:.0%}); {remedy}")
    return tuple(notes)
