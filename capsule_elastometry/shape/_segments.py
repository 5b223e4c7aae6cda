"""Compiled integration of all shooting segments at once.

A shooting residual needs the end state of every segment; doing the whole loop
in one compiled call removes the Python overhead per segment, which was more
than half the cost of a continuation step. The meshes of all segments are kept
in one flat array with offsets: segment k owns mesh[offsets[k]:offsets[k+1]].

These kernels compile the integrator and the shape equations into themselves, and
numba's on-disk cache is keyed on this file alone: after changing `_integrator`,
`_equations` or `_constitutive`, delete the caches (*.nbi, *.nbc) or the old code runs on.
"""

import numpy as np
from numba import njit
from numba.typed import List

from ._integrator import OK, integrate_adaptive, integrate_on_mesh
from ._equations import LIQUID, N_STATE, SHELL, apex_state


@njit(cache=True, error_model="numpy")
def segment_starts(model, x, n_apex, coupled, n_segments, par, eps):
    """Initial states of all segments: the apex series, then the node unknowns.

    Returns
    -------
    ndarray of shape (n_segments, N_STATE)
    """
    starts = np.zeros((n_segments, N_STATE))
    stretch0 = 1.0 if model == LIQUID else x[0]
    curvature0 = x[1] if model == SHELL else 0.0
    starts[0] = apex_state(model, stretch0, curvature0, par, eps)
    n_c = coupled.size
    for k in range(1, n_segments):
        for i in range(n_c):
            starts[k, coupled[i]] = x[n_apex + n_c * (k - 1) + i]
    return starts


@njit(cache=True, error_model="numpy")
def _all_finite(values):
    for value in values:
        if not np.isfinite(value):
            return False
    return True


@njit(cache=True, error_model="numpy")
def integrate_segments_adaptive(model, par, starts, bounds, rtol, atol, max_steps, first_step):
    """Adaptive integration of every segment.

    Parameters
    ----------
    first_step : float
        The first step of each segment's integration, as a fraction of its span.
    starts : ndarray of shape (n_segments, N_STATE)
    bounds : ndarray of shape (n_segments, 2)
        Rest arc-length interval of each segment.

    Returns
    -------
    ends : ndarray of shape (n_segments, N_STATE)
    mesh : ndarray, offsets : ndarray of int64 of shape (n_segments + 1,)
    ok : bool
        False as soon as one segment leaves the physical domain.
    """
    n_segments = starts.shape[0]
    ends = np.empty_like(starts)
    parts = List()
    offsets = np.zeros(n_segments + 1, dtype=np.int64)
    for k in range(n_segments):
        mesh, states, status = integrate_adaptive(model, par, starts[k], bounds[k, 0], bounds[k, 1],
                                                  rtol, atol, max_steps, first_step)
        ends[k] = states[-1]
        if status != OK or not _all_finite(ends[k]):
            return ends, np.empty(0), offsets, False
        parts.append(mesh)
        offsets[k + 1] = offsets[k] + mesh.size
    flat = np.empty(offsets[-1])
    for k in range(n_segments):
        flat[offsets[k]:offsets[k + 1]] = parts[k]
    return ends, flat, offsets, True


@njit(cache=True, error_model="numpy")
def stretch_mesh(mesh, s_start, s_end):
    """Map a mesh affinely onto [s_start, s_end] (a copy; exact end points)."""
    scaled = s_start + (mesh - mesh[0]) * ((s_end - s_start) / (mesh[-1] - mesh[0]))
    scaled[0] = s_start
    scaled[-1] = s_end
    return scaled


@njit(cache=True, error_model="numpy")
def thinned_mesh(mesh, offsets):
    """Every other point of each segment's part of the flat mesh, both its ends kept; returns (mesh, offsets).

    (One compiled pass: the same selection in numpy took a dozen array operations, ~20 us, per Jacobian and branch.)
    """
    n_segments = offsets.size - 1
    kept = np.zeros(n_segments + 1, dtype=np.int64)
    for k in range(n_segments):
        kept[k + 1] = kept[k] + (offsets[k + 1] - offsets[k]) // 2 + 1
    thinned = np.empty(kept[-1])
    for k in range(n_segments):
        last = offsets[k + 1] - offsets[k] - 1
        row = kept[k]
        for position in range(last + 1):
            if position % 2 == 0 or position == last:
                thinned[row] = mesh[offsets[k] + position]
                row += 1
    return thinned, kept


@njit(cache=True, error_model="numpy")
def integrate_segments_on_mesh(model, par, starts, bounds, mesh, offsets):
    """Replay every segment on its part of the flat mesh; returns (ends, ok)."""
    n_segments = starts.shape[0]
    ends = np.empty_like(starts)
    for k in range(n_segments):
        part = stretch_mesh(mesh[offsets[k]:offsets[k + 1]], bounds[k, 0], bounds[k, 1])
        ends[k] = integrate_on_mesh(model, par, starts[k], part)[-1]
        if not _all_finite(ends[k]):
            return ends, False
    return ends, True


@njit(cache=True, error_model="numpy")
def integrate_rows_on_mesh(model, pars, starts, row_offsets, bounds, mesh, offsets):
    """End states of perturbed trajectories, each replayed on its segment's part of the flat mesh.

    Rows row_offsets[k]:row_offsets[k+1] of ``pars`` and ``starts`` belong to
    segment k (the finite-difference columns of a Jacobian, all segments in one call).

    Returns
    -------
    ndarray of shape (rows, N_STATE)
    """
    ends = np.empty_like(starts)
    for k in range(bounds.shape[0]):
        part = stretch_mesh(mesh[offsets[k]:offsets[k + 1]], bounds[k, 0], bounds[k, 1])
        for row in range(row_offsets[k], row_offsets[k + 1]):
            ends[row] = integrate_on_mesh(model, pars[row], starts[row], part)[-1]
    return ends


@njit(cache=True, error_model="numpy")
def profile_on_mesh(model, par, starts, bounds, mesh, offsets, integrals):
    """States along the whole lower half, segment after segment, on the frozen mesh.

    Running integrals (the entries listed in ``integrals``) are continued across
    segment joints; each inner node appears once.

    Returns
    -------
    s0 : ndarray of shape (N,), states : ndarray of shape (N, N_STATE)
    """
    n_segments = starts.shape[0]
    total = offsets[-1] - (n_segments - 1)
    s0 = np.empty(total)
    states = np.empty((total, N_STATE))
    carried = np.zeros(N_STATE)
    row = 0
    for k in range(n_segments):
        part = stretch_mesh(mesh[offsets[k]:offsets[k + 1]], bounds[k, 0], bounds[k, 1])
        segment = integrate_on_mesh(model, par, starts[k], part)
        for i in integrals:
            segment[:, i] += carried[i]
        first = 0 if k == 0 else 1
        count = part.size - first
        s0[row:row + count] = part[first:]
        states[row:row + count] = segment[first:]
        row += count
        carried[:] = segment[-1]
    return s0, states
