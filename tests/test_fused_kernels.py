"""The compiled passes that replaced whole-image numpy steps give what those steps gave.

Each kernel does the numpy arithmetic in the same order, so most checks are exact
equality against the plain numpy expression written out here (not the code under
test). The background is also checked against the polynomial summed term by term,
which rounds differently: to 1e-13 relative, a few hundred ulps of values ~1.
"""

import numpy as np
import pytest

from capsule_elastometry.contour import background, interface, segmentation
from capsule_elastometry.contour.interface import InterfaceLine
from capsule_elastometry.imaging.polygons import offset_polygon, signed_area
from capsule_elastometry.imaging.scene import capsule_scene
from capsule_elastometry.shape.parameters import ShapeParameters

RNG = np.random.default_rng(5)
SHAPE = (97, 131)  # odd sizes: no row or column count divides evenly


def surfaces_by_terms(coefficients, shape, degree=background.DEGREE):
    """A liquid's surface as the plain sum of its monomials c u**i v**j (the fit's scaled coordinates)."""
    rows, columns = shape
    v, u = np.mgrid[0:rows, 0:columns].astype(float)
    u, v = (u - columns / 2) / columns, (v - rows / 2) / rows
    terms = [(i, j) for i in range(degree + 1) for j in range(degree + 1 - i)]
    return sum(c * u**i * v**j for c, (i, j) in zip(coefficients, terms))


def fitted(shape):
    """A Background fitted to a tilted two-level image, and the line it was fitted about."""
    rows, columns = shape
    line = InterfaceLine(40.0, 0.05, columns, 0.0)
    y, x = np.mgrid[0:rows, 0:columns]
    image = np.where(line.below(shape), 150.0, 200.0) * (1 + 0.2 * x / columns) + RNG.normal(0, 1, shape)
    return background.fit_background(image, line), line, image


def share_below(line, shape):
    """Each pixel's share of its height (row - 0.5 ... row + 0.5) below ``line`` in its column."""
    rows, columns = np.mgrid[0:shape[0], 0:shape[1]]
    return np.clip(rows + 0.5 - line.y_at(columns), 0.0, 1.0)


def test_the_divided_image_is_the_image_over_the_joined_surfaces():
    liquids, line, image = fitted(SHAPE)
    field, divided = liquids.divide(image, line)
    assert np.array_equal(divided, image / field)  # the quotient of the field written
    share = share_below(line, SHAPE)
    columns = np.mgrid[0:SHAPE[0], 0:SHAPE[1]][1]
    # each side at its own level (150 below, 200 above, the same gradient), the pixels the line crosses in proportion:
    # a pixel given the other side's surface would be 50 off, a crossed one given either side's 50 x its other share
    # (the line crosses each column's pixel at a different height: shares from 0.02 to 0.98 here), the fit's own
    # error under noise of 1 is ~0.1
    expected = (150 * share + 200 * (1 - share)) * (1 + 0.2 * columns / SHAPE[1])
    assert np.all(np.abs(field - expected) < 1.5)
    crossed = (share > 0) & (share < 1)
    assert np.ptp(share[crossed]) > 0.9
    assert np.array_equal(liquids.divided(image, line), divided)
    upper_only = liquids.divided(image)
    above = share == 0
    assert np.array_equal(upper_only[above], divided[above]) and not np.array_equal(upper_only, divided)


def test_the_field_is_the_polynomial_of_each_side():
    liquids, line, image = fitted(SHAPE)
    field, _ = liquids.divide(image, line)
    # each side's values are one quadratic in (u, v) exactly: refitted by least squares on that side and summed
    # term by term, it reproduces them to rounding; a pixel given the other side's surface would stand out, and
    # the pixels the line crosses are the two sums in proportion to their shares below and above it
    share = share_below(line, SHAPE)
    surfaces = []
    for side in (share == 1, share == 0):
        rows, columns = np.nonzero(side)
        u, v = (columns - SHAPE[1] / 2) / SHAPE[1], (rows - SHAPE[0] / 2) / SHAPE[0]
        design = np.column_stack([u**i * v**j for i in range(3) for j in range(3 - i)])
        surfaces.append(surfaces_by_terms(np.linalg.lstsq(design, field[side], rcond=None)[0], SHAPE))
        assert np.max(np.abs(surfaces[-1][side] / field[side] - 1)) < 1e-13
    lower, upper = surfaces
    crossed = (share > 0) & (share < 1)
    joined = share * lower + (1 - share) * upper
    assert np.max(np.abs(joined[crossed] / field[crossed] - 1)) < 1e-13


@pytest.mark.parametrize("other", [InterfaceLine(52.3, -0.08, SHAPE[1], 0.0), InterfaceLine(40.0, 0.05, 131, 0.0),
                                   InterfaceLine(-5.0, 0.0, SHAPE[1], 0.0)])
