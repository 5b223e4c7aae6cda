"""The edge profile's 1D model, compiled (see `edge_profile`).

A scene profile made of a few columns (the background outside a step at 0, a
halo, the interior, a rim's darkening or a dark band), each convolved with the
PSF's line spread and the pixel's width on a fine grid and read at the offsets
(linear interpolation); the levels are the columns' least-squares coefficients,
some held >= 0. Compiled because the fit evaluates it ~1000 times per image
(15 hypotheses); in numpy each evaluation cost ~0.4 ms.

Hypotheses (codes): 0 halo + rim, 1 rim, 2 halo, 3 dark, 4 band; their
nonlinear parameters in that order: (halo width, rim width, shape), (rim width,
shape), (halo width,), (), (band sd,). PSFs: 0 Gaussian (sd), 1 disk (radius),
2 Airy (first dark ring; its line spread tabulated for a ring at 1).
"""

import math

import numpy as np
from numba import njit

#: support of each line spread in units of its size (Gaussian, disk, Airy: its rings are ~1e-4 there)
REACH = (4.0, 1.0, 4.5)


@njit(cache=True)
def line_spread(psf, size, grid, pixel, airy_x, airy_y):
    """The line spread convolved with the pixel's weights on the fine grid (spacing ``grid``), unit sum."""
    reach = int(math.ceil(REACH[psf] * size / grid))
    raw = np.empty(2 * reach + 1)
    for i in range(raw.size):
        x = (i - reach) * grid
        if psf == 0:
            raw[i] = math.exp(-0.5 * (x / size) ** 2)
        elif psf == 1:
            raw[i] = math.sqrt(max(size * size - x * x, 0.0))
        else:
            raw[i] = np.interp(abs(x) / size, airy_x, airy_y)
    out = _full_convolution(raw, pixel)
    return out / out.sum()


@njit(cache=True)
def _full_convolution(a, b):
    """np.convolve(a, b) (numba's own is ~15x slower on these short arrays)."""
    out = np.zeros(a.size + b.size - 1)
    for i in range(a.size):
        for j in range(b.size):
            out[i + j] += a[i] * b[j]
    return out


@njit(cache=True)
def _column_count(hypothesis):
    return (4, 3, 3, 2, 3)[hypothesis]


@njit(cache=True)
def _scene(hypothesis, parameters, t, outside, out):
    """The scene columns at ``t`` (px from the step), ``outside`` the node's share outside it, into ``out``."""
    inside = 1.0 - outside
    out[0] = outside
    k = 1
    if hypothesis == 0 or hypothesis == 2:
        out[k] = outside * math.exp(-max(t, 0.0) / parameters[0])
        k += 1
    out[k] = inside
    k += 1
    if hypothesis == 0 or hypothesis == 1:
        width, shape = (parameters[1], parameters[2]) if hypothesis == 0 else (parameters[0], parameters[1])
        out[k] = -inside * math.exp(-(max(-t, 0.0) / width) ** shape)
    elif hypothesis == 4:
        out[k] = -math.exp(-0.5 * (t / parameters[0]) ** 2)


@njit(cache=True)
def blurred_columns(hypothesis, psf, size, parameters, at, grid, pixel, airy_x, airy_y):
    """The columns blurred and read at ``at`` (px from the step): array of shape (columns, len(at))."""
    spread = line_spread(psf, size, grid, pixel, airy_x, airy_y)
    reach = spread.size // 2
    first, last = fine_nodes(at, grid)
    count = _column_count(hypothesis)
    wide = last - first + 1 + 2 * reach
    scene = np.empty((count, wide))
    values = np.empty(count)
    for j in range(wide):
        index = first - reach + j
        # the step's own node holds the mean over its cell: half of each side
        _scene(hypothesis, parameters, index * grid, 1.0 if index > 0 else (0.5 if index == 0 else 0.0), values)
        scene[:, j] = values
    blurred = np.zeros((count, last - first + 1))
    # the step outside and its complement inside blur into the edge spread and its complement: sums of the
    # line spread from the step on, no convolution
    inside = 2 if hypothesis == 0 or hypothesis == 2 else 1
    head = np.zeros(spread.size + 1)  # head[k]: the sum of spread[:k]
    for j in range(spread.size):
        head[j + 1] = head[j] + spread[j]
    for n in range(last - first + 1):
        # output n weighs scene node n + j by spread[size - 1 - j]; the step's node is at reach - first, so
        # the nodes beyond it carry spread[:k] and the node itself spread[k]
        k = spread.size - 1 - (reach - first - n)
        ahead = head[min(max(k, 0), spread.size)]
        on = 0.5 * spread[k] if 0 <= k < spread.size else 0.0
        blurred[0, n] = ahead + on
        blurred[inside, n] = 1.0 - blurred[0, n]
    for c in range(1, count):
        if c != inside:
            convolve_row(scene[c], spread, blurred[c])
    return read_at(blurred, at, grid, first)


