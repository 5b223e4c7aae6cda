"""The stretching law as one object: its tensions are the derivatives of its energy density.

The shape equations use a law only through `StretchingLaw`: w per rest area, tau_s, tau_phi,
the isotropic tension and the inversion for lambda_s. These tests check the object against
its definitions, tau_s = gamma + (1/lambda_phi) dw/dlambda_s and tau_phi = gamma +
(1/lambda_s) dw/dlambda_phi, so that any law entered in `LAWS` is held to the same rules.
"""

import numpy as np
import pytest

from capsule_elastometry.shape.laws import HOOKE, LAWS
from capsule_elastometry.shape.models import MODELS

STRETCHES = np.linspace(0.7, 1.6, 7)
GAMMA = 0.1


def _python(function):
    return function.py_func


@pytest.mark.parametrize("name", LAWS)
@pytest.mark.parametrize("poisson", [-0.5, 0.0, 0.3, 0.5, 0.9])
def test_tensions_are_the_energy_derivatives(name, poisson):
    law = LAWS[name]
    w = _python(law.energy_density)
    ls, lp = np.meshgrid(STRETCHES, STRETCHES)
    # central differences, step 1e-5: truncation ~1e-10 w''' and rounding ~1e-16 / 1e-5 = 1e-11
    h = 1e-5
    dw_ds = (w(ls + h, lp, poisson) - w(ls - h, lp, poisson)) / (2 * h)
    dw_dp = (w(ls, lp + h, poisson) - w(ls, lp - h, poisson)) / (2 * h)
    np.testing.assert_allclose(_python(law.meridional_tension)(ls, lp, GAMMA, poisson), GAMMA + dw_ds / lp,
                               rtol=0, atol=1e-8)
    np.testing.assert_allclose(_python(law.hoop_tension)(ls, lp, GAMMA, poisson), GAMMA + dw_dp / ls,
                               rtol=0, atol=1e-8)


@pytest.mark.parametrize("name", LAWS)
def test_inversion_and_isotropic_tension(name):
    law = LAWS[name]
    ls, lp = np.meshgrid(STRETCHES, STRETCHES)
    tau_s = _python(law.meridional_tension)(ls, lp, GAMMA, 0.5)
    # the inversion is exact arithmetic for Hooke; 1e-12 leaves room for an iterative one
    np.testing.assert_allclose(_python(law.meridional_stretch)(tau_s, lp, GAMMA, 0.5), ls, rtol=1e-12)
    np.testing.assert_allclose(_python(law.isotropic_tension)(STRETCHES, GAMMA, 0.5),
                               _python(law.meridional_tension)(STRETCHES, STRETCHES, GAMMA, 0.5), rtol=1e-14)


def test_hooke_small_strain_modulus_is_young():
    # equibiaxial stretch of a Hookean sheet: tau = (lambda - 1) / ((1 - nu) lambda) -> Y_2D (lambda - 1) / (1 - nu)
    strain = 1e-6
    tau = _python(HOOKE.isotropic_tension)(1 + strain, 0.0, 0.3)
    assert tau == pytest.approx(strain / 0.7, rel=1e-5)


def test_model_table_is_consistent():
    # the apex unknowns of the sphere have one value per unknown, and p0 = 2 gamma at the pressure slot
    for model in MODELS.values():
        apex = model.sphere_apex(0.25)
        assert len(apex) == model.n_apex
        assert apex[model.pressure_index] == 0.5
        assert model.bends <= model.elastic  # a liquid does not bend
        assert len(model.tension_like_ends) >= 1
