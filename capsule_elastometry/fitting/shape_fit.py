"""Stage 2 of `capsule-fit`: least-squares fit of the solver's outline to an extracted contour.

The free parameters are the moduli not given by the user and the geometric
nuisance parameters of the image:

* ``log(sigma / Y_2D)`` (the solver's dimensionless load);
* for shells ``log(E_B / (Y_2D R0^2))``;
* the axis position ``axis_x`` (px), the interface offset ``interface_y`` (px,
  the image point where the axis meets the interface line) and the rest radius
  R0 in px (the image scale).

gamma is given (gamma / Y_2D follows from Y_2D), nu is fixed, and the interface
tilt stays at the extracted value. The residuals are the signed orthogonal
distances (px, positive outside the model) from every extracted outline point to
the model outline: the solver's half profile r(z), in units of R0, mapped to the
image with x right, y down,

    x = axis_x + R0px (u cos t + z sin t),   y = interface_y + R0px (u sin t - z cos t),

u = +-r for the two halves and t the tilt, densely resampled (a fixed number of
points per piece along the rest arc length, so that the polyline moves smoothly
with the parameters). The Jacobian columns of the moduli are forward differences,
each one warm-started solve; the geometric columns are analytic (-n . dm/dp with n
the model normal at the nearest point).

Standard errors: the extracted points are 0.5 px apart and share noise through
the blur, so treating them as independent made the reported errors ~2.2x too
small (scatter over 10 noise seeds of a rendered shell). The residual variance is
therefore multiplied by the residuals' integrated autocorrelation time (~5 for
blur 1.5 px), measured on the fit's own residuals (`correlation_time`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["ShapeFit", "fit_shape"]

#: model points per px of rest arc length (R0px pi per half profile)
POINTS_PER_PX = 4.0
#: relative forward-difference step of the log moduli
MODULUS_STEP = 1e-5
#: residual (px) returned for every point when the solver fails at a trial point
FAILED_RESIDUAL = 1e3
MAX_EVALUATIONS = 60
#: the log moduli stay within this of their starting values (a factor e^2.5 ~ 12)
MODULUS_REACH = 2.5

_MESSAGES = {
    -1: "improper input to least_squares",
    0: "the maximum number of function evaluations was exceeded",
    1: "gtol termination condition is satisfied",
    2: "ftol termination condition is satisfied",
    3: "xtol termination condition is satisfied",
    4: "both ftol and xtol termination conditions are satisfied",
}


@dataclass(frozen=True)
class ShapeFit:
    """Result of the full shape fit (stage 2).

    Parameters are named in ``names`` with units in ``units``: 'young_modulus'
    (Y_2D, in the unit of ``sigma``), 'bending_modulus' (shells only, E_B / (Y_2D R0^2),
    dimensionless), 'axis_x', 'interface_y' and 'rest_radius' (px). On failure
    ``success`` is False, ``message`` says why, and values and errors are NaN.

    Attributes
    ----------
    success : bool
    message : str
    model : str
    names, units : tuple of str
    values, stderr : ndarray of shape (P,)
        Fitted values and their standard errors (from the Jacobian, scaled by the
        residual RMS).
    covariance, correlation : ndarray of shape (P, P)
    rank : int
        Numerical rank of the Jacobian.
    condition_number : float
        Ratio of the largest to the smallest singular value of the Jacobian in the
        fit's own coordinates (log moduli, px).
    residual_rms_px : float
    iterations : int
        Function evaluations of least_squares (each a solve).
    jacobian_evaluations : int
    solution : ShapeSolution or None
        The solved shape at the fitted moduli (dimensionless: radius 1, Y_2D 1).
    residuals : ndarray of shape (N,) or None
        Signed distances, px, of the extracted outline points.
    gamma, sigma : float
    warnings : tuple of str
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
    solution: object = None
    residuals: np.ndarray | None = None
    gamma: float = math.nan
    sigma: float = math.nan
    warnings: tuple = ()

    def __bool__(self) -> bool:
        return self.success

    def value(self, name: str) -> float:
        """Fitted value of parameter ``name`` (NaN if absent or not converged)."""
        return float(self.values[self.names.index(name)]) if name in self.names else math.nan

    def error(self, name: str) -> float:
        """Standard error of parameter ``name``."""
        return float(self.stderr[self.names.index(name)]) if name in self.names else math.nan

    @property
    def young_modulus(self) -> float:
        return self.value("young_modulus")

    @property
    def bending_modulus(self) -> float:
        return self.value("bending_modulus")


