"""Linear interpolation in a table on a uniform grid, compiled (the contact fit's `edges.ContactScene` tables).

``numpy.interp`` searches its grid for every point; on a uniform grid the
interval is the point's offset divided by the spacing. The contact fit draws
its scene ~150 times per image, each time looking up ~3000 pixel distances in
two tables of ~4000 entries: ~0.3 ms per lookup with the search, ~0.01 ms here.
"""

import numpy as np
from numba import njit


@njit(cache=True)
def interpolate_on_grid(at, start, step, values):
    """``numpy.interp(at, start + step * arange(len(values)), values)``, to rounding.

    Parameters
    ----------
    at : ndarray, any shape, float64
        Where to interpolate; beyond the grid the end values hold (also for +-inf), NaN stays NaN.
    start, step : float
        The grid's first point and spacing (> 0).
    values : ndarray of shape (K,), K >= 2

    Returns
    -------
    ndarray of the shape of ``at``
    """
    out = np.empty(at.shape)
    flat_at, flat_out = at.ravel(), out.ravel()
    last = values.size - 1
    for i in range(flat_at.size):
        position = (flat_at[i] - start) / step
        if position >= last:
            flat_out[i] = values[last]
        elif position > 0.0:
            k = int(position)
            flat_out[i] = values[k] + (position - k) * (values[k + 1] - values[k])
        elif position <= 0.0:
            flat_out[i] = values[0]
        else:
            flat_out[i] = np.nan
    return out
