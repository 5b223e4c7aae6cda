"""The renderer and its pixel convention: x right, y down, pixel centres at integers."""

import math

import numpy as np
import pytest

from capsule_elastometry.imaging.coverage import polygon_coverage
from capsule_elastometry.imaging.polygons import offset_polygon, signed_distance
from capsule_elastometry.imaging.rendering import Appearance, ImageGeometry, render_profile, write_image


def square(x0, y0, x1, y1):
    return np.array([x0, x1, x1, x0]), np.array([y0, y0, y1, y1])


def test_pixel_convention_tiny_exact_example():
    # the unit square centred on (0, 0) is exactly pixel [0, 0] (row 0, column 0)
    coverage = polygon_coverage(*square(-0.5, -0.5, 0.5, 0.5), (2, 3))
    assert np.array_equal(coverage, [[1, 0, 0], [0, 0, 0]])
    # x is the column: a rectangle over x in [1, 2] covers half of columns 1 and 2 of row 0
    coverage = polygon_coverage(*square(1.0, -0.5, 2.0, 0.5), (2, 4))
    assert np.allclose(coverage, [[0, 0.5, 0.5, 0], [0, 0, 0, 0]], atol=1e-15)
    # y is the row, pointing down
    coverage = polygon_coverage(*square(-0.5, 0.75, 0.5, 1.25), (3, 1))
    assert np.allclose(coverage[:, 0], [0, 0.5, 0], atol=1e-15)


def test_coverage_is_exact_area_for_triangles_and_any_orientation():
    x, y = np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0])
    expected = [[0.25, 0.125], [0.125, 0.0]]
    assert np.allclose(polygon_coverage(x, y, (2, 2)), expected, atol=1e-15)
    assert np.allclose(polygon_coverage(x[::-1], y[::-1], (2, 2)), expected, atol=1e-15)