# -------------------------------------------------------------------------- validation


def _positive(value, name):
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"`{name}` must be a positive finite number, got {value!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"`{name}` must be a positive finite number, got {value!r}")
    return value


def _validate(contour_result, sigma, gamma, model, poisson):
    if model not in ("shell", "membrane"):
        raise ValueError(f"`model` must be 'shell' or 'membrane', got {model!r}")
    sigma = _positive(sigma, "sigma")
    try:
        gamma = float(gamma)
    except (TypeError, ValueError):
        raise ValueError(f"`gamma` must be a finite number >= 0, got {gamma!r}") from None
    if not (math.isfinite(gamma) and gamma >= 0):
        raise ValueError(f"`gamma` must be a finite number >= 0, got {gamma!r}")
    poisson = float(poisson)
    if not (math.isfinite(poisson) and -1 < poisson < 1):
        raise ValueError(f"`poisson` must be in (-1, 1), got {poisson!r}")
    if not getattr(contour_result, "success", False):
        raise ValueError("`contour_result` must be a successful ContourResult, got "
                         f"{getattr(contour_result, 'message', contour_result)!r}")
    x, y = contour_result.outline_x, contour_result.outline_y
    if x is None or y is None or len(x) < 10 or len(x) != len(y) or not np.all(np.isfinite(x) & np.isfinite(y)):
        raise ValueError("`contour_result` must carry a finite outline of >= 10 points")
    geometry = (contour_result.axis_x, contour_result.interface_y, contour_result.interface_tilt,
                getattr(contour_result.profile, "rest_radius", math.nan))
    if not all(math.isfinite(float(g)) for g in geometry):
        raise ValueError("`contour_result` must carry a finite axis, interface line and rest radius")
    return sigma, gamma, poisson


def _starting_moduli(contour_result, sigma, gamma, model, start, poisson):
    """(Y_2D in the unit of sigma, E_B / (Y R0^2)) to start from."""
    if start is not None:
        young, bending = (tuple(start) + (None,))[:2]
        young = _positive(young, "start[0] (Y_2D)")
        bending = _positive(bending, "start[1] (E_B / (Y R0^2))") if model == "shell" else 0.0
        return young, bending
    from capsule_elastometry.fitting.estimates import estimate_moduli

    estimate = estimate_moduli(contour_result, sigma, gamma=gamma, poisson=poisson)
    young = getattr(estimate.young_modulus, "value", math.nan) if estimate.young_modulus else math.nan
    if not (math.isfinite(young) and young > 0):
        young = sigma  # a neutral guess: sigma / Y = 1
    bending = getattr(estimate.bending_modulus, "value", math.nan) if estimate.bending_modulus else math.nan
    if model == "shell" and not (math.isfinite(bending) and bending > 0):
        bending = 1e-3
    return young, (min(bending, 0.1) if model == "shell" else 0.0)


# -------------------------------------------------------------------------- model outline


def _resample(solution, counts):
    """Half profile (r, z) in units of R0, ``counts[i]`` points on piece i (pieces split at kinks)."""
    from scipy.interpolate import CubicSpline

    contour = solution.contour
    radius = float(solution.parameters.radius)
    s, r, z = contour.s0 / radius, contour.r / radius, contour.z / radius
    breaks = np.flatnonzero(np.diff(s) <= 0) + 1
    pieces = [index for index in np.split(np.arange(s.size), breaks) if index.size >= 2]
    if counts is None:
        counts = [max(math.ceil(POINTS_PER_PX * 150.0 * (s[i[-1]] - s[i[0]])), 8) for i in pieces]
    if len(pieces) != len(counts):
        return None, None, counts
    rs, zs = [], []
    for index, count in zip(pieces, counts):
        fine = np.linspace(s[index[0]], s[index[-1]], count)
        rs.append(CubicSpline(s[index], r[index])(fine))
        zs.append(CubicSpline(s[index], z[index])(fine))
    return np.maximum(np.concatenate(rs), 0.0), np.concatenate(zs), counts


