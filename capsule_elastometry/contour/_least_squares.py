"""Bounded least squares for the extractor's small fits (2-9 parameters, a few hundred residuals).

A Levenberg-Marquardt iteration with box bounds: parameters on a bound whose
gradient pushes them out are held there for the step (an active set), the
others take the damped Gauss-Newton step, which is then clipped to the box.
The damping (from 1e-3) multiplies the squares of the running maximum of the
Jacobian's column norms (Marquardt's scaling, as MINPACK's) and is updated by
Nielsen's rule.

The extractor runs ~20 such fits per image. scipy's ``least_squares`` spends
~0.25 ms of its own per iteration on them, more than the residuals cost, and
its reflective trust region crawls along a bound (the rim fit of a silhouette,
its width pinned at the lower bound, took ~70 iterations); here an iteration
costs a few small numpy operations.

The termination tests are ``least_squares``'s: ``ftol`` on the reduction of
the cost (on a step whose reduction was at least a quarter of the predicted),
``xtol`` on the step's length relative to the parameters', and ``gtol`` on the
largest gradient component of a free parameter, scaled as MINPACK's (the
cosine between the residual vector and a Jacobian column).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: reasons a fit ended, by status (> 0: converged)
MESSAGES = {
    0: "the maximum number of function evaluations was exceeded",
    1: "the gradient vanished within gtol",
    2: "the cost stopped decreasing within ftol",
    3: "the step fell below xtol",
}


@dataclass(frozen=True)
class LeastSquaresResult:
    """The outcome of `bounded_least_squares` (the fields of scipy's ``OptimizeResult`` the extractor reads).

    Attributes
    ----------
    x : ndarray of shape (n,)
        The parameters at the end.
    fun : ndarray of shape (m,)
        The residuals there.
    cost : float
        Half the sum of squared residuals.
    status : int
        A key of `MESSAGES`.
    nfev : int
        Residual evaluations (a forward-difference Jacobian's not counted).
    """

    x: np.ndarray
    fun: np.ndarray
    cost: float
    status: int
    nfev: int

    @property
    def success(self) -> bool:
        """Whether a termination test was met."""
        return self.status > 0

    @property
    def message(self) -> str:
        """Why the fit ended."""
        return MESSAGES[self.status]


def bounded_least_squares(residual, start, jacobian=None, lower=-np.inf, upper=np.inf, *, scale=None,
                          ftol=1e-8, xtol=1e-8, gtol=1e-8, max_evaluations=None):
    """Minimise ``0.5 * sum(residual(x)**2)`` over ``lower <= x <= upper``.

    Parameters
    ----------
    residual : callable
        ``residual(x)`` -> ndarray of shape (m,).
    start : array_like of shape (n,)
        First guess; clipped into the bounds.
    jacobian : callable, optional
        ``jacobian(x)`` -> ndarray of shape (m, n); default forward differences
        with scipy's step, sqrt(eps) max(1, |x|), taken backwards at an upper bound.
    lower, upper : float or array_like of shape (n,)
        Bounds (infinite: none).
    scale : array_like of shape (n,), optional
        Characteristic sizes of the parameters, for the ``xtol`` test only (the
        damping's scaling makes the steps independent of them).
    ftol, xtol, gtol : float
        Termination tolerances (see the module's docstring).
    max_evaluations : int, optional
        Residual evaluations allowed; default 100 n.

    Returns
    -------
    LeastSquaresResult

    Raises
    ------
    ValueError
        If the residuals at the start are not finite.
    """
    x = np.asarray(start, dtype=float).copy()
    lower = np.broadcast_to(np.asarray(lower, dtype=float), x.shape)
    upper = np.broadcast_to(np.asarray(upper, dtype=float), x.shape)
    scale = np.ones_like(x) if scale is None else np.asarray(scale, dtype=float)
    budget = max_evaluations or 100 * x.size
    x = np.clip(x, lower, upper)
    f = np.asarray(residual(x), dtype=float)
    if not np.all(np.isfinite(f)):
        raise ValueError("the residuals are not finite at the start")
    cost, evaluations = 0.5 * float(f @ f), 1
    J = jacobian(x) if jacobian else _forward_differences(residual, x, f, upper)
    column_scale = np.linalg.norm(J, axis=0)
    damping, growth, status = 1e-3, 2.0, 0
    while evaluations < budget:
        gradient = J.T @ f
        free = ~(((x <= lower) & (gradient > 0)) | ((x >= upper) & (gradient < 0)))
        column_scale = np.maximum(column_scale, np.linalg.norm(J, axis=0))
        if _gradient_vanished(gradient[free], column_scale[free], cost, gtol):
            status = 1
            break
        normal = J.T @ J
        step = _damped_step(normal, gradient, free, damping * column_scale**2)
        trial = np.clip(x + step, lower, upper)
        step = trial - x
        f_trial = np.asarray(residual(trial), dtype=float)
        evaluations += 1
        cost_trial = 0.5 * float(f_trial @ f_trial) if np.all(np.isfinite(f_trial)) else math.inf
        predicted = -float(gradient @ step + 0.5 * step @ normal @ step)
        small_step = np.linalg.norm(step / scale) <= xtol * (xtol + np.linalg.norm(x / scale))
        if cost_trial < cost and predicted > 0.0:
            ratio = (cost - cost_trial) / predicted
            reduction = cost - cost_trial
            x, f, cost_before, cost = trial, f_trial, cost, cost_trial
            J = jacobian(x) if jacobian else _forward_differences(residual, x, f, upper)
            damping *= max(1.0 / 3.0, 1.0 - (2.0 * ratio - 1.0) ** 3)
            growth = 2.0
            if reduction <= ftol * cost_before and ratio > 0.25:
                status = 2
                break
        else:
            damping *= growth
            growth *= 2.0
        if small_step:
            status = 3
            break
    return LeastSquaresResult(x, f, cost, status, evaluations)


def _damped_step(normal, gradient, free, damping):
    """The Levenberg-Marquardt step of the free parameters (the others' entries 0)."""
    step = np.zeros_like(gradient)
    if not np.any(free):
        return step
    chosen = np.ix_(free, free)
    matrix = normal[chosen] + np.diag(damping[free])
    try:
        step[free] = np.linalg.solve(matrix, -gradient[free])
    except np.linalg.LinAlgError:
        step[free] = -np.linalg.lstsq(matrix, gradient[free], rcond=None)[0]
    return step


def _gradient_vanished(gradient, column_scale, cost, gtol):
    """Whether every free gradient component is within ``gtol`` of 0, relative to the residual's and its
    column's norms."""
    if gradient.size == 0 or cost == 0.0:
        return True
    norm = math.sqrt(2.0 * cost) * np.where(column_scale > 0, column_scale, 1.0)
    return bool(np.max(np.abs(gradient) / norm) <= gtol)


def _forward_differences(residual, x, f, upper):
    """The forward-difference Jacobian of ``residual`` at ``x``, where it is ``f``; a step is taken backwards
    where it would pass ``upper``."""
    steps = math.sqrt(np.finfo(float).eps) * np.maximum(1.0, np.abs(x))
    steps = np.where(x + steps > upper, -steps, steps)
    return np.column_stack([(np.asarray(residual(x + np.eye(x.size)[k] * steps[k]), dtype=float) - f) / steps[k]
                            for k in range(x.size)])
