"""The fit's first solve of an image continues from a grid node's solution (`outline_model.anchor_solution`).

Two properties matter: the shape is the one solved from the sphere (the
shooting equations have one solution on the branch, whatever the start), and
the node's solution does not depend on what the process solved before (a
fit's result must not depend on which images its process fitted first, or
``--jobs`` and dask would not reproduce ``--jobs 1``).
"""

import numpy as np
import pytest

from capsule_elastometry.fitting import outline_model
from capsule_elastometry.fitting.outline_model import ANCHOR_NODES_PER_DECADE, anchor_solution
from capsule_elastometry.shape import ShapeParameters, solve_shape

#: spread over the space the fit visits: loads 0.05-2, gamma 0.01-0.5 of Y_2D, E_B 1e-4-1e-2 of Y_2D R0^2
POINTS = [ShapeParameters("shell", 0.5, surface_tension=0.1, young_modulus=1.0, bending_modulus=1e-3),
          ShapeParameters("shell", 0.05, surface_tension=0.01, young_modulus=1.0, bending_modulus=1e-4),
          ShapeParameters("shell", 2.0, surface_tension=0.5, young_modulus=1.0, bending_modulus=1.3e-2),
          ShapeParameters("membrane", 0.3, surface_tension=0.07, young_modulus=1.0),
          ShapeParameters("membrane", 1.7, surface_tension=0.02, young_modulus=1.0, poisson=0.3)]


@pytest.mark.parametrize("parameters", POINTS, ids=lambda p: f"{p.model}-{p.sigma}")
def test_the_anchored_solve_is_the_solve_from_the_sphere(parameters):
    # Newton stops at residuals of 1e-11 on both paths: the shapes agree to ~1e-10 of R0; 1e-8 leaves room for the
    # conditioning of the shooting problem (its Jacobian's condition number is ~1e2 here)
    anchor = anchor_solution(parameters, None)
    assert anchor is not None and anchor.parameters != parameters
    anchored, direct = solve_shape(parameters, start=anchor), solve_shape(parameters)
    assert anchored.success and direct.success
    for name in ("height", "height_lower", "contact_radius", "pressure", "adsorption_energy"):
        assert getattr(anchored, name) == pytest.approx(getattr(direct, name), rel=1e-8, abs=1e-10), name


def test_the_node_is_within_half_a_grid_step_and_shared_by_its_cell():
    parameters = POINTS[0]
    node = anchor_solution(parameters, None).parameters
    half_step = 10 ** (0.5 / ANCHOR_NODES_PER_DECADE)
    for name in ("sigma", "surface_tension", "bending_modulus"):
        ratio = getattr(node, name) / getattr(parameters, name)
        assert 1 / half_step <= ratio <= half_step, name
    nearby = ShapeParameters("shell", 0.51, surface_tension=0.102, young_modulus=1.0, bending_modulus=1.02e-3)
    assert anchor_solution(nearby, None) is anchor_solution(parameters, None)


def test_the_node_solution_does_not_depend_on_what_the_process_solved_before():
    outline_model._anchors.clear()
    first = anchor_solution(POINTS[0], None)
    for other in POINTS[1:]:
        solve_shape(other, start=anchor_solution(other, None))
    outline_model._anchors.clear()
    again = anchor_solution(POINTS[0], None)
    assert again is not first
    np.testing.assert_array_equal(again.contour.r, first.contour.r)
    np.testing.assert_array_equal(again.contour.z, first.contour.z)


def test_asymmetric_and_gravity_solves_have_no_anchor():
    asymmetric = ShapeParameters("shell", 0.5, surface_tension=0.1, surface_tension_b=0.2, young_modulus=1.0,
                                 bending_modulus=1e-3)
    heavy = ShapeParameters("shell", 0.005, surface_tension=0.0025, young_modulus=0.05, bending_modulus=5e-10,
                            radius=1e-3, gravity=9.81, density_lower=1500.0, density_upper=1000.0,
                            density_inside=1700.0)
    assert anchor_solution(asymmetric, None) is None and anchor_solution(heavy, None) is None