def _outline(r, z, centre, scale, tilt):
    """Closed outline (x, y) in px, counter-clockwise on screen, and the unit-R0 offsets (du, dv)."""
    u = np.concatenate([r, -r[::-1]])
    v = np.concatenate([z, z[::-1]])
    cos_t, sin_t = math.cos(tilt), math.sin(tilt)
    du, dv = u * cos_t + v * sin_t, u * sin_t - v * cos_t
    keep = np.concatenate([[True], np.hypot(np.diff(du), np.diff(dv)) > 1e-12])
    du, dv = du[keep], dv[keep]
    return centre[0] + scale * du, centre[1] + scale * dv


def _distances(points_x, points_y, model_x, model_y):
    """Signed distances (px) of points to a closed polyline, the unit normals and the foot points.

    The nearest vertex is found with a k-d tree; the point is then projected on the
    two segments that meet there and the nearer projection kept. The sign is
    positive on the outer side of a counter-clockwise (on screen) outline.
    """
    from scipy.spatial import cKDTree

    count = model_x.size
    _, nearest = cKDTree(np.column_stack([model_x, model_y])).query(np.column_stack([points_x, points_y]))
    best = None
    for first in (nearest - 1, nearest):
        a, b = first % count, (first + 1) % count
        ax, ay = model_x[a], model_y[a]
        tx, ty = model_x[b] - ax, model_y[b] - ay
        length2 = np.maximum(tx * tx + ty * ty, 1e-300)
        t = np.clip(((points_x - ax) * tx + (points_y - ay) * ty) / length2, 0.0, 1.0)
        foot_x, foot_y = ax + t * tx, ay + t * ty
        length = np.sqrt(length2)
        # counter-clockwise on screen with y down: the outward normal is (ty, -tx) / |t|
        nx, ny = ty / length, -tx / length
        signed = (points_x - foot_x) * nx + (points_y - foot_y) * ny
        gap = np.hypot(points_x - foot_x, points_y - foot_y)
        candidate = (gap, signed, nx, ny, foot_x, foot_y)
        if best is None:
            best = candidate
        else:
            better = gap < best[0]
            best = tuple(np.where(better, c, o) for c, o in zip(candidate, best))
    return best[1], best[2], best[3], best[4], best[5]


# -------------------------------------------------------------------------- the fit


