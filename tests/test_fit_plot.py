"""Fit-quality figure: PNG written atomically, with and without image, and bad input refused before writing."""

import math

import numpy as np
import pytest

from capsule_elastometry.fitting.fit_plot import _outward_normals, plot_fit

CENTRE = (100.0, 95.0)
RADIUS = 60.0
#: figsize (12, 8) at 110 dpi
PNG_SHAPE = (880, 1320)


def circle(count, radius=RADIUS, phase=0.0):
    angle = phase + np.linspace(0.0, 2.0 * math.pi, count, endpoint=False)
    return CENTRE[0] + radius * np.cos(angle), CENTRE[1] + radius * np.sin(angle)


@pytest.fixture
def fit():
    """Outline on a circle with noise, the model circle and the residuals from it."""
    rng = np.random.default_rng(7)
    noise = rng.normal(0.0, 0.3, 240)
    angle = np.linspace(0.0, 2.0 * math.pi, 240, endpoint=False)
    outline_x = CENTRE[0] + (RADIUS + noise) * np.cos(angle)
    outline_y = CENTRE[1] + (RADIUS + noise) * np.sin(angle)
    model_x, model_y = circle(400)
    residuals = np.hypot(outline_x - CENTRE[0], outline_y - CENTRE[1]) - RADIUS
    return outline_x, outline_y, model_x, model_y, residuals


@pytest.fixture
def image():
    """A 200 x 200 bright image with a dark disc where the outline is."""
    rows, columns = np.mgrid[0:200, 0:200]
    inside = np.hypot(columns - CENTRE[0], rows - CENTRE[1]) < RADIUS
    return np.where(inside, 40.0, 200.0)


#: rim points where the line y = 125 meets the circle, and that (untilted) interface
RIM_Y = 125.0
RIM_HALF_WIDTH = math.sqrt(RADIUS ** 2 - (RIM_Y - CENTRE[1]) ** 2)
RIMS = [(CENTRE[0] - RIM_HALF_WIDTH, RIM_Y), (CENTRE[0] + RIM_HALF_WIDTH, RIM_Y)]
INTERFACE = (CENTRE[0], RIM_Y, 0.02)


def read_png(path):
    import matplotlib.image

    assert path.read_bytes().startswith(b"\x89PNG")
    return matplotlib.image.imread(str(path))


def assert_no_leftovers(directory, expected):
    assert sorted(entry.name for entry in directory.iterdir()) == sorted(expected)


def test_writes_png_with_image_rims_and_interface(tmp_path, fit, image):
    path = tmp_path / "fit.png"
    plot_fit(path, *fit, image=image, rim_points=RIMS, interface=INTERFACE, title="circle fit",
             rest_radius_px=RADIUS)
    assert read_png(path).shape[:2] == PNG_SHAPE
    assert_no_leftovers(tmp_path, ["fit.png"])


def test_writes_png_without_image(tmp_path, fit):
    path = tmp_path / "fit.png"
    plot_fit(path, *fit, image=None, rim_points=RIMS[:1], interface=INTERFACE)
    assert read_png(path).shape[:2] == PNG_SHAPE
    assert_no_leftovers(tmp_path, ["fit.png"])


def test_image_is_drawn(tmp_path, fit, image):
    plot_fit(tmp_path / "with.png", *fit, image=image)
    plot_fit(tmp_path / "without.png", *fit)
    with_image = read_png(tmp_path / "with.png")
    without_image = read_png(tmp_path / "without.png")
    # the dark disc makes the figure with the image clearly darker on average
    assert with_image[..., :3].mean() < without_image[..., :3].mean() - 0.02


def test_image_from_file(tmp_path, fit, image):
    import cv2

    image_path = tmp_path / "capsule.png"
    assert cv2.imwrite(str(image_path), image.astype(np.uint8))
    plot_fit(tmp_path / "fit.png", *fit, image=image_path, rim_points=RIMS)
    assert read_png(tmp_path / "fit.png").shape[:2] == PNG_SHAPE
    assert_no_leftovers(tmp_path, ["capsule.png", "fit.png"])


def test_replaces_existing_file(tmp_path, fit):
    path = tmp_path / "fit.png"
    path.write_bytes(b"old")
    plot_fit(path, *fit)
    assert read_png(path).shape[:2] == PNG_SHAPE
    assert_no_leftovers(tmp_path, ["fit.png"])


def test_zero_residuals_are_drawn(tmp_path, fit):
    outline_x, outline_y, model_x, model_y, residuals = fit
    plot_fit(tmp_path / "fit.png", outline_x, outline_y, model_x, model_y, np.zeros_like(residuals))
    assert read_png(tmp_path / "fit.png").shape[:2] == PNG_SHAPE


def bad_inputs(fit):
    outline_x, outline_y, model_x, model_y, residuals = fit
    non_finite = residuals.copy()
    non_finite[3] = np.nan
    return {
        "residuals too short": ((outline_x, outline_y, model_x, model_y, residuals[:-1]), {}),
        "outline x and y differ": ((outline_x, outline_y[:-1], model_x, model_y, residuals), {}),
        "model x and y differ": ((outline_x, outline_y, model_x, model_y[:-5], residuals), {}),
        "empty": (([], [], model_x, model_y, []), {}),
        "empty model": ((outline_x, outline_y, [], [], residuals), {}),
        "non-finite residual": ((outline_x, outline_y, model_x, model_y, non_finite), {}),
        "infinite outline": ((np.where(np.arange(240) == 5, np.inf, outline_x), outline_y, model_x, model_y,
                              residuals), {}),
        "three rim points": (fit, {"rim_points": RIMS + [(1.0, 2.0)]}),
        "rim point of 3 numbers": (fit, {"rim_points": [(1.0, 2.0, 3.0)]}),
        "short interface": (fit, {"interface": (100.0, 125.0)}),
        "negative rest radius": (fit, {"rest_radius_px": -5.0}),
        "1-D image": (fit, {"image": np.arange(10.0)}),
        "missing image file": (fit, {"image": "/nonexistent/capsule.png"}),
    }


BAD_CASES = list(bad_inputs((np.zeros(240),) * 5))


@pytest.mark.parametrize("case", BAD_CASES)
def test_bad_input_raises_and_writes_nothing(tmp_path, fit, case):
    arguments, options = bad_inputs(fit)[case]
    with pytest.raises(ValueError):
        plot_fit(tmp_path / "fit.png", *arguments, **options)
    assert_no_leftovers(tmp_path, [])


@pytest.mark.parametrize("case", ["residuals too short", "non-finite residual"])
def test_bad_input_leaves_existing_file_untouched(tmp_path, fit, case):
    path = tmp_path / "fit.png"
    path.write_bytes(b"previous figure")
    arguments, options = bad_inputs(fit)[case]
    with pytest.raises(ValueError):
        plot_fit(path, *arguments, **options)
    assert path.read_bytes() == b"previous figure"
    assert_no_leftovers(tmp_path, ["fit.png"])


def test_mismatch_message_names_the_lengths(tmp_path, fit):
    outline_x, outline_y, model_x, model_y, residuals = fit
    with pytest.raises(ValueError, match=r"residuals.*\(240,\).*\(239,\)"):
        plot_fit(tmp_path / "fit.png", outline_x, outline_y, model_x, model_y, residuals[:-1])


@pytest.mark.parametrize("clockwise", [False, True])
def test_normals_point_outward_on_a_circle(clockwise):
    x, y = circle(50)
    points = np.column_stack((x, y))[::-1 if clockwise else 1]
    radial = (points - CENTRE) / RADIUS
    assert np.allclose(_outward_normals(points), radial, atol=1e-2)
