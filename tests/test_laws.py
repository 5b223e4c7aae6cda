"""The stretching laws as objects: tensions from the energy density, inversion, small-strain limit.

The shape equations use a law only through `StretchingLaw` (its compiled kernels): w per rest area,
tau_s, tau_phi, the isotropic tension and the inversion for lambda_s. These tests hold every entry
of `LAWS` to its definition, tau_s = gamma + (1/lambda_phi) dw/dlambda_s and tau_phi = gamma +
(1/lambda_s) dw/dlambda_phi, and to the issue's requirement that all laws agree with Hooke to first
order in the strain (same small-strain Y_2D and nu).
"""

import math

import numpy as np
import pytest

from capsule_elastometry.shape.laws import HOOKE, LAWS, SKALAK
from capsule_elastometry.shape.models import MODELS

STRETCHES = np.linspace(0.7, 1.6, 7)
GAMMA = 0.1
#: (law, nu, psi) over what each law admits
CASES = [("hooke", nu, 1.0) for nu in (-0.5, 0.0, 0.3, 0.5, 0.9)] + [
    ("neo-hookean", 0.5, 1.0), ("mooney-rivlin", 0.5, 0.0), ("mooney-rivlin", 0.5, 0.4), ("mooney-rivlin", 0.5, 1.0),
    ("skalak", 0.1, 1.0), ("skalak", 0.5, 1.0), ("skalak", 0.9, 1.0)]
IDS = [f"{law}-nu{nu}-psi{psi}" for law, nu, psi in CASES]


@pytest.mark.parametrize("name, poisson, psi", CASES, ids=IDS)
def test_tensions_are_the_energy_derivatives(name, poisson, psi):
    law = LAWS[name]
    ls, lp = np.meshgrid(STRETCHES, STRETCHES)
    # central differences, step 1e-5: truncation ~1e-10 w''' (w''' <~ 100 here) and rounding ~1e-16 / 1e-5
    h = 1e-5
    dw_ds = (law.energy_density(ls + h, lp, poisson, psi) - law.energy_density(ls - h, lp, poisson, psi)) / (2 * h)
    dw_dp = (law.energy_density(ls, lp + h, poisson, psi) - law.energy_density(ls, lp - h, poisson, psi)) / (2 * h)
    np.testing.assert_allclose(law.meridional_tension(ls, lp, GAMMA, poisson, psi), GAMMA + dw_ds / lp,
                               rtol=0, atol=1e-7)
    np.testing.assert_allclose(law.hoop_tension(ls, lp, GAMMA, poisson, psi), GAMMA + dw_dp / ls, rtol=0, atol=1e-7)
    np.testing.assert_allclose(law.isotropic_tension(STRETCHES, GAMMA, poisson, psi),
                               law.meridional_tension(STRETCHES, STRETCHES, GAMMA, poisson, psi), rtol=1e-14)


@pytest.mark.parametrize("name, poisson, psi", CASES, ids=IDS)
def test_inversion_is_monotone_and_exact(name, poisson, psi):
    law = LAWS[name]
    ls, lp = np.meshgrid(np.linspace(0.8, 1.6, 9), STRETCHES)
    tau_s = law.meridional_tension(ls, lp, GAMMA, poisson, psi)
    # Newton to the last bits of a double: 1e-13 relative leaves room for ~1e3 ulps of conditioning
    np.testing.assert_allclose(law.meridional_stretch(tau_s, lp, GAMMA, poisson, psi), ls, rtol=1e-13)
    # monotone: a larger tension at the same hoop stretch is a larger stretch
    tensions = np.linspace(-0.2, 3.0, 200)
    stretches = law.meridional_stretch(tensions, 1.1, 0.0, poisson, psi)
    finite = np.isfinite(stretches)
    assert np.all(np.diff(stretches[finite]) > 0)


def test_skalak_has_no_stretch_below_its_branch_and_says_so_with_nan():
    # on its monotone branch (dtau_s/dlambda_s > 0, lambda_s > lambda_min) Skalak's tau_s has a minimum;
    # a smaller tension has no solution there: NaN, which the integrator treats as an unphysical state
    lambda_min = math.sqrt((1 + 1.0) / (3 * (1 + 1.0)))  # nu = 1/2 (C = 1) at lambda_phi = 1
    lowest = SKALAK.meridional_tension(lambda_min, 1.0, 0.0, 0.5)
    assert lowest < 0
    assert math.isnan(SKALAK.meridional_stretch(lowest - 1e-3, 1.0, 0.0, 0.5))
    assert SKALAK.meridional_stretch(lowest + 1e-3, 1.0, 0.0, 0.5) > lambda_min


@pytest.mark.parametrize("name, poisson, psi", [case for case in CASES if case[0] != "hooke"],
                         ids=[i for i, case in zip(IDS, CASES) if case[0] != "hooke"])
def test_small_strain_limit_is_hooke(name, poisson, psi):
    # same small-strain Y_2D and nu: tensions agree to first order, so their difference is O(e^2)
    # and falls 100-fold when the strain falls 10-fold (between 1e-2 and 1e-3: 1e2 +- 20%)
    law = LAWS[name]
    differences = []
    for strain in (1e-2, 1e-3):
        ls, lp = 1 + strain, 1 - 0.4 * strain
        hooke = np.array([HOOKE.meridional_tension(ls, lp, 0.0, poisson), HOOKE.hoop_tension(ls, lp, 0.0, poisson)])
        other = np.array([law.meridional_tension(ls, lp, 0.0, poisson, psi),
                          law.hoop_tension(ls, lp, 0.0, poisson, psi)])
        assert np.all(np.abs(other - hooke) < 10 * strain**2)
        differences.append(np.abs(other - hooke).max())
        energy = abs(law.energy_density(ls, lp, poisson, psi) - HOOKE.energy_density(ls, lp, poisson))
        assert energy < 10 * strain**3  # the energies agree to second order
    assert differences[0] / differences[1] == pytest.approx(100, rel=0.2)


@pytest.mark.parametrize("name, poisson, message", [("neo-hookean", 0.3, "admits only"),
                                                    ("mooney-rivlin", 0.49, "admits only"),
                                                    ("skalak", -0.2, r"needs `poisson` in \(0, 1\)"),
                                                    ("skalak", 1.0, r"needs `poisson` in \(0, 1\)")])
def test_a_poisson_ratio_the_law_does_not_admit_is_an_error(name, poisson, message):
    with pytest.raises(ValueError, match=message):
        LAWS[name].check(poisson, 1.0)


def test_model_table_is_consistent():
    # the apex unknowns of the sphere have one value per unknown, and p0 = 2 gamma at the pressure slot
    for model in MODELS.values():
        apex = model.sphere_apex(0.25)
        assert len(apex) == model.n_apex
        assert apex[model.pressure_index] == 0.5
        assert model.bends <= model.elastic  # a liquid does not bend
        assert len(model.tension_like_ends) >= 1
