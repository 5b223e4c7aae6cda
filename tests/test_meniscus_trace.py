"""The extractor traces the interface line where it curves near a capsule under gravity (issue 13, part 3).

Images from the independent microscope model, whose interface is the solver's meniscus;
the truth is that meniscus. The cases of `meniscus_cases`: shells at Bond numbers
(R0/L_c)^2 = 1, 0.3 and 0.05, the meniscus descending to them, rising, and reaching the
image's borders.

Tolerance of the traced points: the noise floor of locating a Gaussian line is the
Cramer-Rao bound `line_position_bound` (0.046 px here, per block of 4 columns). The fit
of the band model over a median of 4 columns is less efficient than that bound (its
scatter is ~1.8 times it), so the RMS error must be within 3 bounds and the largest of
~200 points within 8 (3 sd of the fit's scatter plus margin). The mean error must be
within 0.05 px: systematics (the band model against a Gaussian line, the line's
curvature across the profile, ~0.01 px) and the mean's noise (~0.01 px). A bright
line has the dark one's bound; a plain step's is `step_position_bound` (0.095 px
for the liquids' 8 % difference), and the same multiples of it hold.
"""

import math

import numpy as np
import pytest

from capsule_elastometry.contour import extract_contour
from capsule_elastometry.contour.profile import from_interface_frame
from meniscus_cases import CASES, line_position_bound, meniscus_image, step_position_bound


@pytest.fixture(scope="module", params=list(CASES))
def case(request):
    _, image, truth = meniscus_image(request.param)
    result = extract_contour(image)
    assert result.success, result.message
    return request.param, truth, result


def traced_image_points(result):
    trace = result.meniscus
    return from_interface_frame(result.profile.axis_u + trace.side * trace.r, trace.z, result.interface)


def test_traced_line_is_the_meniscus(case):
    _, truth, result = case
    assert result.meniscus is not None
    x, y = traced_image_points(result)
    axis_x, interface_y = truth["centre"]
    error = y - (interface_y - np.interp(np.abs(x - axis_x), truth["interface_r"], truth["interface_z"]))
    bound = line_position_bound()
    assert math.sqrt(np.mean(error**2)) < 3 * bound
    assert np.max(np.abs(error)) < 8 * bound
    assert abs(np.mean(error)) < 0.05
    # both sides, from near the capsule out to the image's borders
    for side in (-1, 1):
        r = result.meniscus.r[result.meniscus.side == side]
        assert r.min() < truth["contact_radius"] + 20 and r.max() > axis_x - 20


def test_contact_points_are_where_the_outline_meets_the_meniscus(case):
    # The traced line stops ~15 px from the capsule and is extended by a quadratic in ln r through its 12
    # nearest points (systematic ~0.05 px on these menisci). Extending 12 points of sd ~0.09 px by ~30 % of
    # their span beyond it amplifies their noise ~4 times: ~0.35 px sd in height, 1 px is 3 sd. Across, the
    # outline is steep where the line meets it, so the radius is good to a few tenths of a px.
    _, truth, result = case
    trace = result.meniscus
    x, y = from_interface_frame(result.profile.axis_u + np.array([-1.0, 1.0]) * trace.contact_r, trace.contact_z,
                                result.interface)
    expected = np.array(truth["contact_points"])
    assert np.max(np.abs(x - expected[:, 0])) < 0.3
    assert np.max(np.abs(y - expected[:, 1])) < 1.0
    record = result.record()
    # the depth below the extractor's far-field line; that line is off the true far field by the
    # meniscus' tails within the image (< 0.5 px here), so 1.5 px
    assert record["meniscus_depth"] == pytest.approx(-truth["interface_z"][0], abs=1.5)


def test_a_straight_line_gives_no_meniscus(case):
    # the same capsule and conditions with a flat interface: the line near the capsule stays on the straight
    # line within the trace's noise, far below DEPARTURE_PX
    _, image, _ = meniscus_image(case[0], flat=True)
    result = extract_contour(image)
    assert result.success, result.message
    assert result.meniscus is None
    assert "meniscus_depth" not in result.record()


def test_outline_next_to_the_meniscus_is_as_good_as_elsewhere(case):
    # The edge model draws the line's band and the liquids' step along the traced meniscus: within 20 px of the
    # true contact points the outline is as close to the truth as elsewhere. Away from them its largest error on
    # these images is 0.08-0.09 px (noise and the blur's corner bias); 0.15 px leaves room for other noise
    # seeds. With the straight line drawn there the outline was off by 0.42-0.44 px.
    _, truth, result = case
    distance, near = outline_errors(truth, result)
    assert np.sum(near) > 100
    assert np.max(np.abs(distance[near])) < 0.15
    assert np.max(np.abs(distance[~near])) < 0.15


def outline_errors(truth, result):
    """(distance, near): the outline's points' signed distance (px) from the true outline, and whether each lies
    within 20 px of a true contact point."""
    from independent.microscope import signed_distance

    points = np.column_stack([result.outline_x, result.outline_y])
    distance, _ = signed_distance(truth["outline"], points)
    contacts = np.array(truth["contact_points"])
    near = np.min(np.linalg.norm(points[:, None, :] - contacts[None, :, :], axis=2), axis=1) < 20.0
    return distance, near