class _Problem:
    """Residuals and Jacobian of the shape fit; caches the last solves (warm starts)."""

    def __init__(self, contour_result, sigma, gamma, model, poisson, settings, young, bending):
        self.points_x = np.asarray(contour_result.outline_x, dtype=float)
        self.points_y = np.asarray(contour_result.outline_y, dtype=float)
        self.tilt = float(contour_result.interface_tilt)
        self.ratio = gamma / sigma
        self.model, self.poisson, self.settings = model, poisson, settings
        self.shell = model == "shell"
        self.counts = None
        self.solution = None  # last converged solve: the warm start for the next
        self.cache = {}
        first = self._solve(math.log(sigma / young), math.log(bending) if self.shell else None, start=None)
        if first is not None:
            _, _, self.counts = _resample(first, None)
            rest_px = float(contour_result.profile.rest_radius)
            self.counts = [max(math.ceil(c * rest_px / 150.0), 8) for c in self.counts]
        self.first = first
        # the fit works in offsets to the start, so that least_squares' first trust
        # region is one x_scale wide rather than as wide as the start vector
        self.origin = np.array([math.log(sigma / young)] + ([math.log(bending)] if self.shell else [])
                               + [float(contour_result.axis_x), float(contour_result.interface_y),
                                  float(contour_result.profile.rest_radius)])

    def _solve(self, log_load, log_bending, start="last"):
        from capsule_elastometry.parameters import ShapeParameters
        from capsule_elastometry.solver import solve_shape

        key = (log_load, log_bending)
        if key in self.cache:
            return self.cache[key]
        load = math.exp(log_load)
        parameters = ShapeParameters(model=self.model, sigma=load, gamma=self.ratio * load, young=1.0,
                                     bending=math.exp(log_bending) if self.shell else 0.0,
                                     poisson=self.poisson, radius=1.0)
        solution = solve_shape(parameters, self.settings, start=self.solution if start == "last" else None)
        if not solution.success or solution.contour is None:
            solution = None
        else:
            self.solution = solution
        if len(self.cache) > 32:
            self.cache.clear()
        self.cache[key] = solution
        return solution

    def _split(self, p):
        """(log load, log bending or None, centre px, R0 px) from the offsets ``p`` to the start."""
        p = np.asarray(p, dtype=float) + self.origin
        moduli = 2 if self.shell else 1
        log_load = float(p[0])
        log_bending = float(p[1]) if self.shell else None
        axis_x, interface_y, scale = (float(v) for v in p[moduli:])
        return log_load, log_bending, (axis_x, interface_y), scale

    def _evaluate(self, solution, centre, scale):
        r, z, _ = _resample(solution, self.counts)
        if r is None:
            return None
        model_x, model_y = _outline(r, z, centre, scale, self.tilt)
        return _distances(self.points_x, self.points_y, model_x, model_y)

    def residuals(self, p):
        log_load, log_bending, centre, scale = self._split(p)
        solution = self._solve(log_load, log_bending)
        result = None if solution is None or scale <= 0 else self._evaluate(solution, centre, scale)
        if result is None:
            return np.full(self.points_x.size, FAILED_RESIDUAL)
        return result[0]

    def jacobian(self, p):
        log_load, log_bending, centre, scale = self._split(p)
        solution = self._solve(log_load, log_bending)
        if solution is None:
            return np.zeros((self.points_x.size, len(p)))
        signed, nx, ny, foot_x, foot_y = self._evaluate(solution, centre, scale)
        columns = []
        logs = [log_load] + ([log_bending] if self.shell else [])
        for i in range(len(logs)):
            stepped = list(logs)
            stepped[i] += MODULUS_STEP
            other = self._solve(stepped[0], stepped[1] if self.shell else None)
            if other is None:
                other = self._solve(stepped[0], stepped[1] if self.shell else None, start=None)
            if other is None:
                return np.zeros((self.points_x.size, len(p)))
            columns.append((self._evaluate(other, centre, scale)[0] - signed) / MODULUS_STEP)
        # the model moves by dm: the signed distance changes by -n . dm
        columns.append(-nx)
        columns.append(-ny)
        columns.append(-(nx * (foot_x - centre[0]) + ny * (foot_y - centre[1])) / scale)
        return np.column_stack(columns)


