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


def test_unmodelled_points_are_where_the_outline_is_off(case):
    # The points the extractor's edge model misdescribes next to a meniscus (the straight line's band, the
    # contact points) hold the outline's largest errors: outside them the outline is within 0.2 px of the
    # truth, inside them it is off by up to ~0.45 px (noise alone ~0.05 px)
    from independent.microscope import signed_distance

    _, truth, result = case
    unmodelled = result.meniscus.unmodelled
    assert unmodelled.shape == result.outline_x.shape and 0 < np.sum(unmodelled) < 0.3 * unmodelled.size
    distance, _ = signed_distance(truth["outline"], np.column_stack([result.outline_x, result.outline_y]))
    assert np.max(np.abs(distance[~unmodelled])) < 0.2
    assert np.max(np.abs(distance[unmodelled])) > 0.25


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
