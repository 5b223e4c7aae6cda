"""An inverse shooting Jacobian kept as LU factors plus Broyden's rank-one corrections.

Quasi-Newton needs only products of the inverse Jacobian H with vectors, and
Broyden's update adds one outer product to H. Kept as LU factors of J (LAPACK
getrf) and the list of outer products, H costs no explicit inversion (getri
takes three times as long as the factorisation: 0.39 against 0.12 ms at 146
unknowns, 8.5 against 2 ms at 400) and an update no pass over an n x n matrix;
a product costs two triangular solves and two thin products with the corrections.
Large Jacobians (thin shells) are factored as sparse matrices (`SPARSE_SIZE`).
The two-branch problems (and the walk's symmetric start) use it; the symmetric
solves keep numpy's dense inverse, and so their results bit for bit.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack


#: from this many unknowns a Jacobian is factored as a sparse matrix (SuperLU, COLAMD ordering): a thin
#: shell's (~500 unknowns, 35-50 segments a branch) is block-bidiagonal but for a few dense rows and
#: columns, and SuperLU factors it in 0.7 ms (plus 0.9 ms to gather it) against getrf's 3 ms; at 390
#: unknowns the two are even, below dense LU is faster
SPARSE_SIZE = 450


class FactoredInverse:
    """H = J^-1 + sum_i u_i w_i^T, from the LU factors of J; immutable.

    Parameters
    ----------
    lu : `DenseLU` or scipy's SuperLU
        The factors of J, solving J y = b (``lu.solve(b)``) and J^T y = b (``lu.solve(b, "T")``).
    us, ws : ndarray of shape (k, n)
        The corrections' vectors u_i and w_i (rows); k = 0 for J^-1 itself.
    """

    #: numpy defers ``vector @ H`` to `__rmatmul__`
    __array_ufunc__ = None

    def __init__(self, lu, us: np.ndarray, ws: np.ndarray):
        self.lu, self.us, self.ws = lu, us, ws

    @property
    def shape(self) -> tuple:
        """(n, n), as of the matrix H."""
        return self.lu.shape

    def __matmul__(self, vector: np.ndarray) -> np.ndarray:
        """H @ vector."""
        product = self.lu.solve(vector)
        return product + (self.ws @ vector) @ self.us if len(self.us) else product

    def __rmatmul__(self, vector: np.ndarray) -> np.ndarray:
        """vector @ H."""
        product = self.lu.solve(vector, "T")
        return product + (self.us @ vector) @ self.ws if len(self.us) else product

    def plus_outer(self, u: np.ndarray, v: np.ndarray, denominator: float) -> "FactoredInverse | np.ndarray":
        """H + outer(u, v) / denominator (Broyden's update), a new object.

        Once the corrections would reach half the unknowns, H itself as a dense matrix
        (an inverse carried from solve to solve, as a fit's, gathered hundreds of them, and
        products with them would cost more than with H).
        """
        if 2 * (len(self.us) + 1) >= self.shape[0]:
            return self.lu.solve(np.eye(self.shape[0])) + self.us.T @ self.ws + np.outer(u, v / denominator)
        return FactoredInverse(self.lu, np.vstack([self.us, u]), np.vstack([self.ws, v / denominator]))


class DenseLU:
    """LAPACK getrf's LU factors of a matrix, solving with it as scipy's SuperLU does (getrs)."""

    def __init__(self, factors: np.ndarray, pivots: np.ndarray):
        self.factors, self.pivots = factors, pivots
        self.shape = factors.shape

    def solve(self, vector: np.ndarray, trans: str = "N") -> np.ndarray:
        """J^-1 vector, or J^-T vector with ``trans`` 'T'."""
        return lapack.dgetrs(self.factors, self.pivots, vector, trans=int(trans == "T"))[0]


def factored_inverse(jacobian: np.ndarray) -> FactoredInverse | None:
    """The inverse of a shooting Jacobian as its LU factors (`FactoredInverse`), None if it is singular.

    Dense LU, or sparse from `SPARSE_SIZE` unknowns on.
    """
    if jacobian.shape[0] >= SPARSE_SIZE:
        from scipy.sparse.linalg import splu  # here: its import costs every process ~20 ms

        try:
            lu = splu(_compressed_columns(jacobian), permc_spec="COLAMD")
        except RuntimeError:  # "Factor is exactly singular"
            return None
    else:
        factors, pivots, info = lapack.dgetrf(jacobian)
        if info != 0:
            return None
        lu = DenseLU(factors, pivots)
    empty = np.empty((0, jacobian.shape[0]))
    return FactoredInverse(lu, empty, empty)


def _compressed_columns(matrix: np.ndarray):
    """The nonzero entries of a dense matrix as a sparse one (scipy.sparse.csc_matrix), column after column
    (csc_matrix(matrix) takes twice as long)."""
    from scipy.sparse import csc_matrix

    columns = matrix.T
    nonzero = columns != 0
    pointers = np.concatenate([[0], np.cumsum(nonzero.sum(axis=1))])
    return csc_matrix((columns[nonzero], np.nonzero(nonzero)[1], pointers), shape=matrix.shape)