def test_redividing_for_another_line_equals_dividing_for_it(other):
    liquids, line, image = fitted(SHAPE)
    field, divided = liquids.divide(image, line)
    liquids.redivide(image, field, divided, line, other)
    expected_field, expected = liquids.divide(image, other)
    assert np.array_equal(field, expected_field) and np.array_equal(divided, expected)


def test_grouped_columns_are_the_float64_means_of_the_blur():
    import cv2

    image = RNG.integers(0, 256, SHAPE).astype(np.uint8)
    blur = cv2.GaussianBlur(image.astype(np.float32), (0, 0), 1.0).astype(np.float64)
    count = SHAPE[1] // interface.GROUP
    means = blur[:, :count * interface.GROUP].reshape(SHAPE[0], count, interface.GROUP).mean(axis=2)
    expected = np.pad(means, ((interface.PAD, interface.PAD), (0, 0)), mode="edge")
    assert np.array_equal(interface.grouped_image(image), expected)


@pytest.mark.parametrize("size", [250, 10_000, 3_000_000])
def test_the_darkest_level_is_the_partitions(size):
    values = RNG.normal(1.0, 0.1, size).astype(np.float32)
    values[RNG.integers(0, size, 20)] = 0.3  # a few tied dark pixels
    k = segmentation.DARKEST_PIXELS
    assert segmentation._darkest(values.reshape(-1, 50)) == float(np.partition(values, k)[k])


def test_the_capsule_scene_is_the_numpy_composition():
    transmission, outer, inner = (RNG.random(SHAPE) for _ in range(3))
    dark, interior = RNG.random(SHAPE), 0.83
    assert np.array_equal(capsule_scene(transmission, outer, dark), transmission * (1 - outer) + dark * outer)
    clipped = np.minimum(inner, outer)
    expected = transmission * (1 - outer) + dark * (outer - clipped) + interior * clipped
    assert np.array_equal(capsule_scene(transmission, outer, dark, inner, interior), expected)
    low = transmission.astype(np.float32)  # the renderer's float32 scenes stay float32
    assert capsule_scene(low, outer.astype(np.float32), 0.2).dtype == np.float32


def test_polygon_neighbours_are_the_rolled_arrays():
    angle = np.linspace(0, 2 * np.pi, 37, endpoint=False)
    x, y = 50 + 20 * np.cos(angle) + RNG.normal(0, 0.1, 37), 40 - 15 * np.sin(angle)
    area = 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    assert signed_area(x, y) == area
    tx, ty = np.roll(x, -1) - np.roll(x, 1), np.roll(y, -1) - np.roll(y, 1)
    norm = np.hypot(tx, ty)
    moved = offset_polygon(x, y, 2.0)
    assert np.array_equal(moved[0], x + 2.0 * np.sign(area) * ty / norm)
    assert np.array_equal(moved[1], y - 2.0 * np.sign(area) * tx / norm)


def central_differences(problem, x, meshes, scale=1e-6):
    """The shooting residuals' Jacobian by central differences on the frozen meshes (one column per unknown)."""
    columns = []
    for j in range(x.size):
        step = scale * max(abs(x[j]), 1e-3)
        up, down = x.copy(), x.copy()
        up[j] += step
        down[j] -= step
        columns.append((problem.evaluate(up, meshes)[0] - problem.evaluate(down, meshes)[0]) / (2 * step))
    return np.column_stack(columns)


@pytest.mark.parametrize("asymmetric", [False, True])
def test_the_shooting_jacobian_matches_central_differences(asymmetric):
    # the perturbed trajectories of all segments are replayed in one compiled call, and at the asymmetric walk's
    # symmetric start the upper branch reuses the lower's. Forward differences of step 1e-7 of each unknown's scale
    # against central ones of 1e-6: they differ by the forward step's truncation, measured 1.1-1.7e-6 of the
    # Jacobian's largest entry; a row or column taken from the wrong trajectory would be off by O(1) of it. The
    # two-branch Jacobian replays on its meshes thinned to every other point, so its central differences do too
    from capsule_elastometry.shape._asymmetric import AsymmetricShooting
    from capsule_elastometry.shape._continuation import solve_by_continuation
    from capsule_elastometry.shape._shooting import SolverSettings, SymmetricShooting

    target = ShapeParameters(model="shell", sigma=1.0, surface_tension=0.3, young_modulus=1.0,
                             bending_modulus=1e-3).dimensionless()
    solved = solve_by_continuation(target, SolverSettings(), 6)
    problem, x = solved.problem, solved.outcome.x
    if asymmetric:
        problem = AsymmetricShooting(target.replace(gamma_b=target.gamma), SolverSettings(), 6)
        x = problem.global_unknowns(solved.outcome.x, solved.outcome.x)
    residual, ends, meshes = problem.evaluate(x)
    jacobian = problem.jacobian(x, ends, meshes)
    if asymmetric:
        meshes = problem._thinned_base(x, ends, meshes)[1]
    expected = central_differences(problem, x, meshes)
    assert np.max(np.abs(jacobian - expected)) < 1e-5 * np.max(np.abs(expected))
    assert isinstance(problem, SymmetricShooting) != asymmetric
