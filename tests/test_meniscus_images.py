"""Images of capsules under gravity: the interface drawn as the solver's meniscus (issue 13, part 3).

Both image models draw it, the project's renderer and the independent microscope
model. The line's position is read off here by the simplest independent means, the
darkest point of each image column (a parabola through the three darkest pixels), on
noise-free images with equal liquids, where nothing but the line is dark.
"""

import math

import numpy as np
import pytest

from capsule_elastometry.imaging.rendering import Appearance, ImageGeometry, render_profile, render_shape
from capsule_elastometry.shape.parameters import ShapeParameters
from capsule_elastometry.shape.solver import solve_shape
from independent.microscope import microscope_image

#: a heavy membrane at Bond number 1 (R0 = L_c): a meniscus 0.13 R0 deep, 0.16 rad steep at the contact line
HEAVY_MEMBRANE = dict(model="membrane", sigma=1.0, surface_tension=0.1, young_modulus=1.0, gravity=1.0,
                      density_lower=1.0, density_upper=0.0, density_inside=1.5)
RADIUS_PX = 60.0


@pytest.fixture(scope="module")
def heavy():
    solution = solve_shape(ShapeParameters(**HEAVY_MEMBRANE))
    assert solution.success, solution.message
    return solution


def darkest_rows(image, columns, top, bottom):
    """Sub-pixel row of each column's minimum within rows [top, bottom): a parabola through the three lowest."""
    band = np.asarray(image, float)[top:bottom, columns]
    best = np.clip(np.argmin(band, axis=0), 1, band.shape[0] - 2)
    k = np.arange(columns.size)
    low, mid, high = band[best - 1, k], band[best, k], band[best + 1, k]
    return top + best + 0.5 * (low - high) / (low - 2 * mid + high)


def line_heights(truth_r, truth_z, axis_x, interface_y, columns):
    """The meniscus' image row at each column (z up, y down), from its profile in px."""
    return interface_y - np.interp(np.abs(columns - axis_x), truth_r, truth_z)


def test_microscope_model_draws_the_meniscus(heavy):
    # Equal liquids, no noise: the only dark thing outside the capsule is the line, a Gaussian of sd 1 px
    # blurred by a Gaussian PSF of sd 1 px (sd 1.4 px in all). A parabola through the three darkest samples
    # of a Gaussian of sd 1.4 px is off by at most ~0.04 px, and the curve (slope <= 0.16, curvature
    # radius >= ~300 px) moves a column's minimum from the curve by ~(w^2 kappa) ~ 0.01 px: 0.1 px bounds both.
    radius = heavy.parameters.radius
    image, truth = microscope_image(heavy.contour.r, heavy.contour.z, outline_psi=heavy.contour.psi,
                                    rest_radius_px=RADIUS_PX, size=(700, 300), liquids=(0.75, 0.75),
                                    interface_line=dict(contrast=0.3), camera=dict(bits=None),
                                    interface_profile=(heavy.meniscus.r / radius, heavy.meniscus.z / radius))
    axis_x, interface_y = truth["centre"]
    columns = np.concatenate([np.arange(10, int(axis_x - truth["contact_radius"]) - 4),
                              np.arange(int(axis_x + truth["contact_radius"]) + 5, 690)])
    found = darkest_rows(image, columns, int(interface_y) - 25, int(interface_y) + 25)
    expected = line_heights(truth["interface_r"], truth["interface_z"], axis_x, interface_y, columns)
    assert np.max(np.abs(found - expected)) < 0.1
    # the meniscus is there to see: 7.5 px deep at the contact line
    assert truth["interface_z"][0] < -7.0
    assert truth["contact_points"][1][1] == pytest.approx(interface_y - truth["interface_z"][0])


def test_project_renderer_draws_the_meniscus(heavy):
    # The renderer's line is a sharp band 2 px wide blurred by 1.5 px: its darkest point in a column lies on
    # the curve to ~0.05 px (parabola on a profile of sd ~1.6 px, plus the band's slope <= 0.16 across it)
    rendered = render_shape(heavy, ImageGeometry(rest_radius=RADIUS_PX, width=700, height=300),
                            Appearance(background_lower=0.80, noise=0.0, bit_depth=16))
    columns = np.concatenate([np.arange(10, int(rendered.axis_x - rendered.contact_radius) - 4),
                              np.arange(int(rendered.axis_x + rendered.contact_radius) + 5, 690)])
    top = int(rendered.interface_y) - 25
    found = darkest_rows(rendered.image, columns, top, top + 50)
    expected = line_heights(rendered.extra["meniscus_r"], rendered.extra["meniscus_z"], rendered.axis_x,
                            rendered.interface_y, columns)
    assert np.max(np.abs(found - expected)) < 0.1
    assert rendered.contact_radius == pytest.approx(heavy.meniscus.r[0] / heavy.parameters.radius * RADIUS_PX)


@pytest.mark.parametrize("model", ["project", "microscope"])
def test_a_flat_meniscus_draws_the_straight_line(model):
    # The curved-interface path with z = 0 everywhere must give the straight line's image: the same scene
    # drawn another way (polygon strips along the curve, or distances to it), equal to rounding
    theta = np.linspace(0.0, math.pi, 200)
    r, z = np.sin(theta), -np.cos(theta)
    flat = (np.linspace(1.0, 30.0, 50), np.zeros(50))
    if model == "project":
        geometry, look = ImageGeometry(rest_radius=40, width=200, height=120), Appearance(noise=0.0, bit_depth=16)
        straight = render_profile(theta, r, z, geometry, look).image.astype(float)
        curved = render_profile(theta, r, z, geometry, look, meniscus=flat).image.astype(float)
        tolerance = 2.0  # 16-bit levels: the strips' polygons differ from the straight bands by float rounding
    else:
        options = dict(rest_radius_px=40, size=(200, 120), camera=dict(bits=None))
        straight = microscope_image(r, z, **options)[0]
        curved = microscope_image(r, z, **options, interface_profile=flat)[0]
        tolerance = 1e-9
    assert np.max(np.abs(curved - straight)) <= tolerance
