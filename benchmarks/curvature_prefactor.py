"""Measure the edge-curvature prefactor C_E of eq. EBkappa1 with the solver and print it.

    python benchmarks/curvature_prefactor.py

Prints the fitted C_E next to the paper's 40.9, the local values
E_B kappa_s^2 / sigma^(4/3) over the grid, and the derived prefactors of
eq. EBkappa (nu = 1/2) that the paper gives as 9.3 and 84.1.
"""

import time

import numpy as np

from capsule_elastometry.shape import theory
from capsule_elastometry.studies.calibration import measure_curvature_prefactor


def main():
    start = time.perf_counter()
    fit = measure_curvature_prefactor(progress=lambda done, total: print(f"\r  solved {done}/{total}", end=""))
    print(f"\n  grid solved in {time.perf_counter() - start:.1f} s")
    print(f"C_E measured (fit through origin): {fit.prefactor:.4f}   paper: {theory.PAPER_CURVATURE_PREFACTOR}")
    print(f"C_E at the smallest load and E_B:  {fit.small_load_prefactor:.4f}")
    print("local E_B kappa^2 / sigma^(4/3): rows E_B =", ", ".join(f"{b:g}" for b in fit.bendings))
    print("                                 columns sigma/Y =", ", ".join(f"{s:g}" for s in fit.sigmas))
    with np.printoptions(precision=3, suppress=True):
        print(fit.local_prefactors)
    # eq. EBkappa at nu = 1/2: E_B = C_E^(3/4) 9^(-1/4) H^(1/2) sigma kappa^(-3/2), Y = 9 E_B / H^2
    bending_factor = fit.prefactor**0.75 * 9**-0.25
    print(f"eq. EBkappa prefactors (nu = 1/2): E_B {bending_factor:.3f} (paper 9.3), "
          f"Y_2D {9 * bending_factor:.3f} (paper 84.1)")


if __name__ == "__main__":
    main()