def test_profile_has_the_meniscus_contact_points(case):
    # ContourResult.profile's contact radius and height are where the outline meets the meniscus, and its heights
    # are measured from the far-field line. That line is off the true far field by the meniscus' tails (up to
    # ~0.9 px here), so the truth is taken to the extractor's frame first (`level`: the true far field's height
    # in it, at the axis). Radius: the contact points' tolerance of test_contact_points_are_where_the_outline_
    # meets_the_meniscus (0.3 px; the straight line's crossing was 3-8 px inside). Height: the extension's
    # noise, ~0.35 px sd for one point, ~0.25 px for the mean of two: 0.8 px is 3 sd. Apex heights: quadratic
    # fits to outline points good to < 0.1 px each, so 0.15 px.
    from capsule_elastometry.contour.profile import to_interface_frame

    _, truth, result = case
    profile = result.profile
    _, level = to_interface_frame(*truth["centre"], result.interface)
    assert abs(profile.contact_radius - truth["contact_radius"]) < 0.3
    assert abs(profile.contact_height - (truth["interface_z"][0] + level)) < 0.8
    assert abs(profile.height_upper - (truth["height_upper"] + level)) < 0.15
    assert abs(profile.height_lower - (truth["height_lower"] - level)) < 0.15
    assert result.record()["contact_radius"] == profile.contact_radius


def test_traced_line_follows_a_tilted_interface():
    # the interface and the capsule turned by 3 degrees: the trace follows the line's normal as it goes, so the
    # same noise bound holds, measured in the tilted frame of the truth
    _, image, truth = meniscus_image("heavy, Bond 1", tilt_deg=3.0)
    result = extract_contour(image)
    assert result.success and result.meniscus is not None, result.message
    x, y = traced_image_points(result)
    angle = math.radians(3.0)
    dx, dy = x - truth["centre"][0], y - truth["centre"][1]
    along, height = dx * math.cos(angle) + dy * math.sin(angle), dx * math.sin(angle) - dy * math.cos(angle)
    error = height - np.interp(np.abs(along), truth["interface_r"], truth["interface_z"])
    assert math.sqrt(np.mean(error**2)) < 3 * line_position_bound()


def test_overlay_draws_the_traced_meniscus(tmp_path):
    # the contour overlay marks the traced line and the contact points in magenta, which nothing else is drawn in
    import cv2

    from capsule_elastometry.contour.overlay import plot_overlay

    _, image, _ = meniscus_image("heavy, Bond 1")
    result = extract_contour(image)
    path = tmp_path / "overlay.png"
    plot_overlay(result, image, path)
    blue, green, red = np.moveaxis(cv2.imread(str(path)).astype(int), -1, 0)
    magenta = (red > 170) & (blue > 170) & (green < 90)
    assert np.sum(magenta) > 100
    plot_overlay(extract_contour(meniscus_image("heavy, Bond 1", flat=True)[1]), image, path)
    blue, green, red = np.moveaxis(cv2.imread(str(path)).astype(int), -1, 0)
    assert np.sum((red > 170) & (blue > 170) & (green < 90)) == 0


#: (case, look of `meniscus_cases.LOOKS`): a bright line on the three cases, a plain step on three (at Bond
#: number 0.05 the one the straight line's search finds, the lower liquid darker)
OTHER_LOOKS = [(name, "bright line") for name in CASES] + [
    ("heavy, Bond 1", "step"), ("light, Bond 0.3", "step"), ("heavy, Bond 0.05", "step, lower liquid darker")]


@pytest.fixture(scope="module", params=OTHER_LOOKS, ids=[" / ".join(pair) for pair in OTHER_LOOKS])
def other_look(request):
    name, look = request.param
    _, image, truth = meniscus_image(name, look=look)
    result = extract_contour(image)
    assert result.success, result.message
    return name, look, truth, result


def test_a_bright_line_and_a_step_are_traced_as_what_they_are(other_look):
    # the trace follows the line as the kind the straight line was found as, with the tolerances of the dark
    # line in units of the kind's own bound (the module docstring), and its contact points as the dark line's
    _, look, truth, result = other_look
    assert result.interface.kind == ("bright" if look == "bright line" else "step")
    assert result.meniscus is not None
    x, y = traced_image_points(result)
    axis_x, interface_y = truth["centre"]
    error = y - (interface_y - np.interp(np.abs(x - axis_x), truth["interface_r"], truth["interface_z"]))
    bound = line_position_bound() if look == "bright line" else step_position_bound()
    assert math.sqrt(np.mean(error**2)) < 3 * bound
    assert np.max(np.abs(error)) < 8 * bound
    assert abs(np.mean(error)) < 0.05
    trace = result.meniscus
    x, y = from_interface_frame(result.profile.axis_u + np.array([-1.0, 1.0]) * trace.contact_r, trace.contact_z,
                                result.interface)
    expected = np.array(truth["contact_points"])
    assert np.max(np.abs(x - expected[:, 0])) < 0.3
    assert np.max(np.abs(y - expected[:, 1])) < 1.0
    if look == "bright line":
        # the edge model draws a bright line's band along the meniscus too: undrawn, it pulled the contact points
        # 0.2-0.4 px in and the outline within 20 px of them was off by up to 0.35 px (now 0.07-0.11 px, the bound
        # of the dark line's `test_outline_next_to_the_meniscus_is_as_good_as_elsewhere`)
        distance, near = outline_errors(truth, result)
        assert np.max(np.abs(distance[near])) < 0.15


