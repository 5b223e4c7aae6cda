"""The measured edge-curvature prefactor (eq. EBkappa1) and its independent check."""

import numpy as np
import pytest

from capsule_elastometry.shape import theory
from capsule_elastometry.studies.calibration import measure_curvature_prefactor
from independent.discrete_energy import minimise_symmetric_shell


@pytest.fixture(scope="module")
def fit():
    return measure_curvature_prefactor()


def test_stored_prefactor_is_what_the_solver_measures(fit):
    # MEASURED_CURVATURE_PREFACTOR was produced by this very measurement, so this
    # test only guards against drift (solver changes, grid changes): it is stored
    # to 4 digits. The independent check is the next test.
    assert fit.prefactor == pytest.approx(theory.MEASURED_CURVATURE_PREFACTOR, rel=1e-3)


def test_measured_curvature_agrees_with_energy_minimisation(fit):
    # One grid point recomputed by direct minimisation of the discretised energy,
    # which shares no code with the shooting solver; its Richardson error estimate
    # (201 nodes, ~1e-5 relative) bounds the difference.
    i, j = list(fit.bendings).index(1e-3), list(fit.sigmas).index(0.4)
    discrete = minimise_symmetric_shell(0.4, 0.0, 1e-3, n_nodes=201)
    assert discrete["converged"]
    assert fit.curvatures[i, j] == pytest.approx(discrete["edge_curvature"],
                                                 abs=3 * discrete["error_estimate"]["edge_curvature"] + 1e-9)


def test_curvature_scales_as_inverse_square_root_of_bending(fit):
    # eq. kappas: kappa_s ~ E_B^(-1/2) at fixed sigma, the universal part of the law.
    # Over two decades of E_B the log-log slope at sigma/Y = 0.2 is -0.49 (observed).
    j = list(fit.sigmas).index(0.2)
    slope = np.polyfit(np.log(fit.bendings), np.log(fit.curvatures[:, j]), 1)[0]
    assert slope == pytest.approx(-0.5, abs=0.03)


def test_curvature_scales_as_two_thirds_power_of_load_at_small_loads(fit):
    # eq. kappas, elastic regime: kappa_s ~ sigma^(2/3) for small sigma/Y; observed
    # 0.66-0.68 for sigma/Y <= 0.2 at E_B = 1e-4. It steepens at larger loads
    # (0.83 between 0.2 and 1), where strains are no longer small.
    small = fit.sigmas <= 0.2
    slope = np.polyfit(np.log(fit.sigmas[small]), np.log(fit.curvatures[0, small]), 1)[0]
    assert slope == pytest.approx(2 / 3, abs=0.03)


def test_paper_prefactor_is_far_from_the_measured_one(fit):
    # the discrepancy the closing note reports: 40.9 vs ~1.8
    assert theory.PAPER_CURVATURE_PREFACTOR / fit.prefactor > 10
