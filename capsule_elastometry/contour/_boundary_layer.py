"""The boundary-layer model of the profile near the contact point, compiled (see `profile._edge_curvature`).

Each branch leaves the contact point (r0, z0) at its tangent angle, its
curvature relaxing from ``peak`` at the contact point to ``far`` over
``length``: the tangent angle is theta(s) = angle +- (far s + (peak - far)
length (1 - exp(-s / length))), and r, z are the trapezoidal integrals of cos
theta and sin theta on a grid of arc length s. The residual of an outline
point is its distance from the curve along the curve's normal at the same arc
length from the contact point (linear interpolation on the grid).

Compiled because the fit evaluates it ~300 times per image; in numpy the
Python overhead of ~30 small array operations per evaluation cost ~0.1 s.
"""

import math

import numpy as np
from numba import njit


@njit(cache=True)
def _branch(r0, z0, angle, peak, far, length, sign, s, step, r_out, z_out):
    """One branch's r and z on the grid ``s`` (trapezoidal integration from the contact point)."""
    previous_cos, previous_sin = 0.0, 0.0
    r_sum, z_sum = 0.0, 0.0
    for k in range(s.size):
        relaxed = length * (1.0 - math.exp(-s[k] / length))
        theta = angle + sign * (far * s[k] + (peak - far) * relaxed)
        cos_t, sin_t = math.cos(theta), math.sin(theta)
        if k > 0:
            r_sum += 0.5 * (cos_t + previous_cos) * step
            z_sum += 0.5 * (sin_t + previous_sin) * step
        r_out[k], z_out[k] = r0 + sign * r_sum, z0 + sign * z_sum
        previous_cos, previous_sin = cos_t, sin_t


@njit(cache=True)
def _curve(p, s, step, r_full, z_full):
    """The whole curve, lower branch reversed then the upper one, for 9 parameters (kinked form)."""
    count = s.size
    r_up, z_up = np.empty(count), np.empty(count)
    r_low, z_low = np.empty(count), np.empty(count)
    length = math.exp(p[8])
    _branch(p[0], p[1], p[2], p[4], p[6], length, 1.0, s, step, r_up, z_up)
    _branch(p[0], p[1], p[3], p[5], p[7], length, -1.0, s, step, r_low, z_low)
    for k in range(count):
        r_full[k], z_full[k] = r_low[count - 1 - k], z_low[count - 1 - k]
    for k in range(1, count):
        r_full[count - 1 + k], z_full[count - 1 + k] = r_up[k], z_up[k]


@njit(cache=True)
def _gradient(values, out):
    """numpy.gradient with unit spacing: central inside, one-sided at the ends."""
    n = values.size
    out[0] = values[1] - values[0]
    out[n - 1] = values[n - 1] - values[n - 2]
    for k in range(1, n - 1):
        out[k] = 0.5 * (values[k + 1] - values[k - 1])


@njit(cache=True)
def normal_residuals(parameters, s, step, right, weight, r, z):
    """Normal distances of outline points from the model curve, for a batch of parameter vectors.

    Parameters
    ----------
    parameters : ndarray of shape (batch, 9)
        r0, z0, angle_up, angle_low, peak_up, peak_low, far_up, far_low,
        log_length (a shared tangent and peak: equal up and low entries).
    s : ndarray of shape (M,)
        Arc-length grid of one branch from 0, spacing ``step``.
    step : float
    right, weight : ndarray of shape (N,)
        Linear interpolation on the whole curve's grid (-s reversed, then s)
        at the points' arc lengths: right-hand indices and weights.
    r, z : ndarray of shape (N,)
        The outline points.

    Returns
    -------
    ndarray of shape (batch, N)
    """
    total = 2 * s.size - 1
    r_full, z_full = np.empty(total), np.empty(total)
    tr, tz = np.empty(total), np.empty(total)
    out = np.empty((parameters.shape[0], r.size))
    for b in range(parameters.shape[0]):
        _curve(parameters[b], s, step, r_full, z_full)
        _gradient(r_full, tr)
        _gradient(z_full, tz)
        for i in range(r.size):
            j, w = right[i], weight[i]
            at_r = r_full[j - 1] * (1.0 - w) + r_full[j] * w
            at_z = z_full[j - 1] * (1.0 - w) + z_full[j] * w
            norm_low, norm_high = math.hypot(tr[j - 1], tz[j - 1]), math.hypot(tr[j], tz[j])
            normal_r = tz[j - 1] / norm_low * (1.0 - w) + tz[j] / norm_high * w
            normal_z = tr[j - 1] / norm_low * (1.0 - w) + tr[j] / norm_high * w
            out[b, i] = (r[i] - at_r) * normal_r - (z[i] - at_z) * normal_z
    return out