def test_coverage_of_a_disk_sums_to_its_area_and_matches_fine_sampling():
    angle = np.linspace(0, 2 * np.pi, 20000, endpoint=False)
    x, y = 40.3 + 25 * np.cos(angle), 30.7 + 25 * np.sin(angle)
    coverage = polygon_coverage(x, y, (64, 80))
    polygon_area = 0.5 * abs(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    assert coverage.sum() == pytest.approx(polygon_area, rel=1e-12)
    factor = 32
    rows, columns = np.mgrid[0:64 * factor, 0:80 * factor]
    inside = (((columns + 0.5) / factor - 0.5 - 40.3) ** 2 + ((rows + 0.5) / factor - 0.5 - 30.7) ** 2 < 625)
    sampled = inside.reshape(64, factor, 80, factor).mean(axis=(1, 3))
    assert np.max(np.abs(sampled - coverage)) < 0.01


def test_coverage_of_polygons_beyond_the_image_is_clipped_exactly():
    coverage = polygon_coverage(*square(-10.0, 0.0, 5.0, 1.0), (3, 4))
    assert np.allclose(coverage, [[0.5] * 4, [0.5] * 4, [0] * 4])


@pytest.mark.parametrize("bad", [dict(x=[0, 1], y=[0, 1]), dict(x=[0, 1, np.nan], y=[0, 1, 2])])
def test_coverage_rejects_bad_polygons(bad):
    with pytest.raises(ValueError):
        polygon_coverage(bad["x"], bad["y"], (4, 4))


def sphere_profile():
    s = np.linspace(0, np.pi, 400)
    return s, np.sin(s), -np.cos(s)


def test_rendered_sphere_outline_and_image_agree_with_truth():
    s, r, z = sphere_profile()
    geometry = ImageGeometry(rest_radius=30.0, width=96, height=80, axis_x=47.3, interface_y=39.6)
    look = Appearance(noise=0.0, blur=0.0, line_width=0.0, bit_depth=16, background_lower=0.8)
    rendered = render_profile(s, r, z, geometry, look)
    distance = np.hypot(rendered.outline_x - 47.3, rendered.outline_y - 39.6)
    assert np.allclose(distance, 30.0, atol=1e-3)
    image = rendered.image / 65535.0
    dark = (0.8 - image) / (0.8 - 0.2)
    assert dark.sum() == pytest.approx(np.pi * 900, rel=2e-3)
    assert rendered.height_upper == pytest.approx(30.0) and rendered.contact_radius == pytest.approx(30.0)
    # counter-clockwise on screen: up the right side
    right = rendered.outline_x > 47.3 + 1
    assert np.all(np.diff(rendered.outline_y[right][:50]) < 0)


def test_tilt_turns_the_capsule_clockwise_on_screen():
    s, r, z = sphere_profile()
    z = 0.5 * z  # an ellipse: its long axis follows the interface line
    geometry = ImageGeometry(rest_radius=30.0, width=96, height=96, axis_x=47.0, interface_y=47.0, tilt=0.2)
    rendered = render_profile(s, r, z, geometry, Appearance(noise=0.0))
    far = np.argmax(rendered.outline_x)
    assert rendered.outline_y[far] > 47.0  # the right end goes down


def test_signed_distance_is_positive_outside():
    angle = np.linspace(0, 2 * np.pi, 4000, endpoint=False)
    x, y = 10 * np.cos(angle), -10 * np.sin(angle)  # counter-clockwise on screen
    distance = signed_distance(np.array([11.0, 9.5, 0.0]), np.array([0.0, 0.0, -12.0]), x, y)
    assert np.allclose(distance, [1.0, -0.5, 2.0], atol=1e-4)
    inner = offset_polygon(x, y, -2.0)
    assert np.allclose(np.hypot(*inner), 8.0, atol=1e-6)



def _exact_distance(px, py, x, y):
    """Distance of points from a closed polygon by brute force over all its edges (independent of the k-d tree)."""
    ax, ay, ex, ey = x, y, np.roll(x, -1) - x, np.roll(y, -1) - y
    t = np.clip(((px[:, None] - ax) * ex + (py[:, None] - ay) * ey) / (ex**2 + ey**2), 0.0, 1.0)
    return np.min(np.hypot(px[:, None] - ax - t * ex, py[:, None] - ay - t * ey), axis=1)


def test_an_inward_offset_past_a_kink_is_the_inner_parallel_curve():
    # a lens of two circular arcs (radius 100 px, centres at y = -+R cos a) meeting in kinks that turn by 2 a:
    # the rim's inner edge 6 px in is each arc's concentric circle of radius 94 px, and the two meet on the axis
    # at x = +-sqrt(94^2 - (R cos a)^2) (76.92 px), not where the kink's vertex moved along its bisector (78.1 px)
    radius, a, depth = 100.0, 1.0, 6.0
    angle = np.linspace(-a, a, 401)
    arc_x, arc_y = radius * np.sin(angle), radius * (np.cos(angle) - np.cos(a))
    x = np.concatenate([arc_x, arc_x[::-1][1:-1]])
    y = np.concatenate([-arc_y, arc_y[::-1][1:-1]])
    inner_x, inner_y = offset_polygon(x, y, -depth)
    # the chords' sagitta (3e-4 px) is the polygon's own departure from the arcs
    assert np.allclose(_exact_distance(inner_x, inner_y, x, y), depth, atol=1e-3)
    tip = math.sqrt((radius - depth) ** 2 - (radius * math.cos(a)) ** 2)
    assert np.max(inner_x) == pytest.approx(tip, abs=1e-3) and np.min(inner_x) == pytest.approx(-tip, abs=1e-3)
    # the loop cut out held the 2 x 8 vertices on each side of each kink that ran on beyond the other arc's circle
    assert inner_x.size < x.size
    # and a smooth outline's inward offset is still every vertex moved along its normal (nothing cut)
    circle = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    ring_x, ring_y = offset_polygon(10 * np.cos(circle), -10 * np.sin(circle), -2.0)
    assert ring_x.size == 400


def test_noise_level_and_bit_depth():
    s, r, z = sphere_profile()
    geometry = ImageGeometry(rest_radius=10.0, width=64, height=48)
    rendered = render_profile(s, r, z, geometry, Appearance(noise=0.02, bit_depth=16, line_width=0.0, seed=5))
    assert rendered.image.dtype == np.uint16
    corner = rendered.image[:8, :8] / 65535.0
    assert np.std(corner) == pytest.approx(0.02 * 0.6, rel=0.3)
    assert render_profile(s, r, z, geometry, Appearance(bit_depth=8)).image.dtype == np.uint8


@pytest.mark.parametrize("field, value", [("kind", "bright"), ("blur", -1.0), ("bit_depth", 12), ("noise", np.nan)])
def test_appearance_rejects_bad_values_naming_them(field, value):
    with pytest.raises(ValueError, match=field):
        Appearance(**{field: value})


def test_geometry_rejects_bad_values():
    with pytest.raises(ValueError, match="rest_radius"):
        ImageGeometry(rest_radius=-1)
    with pytest.raises(ValueError, match="width"):
        ImageGeometry(width=3)


def test_write_image_round_trips(tmp_path):
    import cv2
    image = (np.arange(48 * 64).reshape(48, 64) * 20).astype(np.uint16)
    write_image(tmp_path / "a.png", image)
    assert np.array_equal(cv2.imread(str(tmp_path / "a.png"), cv2.IMREAD_UNCHANGED), image)
    with pytest.raises(ValueError, match="path"):
        write_image(tmp_path / "a.jpg", image)