def test_a_straight_bright_line_or_step_gives_no_meniscus(other_look):
    # the line search places a bright line ~1 px off its centre (its detector's peak on the liquids' step): the
    # departure is measured from the band fitted to the far field, so a straight line stays straight
    name, look, _, _ = other_look
    result = extract_contour(meniscus_image(name, flat=True, look=look)[1])
    assert result.success, result.message
    assert result.meniscus is None


def test_debug_plot_draws_the_traced_meniscus(tmp_path):
    # the outline panel of --debug-plot draws the traced points and the contact points (converted to image px
    # here as the tests above do, from the result); a straight line draws neither
    from capsule_elastometry.contour import debug_plot

    _, image, _ = meniscus_image("heavy, Bond 1")
    stages = {}
    result = extract_contour(image, stages=stages)
    drawn = {line.get_label(): line for line in debug_plot.stages_figure(stages, result).axes[3].get_lines()}
    x, y = traced_image_points(result)
    assert np.array_equal(drawn[debug_plot.TRACED_MENISCUS].get_xdata(), x)
    assert np.array_equal(drawn[debug_plot.TRACED_MENISCUS].get_ydata(), y)
    trace = result.meniscus
    contact_x, contact_y = from_interface_frame(result.profile.axis_u + np.array([-1.0, 1.0]) * trace.contact_r,
                                                trace.contact_z, result.interface)
    assert np.array_equal(drawn[debug_plot.MENISCUS_CONTACTS].get_xdata(), contact_x)
    assert np.array_equal(drawn[debug_plot.MENISCUS_CONTACTS].get_ydata(), contact_y)
    path = tmp_path / "stages.png"
    debug_plot.plot_stages(stages, result, path)
    assert path.read_bytes()[:4] == b"\x89PNG"
    stages = {}
    flat = extract_contour(meniscus_image("heavy, Bond 1", flat=True)[1], stages=stages)
    labels = {line.get_label() for line in debug_plot.stages_figure(stages, flat).axes[3].get_lines()}
    assert "outline" in labels and not labels & {debug_plot.TRACED_MENISCUS, debug_plot.MENISCUS_CONTACTS}


def test_a_meniscus_line_along_a_straight_line_draws_that_line():
    # The edge model draws a traced meniscus as a `MeniscusLine`: with its nodes on a tilted straight line it must
    # draw what the straight `InterfaceLine` draws, the band's exact pixel coverage (a polygon of more vertices on
    # the same edges: equal to rounding), the same side of the line per pixel and the same offsets, and fit the
    # contact points in that line's frame
    from capsule_elastometry.contour.interface import InterfaceLine
    from capsule_elastometry.contour.meniscus import MeniscusLine

    line = InterfaceLine(100.3, 0.02, 200, 0.1, width=3.0, darkness=0.2)
    x = np.linspace(-50.0, 300.0, 701)
    contact_x = np.array([90.0, 150.0])
    curved = MeniscusLine(x, line.y_at(x), line, contact_x, line.y_at(contact_x))
    origin, shape = (20, 80), (40, 60)
    assert np.allclose(curved.band(origin, shape), line.band(origin, shape), atol=1e-9)
    assert np.array_equal(curved.below(shape, origin), line.below(shape, origin))
    points_x, points_y = np.array([30.0, 75.5, 140.2]), np.array([90.0, 103.1, 110.0])
    assert np.allclose(curved.offset(points_x, points_y), line.offset(points_x, points_y), atol=1e-9)
    for side in (-1, 1):
        frame = curved.contact_frame(side)
        assert frame.slope == pytest.approx(line.slope, abs=1e-9)
        assert frame.y_at(37.0) == pytest.approx(line.y_at(37.0), abs=1e-9)


def test_the_line_band_is_fitted_across_the_meniscus(case):
    # The edge model draws the line's band along the meniscus with a width and darkness fitted across the traced
    # curve. The truth is the same line on the same capsule with a flat interface, fitted along the straight line
    # as every image without gravity is. The curve's trace noise (~0.09 px per block) smears the profile by
    # ~0.09^2 / 3 px in width; 0.1 px and 0.005 in darkness are 3-5 times below what the meniscus' tails did to
    # the band fitted along the straight line (0.3-0.5 px wider, 0.006-0.026 paler).
    name, _, _ = case
    _, image, _ = meniscus_image(name)
    stages = {}
    extract_contour(image, stages=stages)
    drawn = stages["drawn_line"]
    flat = extract_contour(meniscus_image(name, flat=True)[1]).interface
    assert drawn is not stages["line"]
    assert abs(drawn.width - flat.width) < 0.1
    assert abs(drawn.darkness - flat.darkness) < 0.005
