"""Images that show no capsule to measure get a reason, not numbers (issue 10, part 1: bad input).

Scenes from the independent microscope model (`independent.microscope`), clutter
drawn as its absorbers: no capsule, two capsules, a capsule cut by the border
(also one hiding so much of the interface that no line is found), a pendant
drop on a needle (no interface), a capsule held by a needle or by a
capillary, a straight dark scratch across the capsule that the line search
takes for the interface (the halves then differ by tens of px: a failure of the
outline stage, not a warning), and a capsule that is not axisymmetric. Each must fail with the stage named and what to
try, in the library (`extract_contour`) and on the command line (exit code 1,
one line, no measured numbers on the screen or in the JSON record).
"""

import json
import math
import re

import cv2
import numpy as np
import pytest
from click.testing import CliRunner

from capsule_elastometry.cli.fit import main
from capsule_elastometry.contour import extract_contour
from capsule_elastometry.contour.result import LENGTH_KEYS
from capsule_elastometry.shape import ShapeParameters, solve_shape
from independent.microscope import densify_meridian, microscope_image, outline_polygon, render

#: 8-bit camera with read noise of 2 grey levels
CAMERA = dict(bits=8, read_noise=2.0)
#: transmission lost in a dark object (a needle, a capsule's silhouette: the model's dark level 0.25)
OPAQUE = 0.75


@pytest.fixture(scope="module")
def shell():
    return solve_shape(ShapeParameters("shell", 0.5, surface_tension=0.1, young_modulus=1.0,
                                       bending_modulus=1e-3)).contour


def rectangle(left, top, right, bottom):
    return np.array([[left, top], [right, top], [right, bottom], [left, bottom]], float)


def capsule(shell, rest_radius=120.0, size=(600, 400), **options):
    return microscope_image(shell.r, shell.z, outline_psi=shell.psi, rest_radius_px=rest_radius, size=size,
                            camera=CAMERA, **options)


def streak(y_middle, tilt_deg, width, size):
    """A straight band across the image (a scratch), ``width`` px, through (middle column, ``y_middle``)."""
    x = np.array([-50.0, size[0] + 50.0])
    y = y_middle + (x - (size[0] - 1) / 2) * math.tan(math.radians(tilt_deg))
    return np.array([[x[0], y[0] - width / 2], [x[1], y[1] - width / 2], [x[1], y[1] + width / 2],
                     [x[0], y[0] + width / 2]])


def pendant_drop(size=(500, 500), needle=12.0, radius=120.0):
    """A drop 1.15 times taller than wide hanging from a needle from the top border, in one liquid."""
    x, y = (size[0] - 1) / 2, 260.0
    neck = math.asin(needle / radius)
    angle = np.linspace(neck, 2 * math.pi - neck, 400)  # round the drop from the needle's right side
    drop = np.column_stack([x + radius * np.sin(angle), y - 1.15 * radius * np.cos(angle)])
    polygon = np.vstack([[[x + needle, -20.0]], drop, [[x - needle, -20.0]]])
    return render(polygon, size=size, interface_line=dict(kind="none"), liquids=(0.75, 0.75), camera=CAMERA)[0]


def held_by(shell, holder):
    """A capsule and, drawn over it, ``holder(truth)``: absorbers reaching it from the image border."""
    _, truth = capsule(shell)
    return capsule(shell, absorbers=holder(truth))[0]


def needle(truth):
    x, top = truth["centre"][0], truth["centre"][1] - truth["height_upper"]
    return [dict(polygon=rectangle(x - 8, -20, x + 8, top + 6), contrast=OPAQUE)]


def capillary(truth):
    """A glass capillary from the left border to the capsule's side above the line: dark walls, clear bore."""
    end, y = truth["contact_points"][0][0] + 12, truth["centre"][1] - 40
    return [dict(polygon=rectangle(-20, y - 25, end, y - 19), contrast=0.7),
            dict(polygon=rectangle(-20, y + 19, end, y + 25), contrast=0.7),
            dict(polygon=rectangle(-20, y - 19, end, y + 19), contrast=0.15)]


def two_capsules(shell):
    second = outline_polygon(*densify_meridian(shell.r, shell.z, shell.psi, 2e-3), 90.0, (500.0, 200.0))
    return capsule(shell, rest_radius=90.0, size=(700, 400), centre=(200.0, 200.0),
                   absorbers=[dict(polygon=second, contrast=OPAQUE)])[0]


def scratched(shell):
    """A faint interface (4%) and a darker straight scratch (20%) tilted by 6 degrees across the capsule."""
    return capsule(shell, interface_line=dict(kind="dark", contrast=0.04, width=1.0),
                   absorbers=[dict(polygon=streak(199.5, 6.0, 2.0, (600, 400)), contrast=0.2)])


