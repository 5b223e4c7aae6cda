"""Integrators for the shape equations.

The compiled path is an adaptive Dormand-Prince 5(4) Runge-Kutta method
(Dormand & Prince 1980; the tableau below is data, the stepping code knows
nothing of its numbers). Every adaptive run returns its mesh of accepted steps;
`integrate_on_mesh` replays exactly that step sequence, so finite-difference
Jacobians of the shooting residuals are smooth (no step-size jitter).

The reference path (`integrate_scipy`) uses scipy's DOP853 on the plain Python
version of the right-hand side and shares no integration code with the compiled
path; the tests compare the two.
"""

import numpy as np
from numba import njit

from .shape_equations import N_STATE, rhs

# Dormand-Prince 5(4) tableau: nodes C, coefficients A, 5th-order weights B (the
# last row of A, first-same-as-last), and error weights E = B - B_hat (4th order).
C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0])
A = np.array([
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [1 / 5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3 / 40, 9 / 40, 0.0, 0.0, 0.0, 0.0, 0.0],
    [44 / 45, -56 / 15, 32 / 9, 0.0, 0.0, 0.0, 0.0],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0.0, 0.0, 0.0],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656, 0.0, 0.0],
    [35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0.0],
])
E = np.array([
    35 / 384 - 5179 / 57600,
    0.0,
    500 / 1113 - 7571 / 16695,
    125 / 192 - 393 / 640,
    -2187 / 6784 + 92097 / 339200,
    11 / 84 - 187 / 2100,
    -1 / 40,
])
ORDER = 5
N_STAGES = 7

#: integration status codes
OK, TOO_MANY_STEPS, STEP_UNDERFLOW = 0, 1, 2
STATUS_MESSAGES = {
    OK: "integration reached the end of the interval",
    TOO_MANY_STEPS: "integration needed more steps than allowed",
    STEP_UNDERFLOW: "integration step size underflow: the shape left the physical domain "
                    "(r <= 0, lambda_s <= 0 or a non-positive membrane tension)",
}


@njit(cache=True, error_model="numpy")
def _stages(model, par, s, y, h, k, y_new):
    """Fill stages k[1:] (k[0] = f(s, y) given) and write the 5th-order y_new."""
    n = y.size
    for stage in range(1, N_STAGES):
        for i in range(n):
            acc = 0.0
            for j in range(stage):
                acc += A[stage, j] * k[j, i]
            y_new[i] = y[i] + h * acc
        rhs(model, s + C[stage] * h, y_new, par, k[stage])


@njit(cache=True, error_model="numpy")
def _error_norm(y, y_new, k, h, rtol, atol):
    total = 0.0
    n = y.size
    for i in range(n):
        err = 0.0
        for j in range(N_STAGES):
            err += E[j] * k[j, i]
        scale = atol + rtol * max(abs(y[i]), abs(y_new[i]))
        total += (h * err / scale) ** 2
    return np.sqrt(total / n)


@njit(cache=True, error_model="numpy")
def integrate_adaptive(model, par, y0, s_start, s_end, rtol, atol, max_steps):
    """Adaptive Dormand-Prince integration from s_start to s_end.

    Returns
    -------
    s : ndarray of shape (M,)
        Accepted mesh, s[0] = s_start and, on success, s[-1] = s_end.
    y : ndarray of shape (M, N_STATE)
        States on the mesh.
    status : int
        OK, TOO_MANY_STEPS or STEP_UNDERFLOW.
    """
    span = s_end - s_start
    s_out = np.empty(max_steps + 1)
    y_out = np.empty((max_steps + 1, N_STATE))
    k = np.empty((N_STAGES, N_STATE))
    y = y0.copy()
    y_new = np.empty(N_STATE)
    s = s_start
    s_out[0] = s
    y_out[0] = y
    rhs(model, s, y, par, k[0])
    # the apex start sits at s ~ eps where the solution varies on the scale s itself
    h = min(0.5 * s_start, 0.01 * span) if s_start > 0 else 0.01 * span
    h = max(h, 1e-12 * span)
    count = 0
    while count < max_steps:
        if s + h >= s_end or s_end - (s + h) < 1e-12 * span:
            h = s_end - s
        _stages(model, par, s, y, h, k, y_new)
        err = _error_norm(y, y_new, k, h, rtol, atol)
        if err <= 1.0:
            s = s_end if h == s_end - s else s + h
            y[:] = y_new
            count += 1
            s_out[count] = s
            y_out[count] = y
            if s == s_end:
                return s_out[: count + 1], y_out[: count + 1], OK
            k[0] = k[N_STAGES - 1]
            factor = 5.0 if err == 0.0 else min(5.0, 0.9 * err ** (-1.0 / ORDER))
            h *= max(factor, 0.2)
        else:
            # err is NaN for a state outside the physical domain: shrink hard
            factor = 0.25 if not np.isfinite(err) else max(0.2, 0.9 * err ** (-1.0 / ORDER))
            h *= factor
            if h < 1e-13 * span:
                return s_out[: count + 1], y_out[: count + 1], STEP_UNDERFLOW
    return s_out[: count + 1], y_out[: count + 1], TOO_MANY_STEPS


@njit(cache=True, error_model="numpy")
def integrate_on_mesh(model, par, y0, mesh):
    """Replay the Dormand-Prince step sequence of ``mesh`` without step control.

    Returns
    -------
    ndarray of shape (len(mesh), N_STATE)
        States on the mesh (NaN from the first unphysical state on).
    """
    k = np.empty((N_STAGES, N_STATE))
    y_out = np.empty((mesh.size, N_STATE))
    y_out[0] = y0
    y_new = np.empty(N_STATE)
    for step in range(mesh.size - 1):
        s = mesh[step]
        h = mesh[step + 1] - s
        rhs(model, s, y_out[step], par, k[0])
        _stages(model, par, s, y_out[step], h, k, y_new)
        y_out[step + 1] = y_new
    return y_out


def integrate_scipy(model, par, y0, s_start, s_end, rtol, atol):
    """Reference integration with scipy's DOP853 on the pure-Python right-hand side.

    Returns
    -------
    s, y, status
        As `integrate_adaptive` (status OK or STEP_UNDERFLOW).
    """
    from scipy.integrate import solve_ivp

    python_rhs = rhs.py_func

    def derivative(s, y):
        dyds = np.empty(N_STATE)
        python_rhs(model, s, y, par, dyds)
        return dyds

    sol = solve_ivp(derivative, (s_start, s_end), y0, method="DOP853", rtol=rtol, atol=atol)
    finite = np.all(np.isfinite(sol.y))
    status = OK if sol.success and finite and sol.t[-1] == s_end else STEP_UNDERFLOW
    return sol.t, sol.y.T, status


@njit(cache=True, error_model="numpy")
def integrate_batch_on_mesh(model, pars, starts, mesh):
    """End states of several trajectories replayed on one mesh (finite-difference columns).

    Parameters
    ----------
    pars : ndarray of shape (T, 4)
        Right-hand-side parameters of each trajectory.
    starts : ndarray of shape (T, N_STATE)
        Initial states.
    mesh : ndarray of shape (M,)

    Returns
    -------
    ndarray of shape (T, N_STATE)
    """
    ends = np.empty_like(starts)
    for t in range(starts.shape[0]):
        ends[t] = integrate_on_mesh(model, pars[t], starts[t], mesh)[-1]
    return ends
