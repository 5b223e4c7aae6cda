"""Integrators for the shape equations.

The compiled path is an adaptive explicit Runge-Kutta method of order 8, the
Dormand-Prince DOP853 tableau with its combined 5th/3rd-order error estimate
(Hairer, Norsett & Wanner, Solving ODEs I, sec. II.10). The tableau is data,
kept in `_dop853`; the stepping code here knows nothing of its numbers.
At the tolerances the shooting needs (rtol ~1e-10) the 8th order takes about
a fifth of the steps of a 5th-order method. Every adaptive run returns its mesh
of accepted steps; `integrate_on_mesh` replays exactly that step sequence, so
finite-difference Jacobians of the shooting residuals are smooth (no step-size
jitter). The replay reuses a step's last stage as the next one's first, as the
adaptive run does (first same as last), where s + h is the next mesh point to the bit.
The right-hand side is compiled into these kernels (and they into `_segments`'):
numba's cache does not follow a change of `_equations`; delete the caches (*.nbi,
*.nbc) after one.

The reference path (`integrate_scipy`) runs scipy's own DOP853 implementation
on the plain Python version of the right-hand side; it shares no integration
code with the compiled path (only the published coefficients), and the tests
compare the two.
"""

import numpy as np
from numba import njit

from ._dop853 import A, B, C, E3, E5, N_STAGES
from ._equations import N_STATE, rhs
from ._state import N_CONTROLLED

ERROR_EXPONENT = -1.0 / 8.0

#: an adaptive integration's first step, as a fraction of its span: the symmetric solves' (the walk's
#: are `_asymmetric.BRANCH_FIRST_STEP` and `_contact_line.START_FIRST_STEP`)
FIRST_STEP = 0.01

#: integration status codes: reached the end; step budget exhausted; step size underflow
#: (the state left the physical domain: r <= 0, lambda_s <= 0 or a non-positive membrane tension)
OK, TOO_MANY_STEPS, STEP_UNDERFLOW = 0, 1, 2


@njit(cache=True, error_model="numpy", inline="always")
def _stages(model, par, s, y, h, k, y_new):
    """Fill stages k[1:N_STAGES] (k[0] = f(s, y) given), write y_new, and k[N_STAGES] = f(s + h, y_new)."""
    n = y.size
    for stage in range(1, N_STAGES):
        for i in range(n):
            acc = 0.0
            for j in range(stage):
                acc += A[stage, j] * k[j, i]
            y_new[i] = y[i] + h * acc
        rhs(model, s + C[stage] * h, y_new, par, k[stage])
    for i in range(n):
        acc = 0.0
        for j in range(N_STAGES):
            acc += B[j] * k[j, i]
        y_new[i] = y[i] + h * acc
    rhs(model, s + h, y_new, par, k[N_STAGES])


@njit(cache=True, error_model="numpy", inline="always")
def _error_norm(y, y_new, k, h, rtol, atol):
    """DOP853's error measure: |h| e5^2 / sqrt(n (e5^2 + 0.01 e3^2)) in scaled norms.

    Over the first N_CONTROLLED entries of the state (the volume moment is left out).
    """
    e5_squared = 0.0
    e3_squared = 0.0
    n = N_CONTROLLED
    for i in range(n):
        err5 = 0.0
        err3 = 0.0
        for j in range(N_STAGES + 1):
            err5 += E5[j] * k[j, i]
            err3 += E3[j] * k[j, i]
        scale = atol + rtol * max(abs(y[i]), abs(y_new[i]))
        e5_squared += (err5 / scale) ** 2
        e3_squared += (err3 / scale) ** 2
    if e5_squared == 0.0 and e3_squared == 0.0:
        return 0.0
    return abs(h) * e5_squared / np.sqrt(n * (e5_squared + 0.01 * e3_squared))


@njit(cache=True, error_model="numpy")
def _grown(buffer, capacity):
    """Copy of ``buffer`` with room for ``capacity`` rows."""
    bigger = np.empty((capacity,) + buffer.shape[1:])
    bigger[: buffer.shape[0]] = buffer
    return bigger


@njit(cache=True, error_model="numpy")
def integrate_adaptive(model, par, y0, s_start, s_end, rtol, atol, max_steps, first_step=FIRST_STEP):
    """Adaptive DOP853 integration from s_start to s_end, the first step ``first_step`` of the span.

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
    capacity = 64  # output buffers grow by doubling: most segments take < 30 steps
    s_out = np.empty(capacity)
    y_out = np.empty((capacity, N_STATE))
    k = np.empty((N_STAGES + 1, N_STATE))
    y = y0.copy()
    y_new = np.empty(N_STATE)
    s = s_start
    s_out[0] = s
    y_out[0] = y
    rhs(model, s, y, par, k[0])
    # the apex start sits at s ~ eps where the solution varies on the scale s itself
    h = min(0.5 * s_start, first_step * span) if s_start > 0 else first_step * span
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
            if count == capacity:
                capacity *= 2
                s_out = _grown(s_out, capacity)
                y_out = _grown(y_out, capacity)
            s_out[count] = s
            y_out[count] = y
            if s == s_end:
                return s_out[: count + 1], y_out[: count + 1], OK
            k[0] = k[N_STAGES]
            factor = 10.0 if err == 0.0 else min(10.0, 0.9 * err ** ERROR_EXPONENT)
            h *= max(factor, 0.2)
        else:
            # err is NaN for a state outside the physical domain: shrink hard
            factor = 0.25 if not np.isfinite(err) else max(0.2, 0.9 * err ** ERROR_EXPONENT)
            h *= factor
            if h < 1e-13 * span:
                return s_out[: count + 1], y_out[: count + 1], STEP_UNDERFLOW
    return s_out[: count + 1], y_out[: count + 1], TOO_MANY_STEPS


@njit(cache=True, error_model="numpy")
def integrate_on_mesh(model, par, y0, mesh):
    """Replay the step sequence of ``mesh`` without step control.

    Returns
    -------
    ndarray of shape (len(mesh), N_STATE)
        States on the mesh (NaN from the first unphysical state on).
    """
    k = np.empty((N_STAGES + 1, N_STATE))
    y_out = np.empty((mesh.size, N_STATE))
    y_out[0] = y0
    y_new = np.empty(N_STATE)
    first_stage_known = False
    for step in range(mesh.size - 1):
        s = mesh[step]
        h = mesh[step + 1] - s
        if first_stage_known:
            k[0] = k[N_STAGES]
        else:
            rhs(model, s, y_out[step], par, k[0])
        _stages(model, par, s, y_out[step], h, k, y_new)
        y_out[step + 1] = y_new
        # the last stage was f(s + h, y_new): the next step's first one (first same as last) when
        # s + h is the next mesh point to the bit, as it nearly always is; else it is evaluated there
        first_stage_known = s + h == mesh[step + 1]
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
