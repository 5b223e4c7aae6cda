"""An inverse shooting Jacobian kept as LU factors plus Broyden's rank-one corrections.

Quasi-Newton needs only products of the inverse Jacobian H with vectors, and
Broyden's update adds one outer product to H. Kept as LU factors of J (LAPACK
getrf) and the list of outer products, H costs no explicit inversion (getri
takes three times as long as the factorisation: 0.39 against 0.12 ms at 146
unknowns, 8.5 against 2 ms at 400) and an update no pass over an n x n matrix;
a product costs two triangular solves and two thin products with the corrections.
The two-branch problems (and the walk's symmetric start) use it; the symmetric
solves keep numpy's dense inverse, and so their results bit for bit.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack


class FactoredInverse:
    """H = J^-1 + sum_i u_i w_i^T, from the LU factors of J; immutable.

    Parameters
    ----------
    factors, pivots : ndarray
        LAPACK getrf's LU factors of J and its pivots.
    us, ws : ndarray of shape (k, n)
        The corrections' vectors u_i and w_i (rows); k = 0 for J^-1 itself.
    """

    #: numpy defers ``vector @ H`` to `__rmatmul__`
    __array_ufunc__ = None

    def __init__(self, factors: np.ndarray, pivots: np.ndarray, us: np.ndarray, ws: np.ndarray):
        self.factors, self.pivots, self.us, self.ws = factors, pivots, us, ws

    @property
    def shape(self) -> tuple:
        """(n, n), as of the matrix H."""
        return self.factors.shape

    def __matmul__(self, vector: np.ndarray) -> np.ndarray:
        """H @ vector."""
        product = lapack.dgetrs(self.factors, self.pivots, vector)[0]
        return product + (self.ws @ vector) @ self.us if len(self.us) else product

    def __rmatmul__(self, vector: np.ndarray) -> np.ndarray:
        """vector @ H."""
        product = lapack.dgetrs(self.factors, self.pivots, vector, trans=1)[0]
        return product + (self.us @ vector) @ self.ws if len(self.us) else product

    def plus_outer(self, u: np.ndarray, v: np.ndarray, denominator: float) -> "FactoredInverse":
        """H + outer(u, v) / denominator (Broyden's update), a new object."""
        return FactoredInverse(self.factors, self.pivots, np.vstack([self.us, u]),
                               np.vstack([self.ws, v / denominator]))


def factored_inverse(jacobian: np.ndarray) -> FactoredInverse | None:
    """The inverse of a shooting Jacobian as its LU factors (`FactoredInverse`), None if it is singular."""
    factors, pivots, info = lapack.dgetrf(jacobian)
    if info != 0:
        return None
    empty = np.empty((0, jacobian.shape[0]))
    return FactoredInverse(factors, pivots, empty, empty)
