"""One vocabulary: physical moduli are young_modulus, bending_modulus, surface_tension everywhere.

The names of the previous release keep working for one release, with a DeprecationWarning,
so scripts written against them still run and are told what to change.
"""

import warnings

import pytest

from capsule_elastometry.shape.parameters import DIMENSIONLESS_GROUPS, ShapeParameters

NEW = dict(model="shell", sigma=0.5, surface_tension=0.1, young_modulus=2.0, bending_modulus=3e-3,
           surface_tension_b=0.2)
OLD = dict(model="shell", sigma=0.5, gamma=0.1, young=2.0, bending=3e-3, gamma_b=0.2)


def test_old_keywords_warn_and_build_the_same_parameters():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        old = ShapeParameters(**OLD)
    assert old == ShapeParameters(**NEW)
    messages = sorted(str(warning.message).split("; ")[1] for warning in caught
                      if issubclass(warning.category, DeprecationWarning))
    assert messages == ["use bending_modulus", "use surface_tension", "use surface_tension_b", "use young_modulus"]


@pytest.mark.parametrize("old, new", [("gamma", "surface_tension"), ("young", "young_modulus"),
                                      ("bending", "bending_modulus"), ("gamma_b", "surface_tension_b")])
def test_old_attributes_warn_and_read_the_new_fields(old, new):
    parameters = ShapeParameters(**NEW)
    with pytest.warns(DeprecationWarning, match=f"use {new}"):
        assert getattr(parameters, old) == getattr(parameters, new)


def test_new_names_raise_no_warning_and_unknown_keywords_fail():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ShapeParameters(**NEW).dimensionless()
    with pytest.raises(TypeError, match="youngs"):
        ShapeParameters(model="membrane", sigma=0.5, youngs=1.0)


def test_parameter_record_uses_the_physical_names():
    record = ShapeParameters(**NEW).as_dict()
    assert set(record) == {"model", "sigma", "surface_tension", "young_modulus", "bending_modulus", "poisson",
                           "radius", "surface_tension_b", "law", "mooney_rivlin_psi", "volume_ratio"}


def test_dimensionless_group_keys_are_named_for_what_they_are():
    assert set(DIMENSIONLESS_GROUPS) == {"reduced_sigma", "reduced_surface_tension", "reduced_bending"}
    reduced = ShapeParameters(**NEW).dimensionless()
    assert reduced.reduced_bending == pytest.approx(3e-3 / 2.0)


def test_fit_names_of_one_release_ago_warn():
    import numpy as np

    from capsule_elastometry.fitting import ShapeFit, fit_shape

    fit = ShapeFit(success=True, message="", model="shell", names=("young_modulus", "reduced_bending"),
                   values=np.array([1.0, 2e-3]), stderr=np.array([0.1, 1e-4]), reduced_bending=2e-3)
    with pytest.warns(DeprecationWarning, match="ShapeFit.reduced_bending"):
        assert fit.bending == 2e-3
    with pytest.warns(DeprecationWarning, match="reduced_bending"):
        assert fit.bending_modulus == fit.value("reduced_bending") == 2e-3
    # the keyword is renamed before the arguments are checked, so a bad contour still warns first
    with pytest.warns(DeprecationWarning, match="reduced_bending="), pytest.raises(ValueError, match="contour"):
        fit_shape(object(), 0.5, bending=1e-3)
    with pytest.raises(TypeError, match="bendng"):
        fit_shape(object(), 0.5, bendng=1e-3)