def correlation_time(residuals, max_lag=100):
    """Integrated autocorrelation time of residuals in outline order (1 for white noise).

    tau = 1 + 2 sum_k rho_k, summed until the autocorrelation first drops to 0:
    neighbouring edge points share noise through the blur, so the residuals hold
    about n / tau independent samples.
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


def _uncertainty(jacobian, residuals, parameters):
    """Covariance in fit coordinates, rank and condition number from the SVD of J.

    The residual variance is inflated by the residuals' correlation time, since
    correlated edge points carry less information than their number suggests.
    """
    _, singular, vt = np.linalg.svd(jacobian, full_matrices=False)
    tolerance = singular[0] * max(jacobian.shape) * np.finfo(float).eps
    rank = int(np.sum(singular > tolerance))
    condition = float(singular[0] / singular[-1]) if singular[-1] > 0 else math.inf
    dof = max(residuals.size - parameters, 1)
    variance = float(residuals @ residuals) / dof * correlation_time(residuals)
    inverse = np.where(singular > tolerance, 1.0 / np.maximum(singular, 1e-300) ** 2, np.inf)
    with np.errstate(invalid="ignore"):
        covariance = (vt.T * inverse) @ vt * variance if rank == parameters else np.full((parameters,) * 2, np.nan)
    return covariance, rank, condition


def fit_shape(contour_result, sigma, gamma, model="shell", start=None, poisson=0.5, settings=None) -> ShapeFit:
    """Fit the solver's outline to an extracted contour, gamma given (stage 2).

    Parameters
    ----------
    contour_result : ContourResult
        A successful extraction: its outline (px, x right, y down), axis, interface
        line and rest radius give the data and the geometric starting values.
    sigma : float
        Interface tension, > 0; Y_2D comes out in the same unit.
    gamma : float
        Capsule-liquid surface tension, >= 0, same unit as ``sigma``.
    model : {'shell', 'membrane'}
    start : tuple (young_modulus, bending_modulus), optional
        Starting Y_2D (unit of sigma) and E_B / (Y_2D R0^2) (ignored for membranes);
        by default the stage-1 estimates (`estimate_moduli`).
    poisson : float
        2D Poisson ratio, fixed.
    settings : SolverSettings, optional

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
    from scipy.optimize import least_squares

    sigma, gamma, poisson = _validate(contour_result, sigma, gamma, model, poisson)
    young, bending = _starting_moduli(contour_result, sigma, gamma, model, start, poisson)
    problem = _Problem(contour_result, sigma, gamma, model, poisson, settings, young, bending)
    names = ("young_modulus",) + (("bending_modulus",) if model == "shell" else ()) + \
        ("axis_x", "interface_y", "rest_radius")
    units = ("unit of sigma",) + (("E_B/(Y_2D R0^2)",) if model == "shell" else ()) + ("px", "px", "px")
    failed = {"model": model, "names": names, "units": units, "gamma": gamma, "sigma": sigma}
    if problem.first is None:
        return _failure("the solver did not converge at the starting moduli", **failed)
    moduli = 2 if model == "shell" else 1
    scale = [0.05] * moduli + [0.1, 0.1, 0.1]
    reach = [MODULUS_REACH] * moduli + [np.inf] * 3
    fit = least_squares(problem.residuals, np.zeros(moduli + 3), jac=problem.jacobian, x_scale=scale,
                        bounds=(-np.array(reach), np.array(reach)), method="trf", max_nfev=MAX_EVALUATIONS,
                        ftol=1e-10, xtol=1e-10, gtol=1e-10)
    return _package(fit, problem, sigma, failed)


def _failure(message, iterations=0, jacobian_evaluations=0, **common):
    size = len(common["names"])
    nan = np.full(size, np.nan)
    return ShapeFit(success=False, message=message, values=nan, stderr=nan.copy(),
                    covariance=np.full((size, size), np.nan), correlation=np.full((size, size), np.nan),
                    iterations=iterations, jacobian_evaluations=jacobian_evaluations, **common)


def _package(fit, problem, sigma, common):
    message = _MESSAGES.get(fit.status, fit.message)
    counters = {"iterations": int(fit.nfev), "jacobian_evaluations": int(fit.njev or 0)}
    log_load, log_bending, centre, scale = problem._split(fit.x)
    solution = problem._solve(log_load, log_bending)
    if fit.status <= 0 or solution is None or np.all(fit.fun == FAILED_RESIDUAL):
        reason = message if fit.status <= 0 else "the solver failed at the fitted moduli"
        return _failure(f"the shape fit did not converge: {reason}", **counters, **common)
    covariance_fit, rank, condition = _uncertainty(fit.jac, fit.fun, fit.x.size)
    young = sigma * math.exp(-log_load)
    values = [young] + ([math.exp(log_bending)] if problem.shell else []) + [centre[0], centre[1], scale]
    # d value / d fit coordinate: Y = sigma exp(-q0), b = exp(q1), geometry as is
    derivative = np.array([-young] + ([values[1]] if problem.shell else []) + [1.0, 1.0, 1.0])
    covariance = covariance_fit * np.outer(derivative, derivative)
    stderr = np.sqrt(np.diag(covariance))
    with np.errstate(invalid="ignore", divide="ignore"):
        correlation = covariance / np.outer(stderr, stderr)
    warnings = () if rank == fit.x.size else ((f"the Jacobian is rank deficient ({rank} of {fit.x.size}): "
                                               "some parameters are not determined"),)
    return ShapeFit(success=True, message=message, values=np.array(values), stderr=stderr,
                    covariance=covariance, correlation=correlation, rank=rank, condition_number=condition,
                    residual_rms_px=float(np.sqrt(np.mean(fit.fun**2))), solution=solution,
                    residuals=np.array(fit.fun), warnings=warnings, **counters, **common)