#: scene -> (image maker, the message's start (the stage), a phrase of the reason, a phrase of what to try)
SCENES = {
    "no capsule": (lambda shell: render(None, size=(600, 400), camera=CAMERA)[0],
                   "capsule region: ", "no capsule", "--invert"),
    "two capsules": (two_capsules, "capsule region: ", "several candidate capsules", "--roi"),
    "cut by the left border": (lambda shell: capsule(shell, centre=(80.0, 200.0))[0],
                               "capsule region: ", "cut by the image border", "wholly inside"),
    "cut by the top border": (lambda shell: capsule(shell, centre=(300.0, 40.0))[0],
                              "capsule region: ", "cut by the image border", "wholly inside"),
    "cut by the left border, hiding most of the line": (
        lambda shell: capsule(shell, rest_radius=150.0, centre=(120.0, 200.0))[0], "interface line: ", "cut by",
        "wholly inside"),
    "pendant drop": (lambda shell: pendant_drop(), "interface line: ", "pendant drop", "liquid-liquid interface"),
    "capsule on a needle": (lambda shell: held_by(shell, needle), "capsule region: ", "needle", "free capsule"),
    "capsule on a capillary": (lambda shell: held_by(shell, capillary), "capsule region: ", "capillary",
                               "free capsule"),
}


@pytest.mark.parametrize("scene", SCENES)
def test_the_library_says_why_and_gives_no_outline(shell, scene):
    make, stage, reason, advice = SCENES[scene]
    result = extract_contour(make(shell))
    assert not result.success
    assert result.message.startswith(stage) and reason in result.message and advice in result.message, \
        result.message
    assert result.profile is None and result.outline_x is None


@pytest.mark.parametrize("scene", SCENES)
def test_the_command_line_says_why_in_one_line_and_exits_1(shell, scene, tmp_path):
    make, stage, reason, _ = SCENES[scene]
    path = tmp_path / "frame.png"
    cv2.imwrite(str(path), make(shell))
    outcome = CliRunner().invoke(main, [str(path), "--stage", "contour"])
    assert outcome.exit_code == 1, outcome.output
    lines = outcome.output.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in outcome.output, outcome.output
    line = lines[0].replace(str(path), "FILE")
    assert line.startswith("Error: FILE: ") and stage in line and reason in line, line
    assert not re.search(r"\d", line), line  # a reason, no numbers
    # the JSON record says why too (-q: without the note that it was written)
    record_path = tmp_path / "record.json"
    quiet = CliRunner().invoke(main, [str(path), "--stage", "contour", "--json", str(record_path), "-q"])
    assert quiet.exit_code == 1 and quiet.output == outcome.output, quiet.output
    record = json.loads(record_path.read_text())
    assert record["status"] == "failed" and reason in record["message"]
    assert not set(LENGTH_KEYS) & set(record), record  # no geometry in the record


def test_a_scratch_taken_for_the_interface_fails_the_outline_stage(shell):
    # today's line search takes the darker scratch for the interface; folded about its normal, the capsule's
    # halves differ by ~30 px RMS: that must be a failure naming the stage and the hints, not a warning
    image, truth = scratched(shell)
    result = extract_contour(image)
    assert not result.success
    assert result.message.startswith("outline: ") and "halves differ" in result.message
    assert "--interface-y" in result.message and "--interface-tilt" in result.message
    # the advice works: the given tilt is kept, and the outline is the capsule's
    hinted = extract_contour(image, interface_y=truth["interface_y"], interface_tilt=0.0)
    assert hinted.success, hinted.message
    # 2 px: the line detector marks a faint line's foot, as in tests/test_interface_line.py
    assert abs(hinted.interface.y_at(truth["centre"][0]) - truth["interface_y"]) < 2.0
    assert hinted.profile.rest_radius == pytest.approx(truth["rest_radius"], rel=2e-3)  # issue 4's target


def test_the_scratch_on_the_command_line(shell, tmp_path):
    path = tmp_path / "scratched.png"
    cv2.imwrite(str(path), scratched(shell)[0])
    for stage in (["--stage", "contour"], ["--sigma", "0.05", "-q"]):  # the full fit is not run either
        outcome = CliRunner().invoke(main, [str(path), *stage])
        assert outcome.exit_code == 1, outcome.output
        lines = outcome.output.strip().splitlines()
        assert len(lines) == 1 and "outline: " in lines[0] and "--interface-tilt" in lines[0], outcome.output
    hinted = CliRunner().invoke(main, [str(path), "--stage", "contour", "--interface-y", "199.5",
                                       "--interface-tilt", "0"])
    assert hinted.exit_code == 0, hinted.output


@pytest.mark.parametrize("shear", [3.0, 12.0])
def test_a_capsule_that_is_not_axisymmetric(shell, shear):
    # the upper half sheared sideways by up to `shear` px at its apex: by 3 px the halves differ by 1.5 px
    # RMS, a warning; by 12 px 6.2 px RMS, beyond the limit of max(3 px, 3% of R0 = 3.6 px), a failure
    r, z = densify_meridian(shell.r, shell.z, shell.psi, 2e-3)
    polygon = outline_polygon(r, z, 120.0, (299.5, 199.5))
    above = polygon[:, 1] < 199.5
    polygon[above, 0] += shear * (199.5 - polygon[above, 1]) / (199.5 - polygon[:, 1].min())
    image, _ = render(polygon, size=(600, 400), camera=CAMERA)
    result = extract_contour(image)
    if shear < 5.0:
        assert result.success and any(warning.startswith("outline: left and right halves differ")
                                      for warning in result.warnings), result.warnings
    else:
        assert not result.success
        assert result.message.startswith("outline: ") and "not axisymmetric" in result.message, result.message