@njit(cache=True)
def fine_nodes(at, grid):
    """(first, last): the fine grid's nodes (spacing ``grid``) from one below ``at`` to one above it."""
    return int(math.floor(np.min(at) / grid)) - 1, int(math.ceil(np.max(at) / grid)) + 1


@njit(cache=True)
def convolve_row(scene, spread, out):
    """``out[n] = sum_j scene[n + j] spread[-1 - j]``: a row of scene nodes blurred by the line spread, on the
    output nodes (the scene reaching half the spread beyond them on each side)."""
    for n in range(out.size):
        total = 0.0
        for j in range(spread.size):
            total += scene[n + j] * spread[spread.size - 1 - j]
        out[n] = total


@njit(cache=True)
def read_at(blurred, at, grid, first):
    """Each row of ``blurred`` (on the fine nodes from ``first``) interpolated linearly at ``at`` (px):
    shape (rows, len(at))."""
    count = blurred.shape[1]
    out = np.empty((blurred.shape[0], at.size))
    for i in range(at.size):
        position = at[i] / grid - first
        left = min(max(int(math.floor(position)), 0), count - 2)
        weight = position - left
        for c in range(blurred.shape[0]):
            out[c, i] = blurred[c, left] * (1.0 - weight) + blurred[c, left + 1] * weight
    return out


@njit(cache=True)
def signed_levels(columns, profile, signed):
    """Least-squares coefficients of ``columns`` for ``profile``; those flagged in ``signed`` held >= 0.

    A signed coefficient that comes out negative is held at 0 and the rest refitted (active set).
    """
    count = columns.shape[0]
    normal = columns @ columns.T
    right = columns @ profile
    # a tiny ridge: a column can vanish (a halo of no width)
    ridge = 1e-12 * np.trace(normal)
    active = np.ones(count, np.bool_)
    levels = np.zeros(count)
    for _ in range(count + 1):
        levels = _solve_active(normal, right, active, ridge)
        negative = False
        for c in range(count):
            if signed[c] and active[c] and levels[c] < 0.0:
                active[c] = False
                negative = True
        if not negative:
            break
    return levels


@njit(cache=True)
def _solve_active(normal, right, active, ridge):
    """Solution of the normal equations restricted to the ``active`` columns (the others 0), by elimination."""
    count = right.size
    matrix = np.zeros((count, count + 1))
    for a in range(count):
        for b in range(count):
            matrix[a, b] = normal[a, b] if active[a] and active[b] else 0.0
        matrix[a, a] = normal[a, a] + ridge if active[a] else 1.0
        matrix[a, count] = right[a] if active[a] else 0.0
    for k in range(count):
        pivot = matrix[k, k]
        for a in range(k + 1, count):
            factor = matrix[a, k] / pivot
            for b in range(k, count + 1):
                matrix[a, b] -= factor * matrix[k, b]
    levels = np.zeros(count)
    for k in range(count - 1, -1, -1):
        total = matrix[k, count]
        for b in range(k + 1, count):
            total -= matrix[k, b] * levels[b]
        levels[k] = total / matrix[k, k]
    return levels


@njit(cache=True)
def residuals(batch, hypothesis, psf, signed, offsets, profile, grid, pixel, airy_x, airy_y):
    """Model minus profile for each row of ``batch`` (step, log size, log parameters...): shape (rows, K)."""
    out = np.empty((batch.shape[0], offsets.size))
    for b in range(batch.shape[0]):
        parameters = np.exp(batch[b, 2:])
        columns = blurred_columns(hypothesis, psf, math.exp(batch[b, 1]), parameters, offsets - batch[b, 0], grid,
                                  pixel, airy_x, airy_y)
        levels = signed_levels(columns, profile, signed)
        for i in range(offsets.size):
            value = 0.0
            for c in range(columns.shape[0]):
                value += levels[c] * columns[c, i]
            out[b, i] = value - profile[i]
    return out
