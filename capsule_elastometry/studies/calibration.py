"""Measure the edge-curvature prefactor of eq. EBkappa1 with the shooting solver.

The paper fits kappa_s = c E_B^(-1/2) sigma^(2/3) Y^(-1/6) in the elastic regime
(gamma = 0) and prints C_E = c^2 = 40.9 in E_B = C_E Y^(-1/3) sigma^(4/3) kappa_s^(-2).
This module repeats that fit with our solver: shells at gamma = 0 over a grid of
sigma/Y and E_B/(Y R0^2), a least-squares line through the origin of kappa_s
against E_B^(-1/2) sigma^(2/3) (units R0 = Y = 1), as the paper describes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from capsule_elastometry.shape.parameters import ShapeParameters
from capsule_elastometry.shape.solver import SolverSettings, solve_sweep

#: the grid of the measurement (the paper's Fig. wetting_exponent C spans a similar range)
DEFAULT_SIGMAS = (0.05, 0.1, 0.2, 0.4, 0.7, 1.0)
DEFAULT_BENDINGS = (1e-4, 3e-4, 1e-3, 3e-3, 1e-2)


@dataclass(frozen=True)
class CurvaturePrefactorFit:
    """Result of the prefactor measurement.

    Attributes
    ----------
    prefactor : float
        C_E = c^2 of eq. EBkappa1 from the fit through the origin.
    slope : float
        c, the slope of kappa_s against E_B^(-1/2) sigma^(2/3).
    local_prefactors : ndarray of shape (n_bendings, n_sigmas)
        E_B kappa_s^2 / sigma^(4/3) at every grid point: how far the scaling law
        is from exact over the grid.
    sigmas, bendings : ndarray
        The grid (sigma/Y and E_B/(Y R0^2)).
    curvatures : ndarray of shape (n_bendings, n_sigmas)
        kappa_s R0 at every grid point.
    """

    prefactor: float
    slope: float
    local_prefactors: np.ndarray
    sigmas: np.ndarray
    bendings: np.ndarray
    curvatures: np.ndarray

    @property
    def small_load_prefactor(self) -> float:
        """C_E at the smallest load and bending modulus of the grid (closest to the asymptotic regime)."""
        return float(self.local_prefactors[0, 0])


def measure_curvature_prefactor(sigmas=DEFAULT_SIGMAS, bendings=DEFAULT_BENDINGS, poisson: float = 0.5,
                                settings: SolverSettings | None = None,
                                progress: Callable[[int, int], None] | None = None) -> CurvaturePrefactorFit:
    """Solve shells at gamma = 0 on a (E_B, sigma) grid and fit the curvature law.

    Parameters
    ----------
    sigmas : sequence of float
        Interface loads sigma/Y_2D, increasing (each row is one continuation sweep).
    bendings : sequence of float
        Bending moduli E_B/(Y_2D R0^2).
    poisson : float
    settings : SolverSettings, optional
    progress : callable, optional
        Called as progress(done, total) after every solved grid point.

    Raises
    ------
    RuntimeError
        If any grid point fails to converge (a fit over a partial grid would
        silently change meaning).
    """
    sigmas = np.asarray(sigmas, dtype=float)
    bendings = np.asarray(bendings, dtype=float)
    curvatures = np.empty((bendings.size, sigmas.size))
    total = curvatures.size
    for i, bending in enumerate(bendings):
        base = ShapeParameters(model="shell", sigma=0.0, surface_tension=0.0, young_modulus=1.0,
                               bending_modulus=float(bending), poisson=poisson)
        for j, solution in enumerate(solve_sweep(base, sigmas, settings)):
            if not solution.success:
                raise RuntimeError(f"prefactor grid point E_B = {bending:g}, sigma = {sigmas[j]:g} "
                                   f"did not converge: {solution.message}")
            curvatures[i, j] = solution.edge_curvature
            if progress is not None:
                progress(i * sigmas.size + j + 1, total)
    scaling = bendings[:, None] ** -0.5 * sigmas[None, :] ** (2.0 / 3.0)
    slope = float(np.sum(curvatures * scaling) / np.sum(scaling**2))
    local = bendings[:, None] * curvatures**2 / sigmas[None, :] ** (4.0 / 3.0)
    return CurvaturePrefactorFit(prefactor=slope**2, slope=slope, local_prefactors=local,
                                 sigmas=sigmas, bendings=bendings, curvatures=curvatures)
