"""The interface line on images from the independent microscope model (issue 10, part 1: the line stage).

Each image shows a dark shell (sigma/Y = 0.5, gamma/Y = 0.1, E_B/(Y R0^2) = 1e-3,
R0 = 150 px) under one condition the issue names: heavy Gaussian or shot noise,
a faint, bright or missing line (the step between the liquids alone), a 40%
step, a tilt of +-5 degrees, a 50% illumination gradient or vignetting. The
extraction must succeed, put the line's slope within 1e-3 (0.06 degrees: over
the 430 px of the capsule's base that is 0.4 px; 2e-3 for the faint line) and its height at the axis
within 2 px (the line detector marks a line's centre, a step's foot; the fit
frees the interface height in any case), and give R0 within the issue's 0.1%.
Images of noise alone must show no line at all.
"""

import math

import numpy as np
import pytest

from independent.microscope import microscope_image

from capsule_elastometry.contour import extract_contour
from capsule_elastometry.contour.interface import find_interface_line
from capsule_elastometry.shape.parameters import ShapeParameters
from capsule_elastometry.shape.solver import solve_shape

LINE = dict(kind="dark", contrast=0.15, width=1.0)
CONDITIONS = {
    "read noise 12 grey levels": dict(camera={"bits": 8, "read_noise": 12.0}),
    "shot noise 12 grey levels": dict(camera={"bits": 8, "full_well": 450}),
    "line contrast 5%, noise 4": dict(interface_line=LINE | {"contrast": 0.05}, camera={"bits": 8, "read_noise": 4.0}),
    "bright line": dict(interface_line=LINE | {"kind": "bright"}),
    "the step alone": dict(interface_line=LINE | {"kind": "none"}, liquids=(0.80, 0.60)),
    "40% step": dict(liquids=(0.80, 0.48)),
    "tilt +5 degrees": dict(interface_tilt_deg=5.0),
    "tilt -5 degrees": dict(interface_tilt_deg=-5.0),
    "gradient 50%": dict(illumination={"gradient": 0.5, "gradient_angle_deg": 30.0}),
    "vignetting 50%": dict(illumination={"vignetting": 0.5}),
}


@pytest.fixture(scope="module")
def shell():
    return solve_shape(ShapeParameters("shell", 0.5, surface_tension=0.1, young_modulus=1.0, bending_modulus=1e-3))


@pytest.mark.parametrize("condition", CONDITIONS)
def test_the_line_and_the_capsule_are_found(shell, condition):
    contour = shell.contour
    image, truth = microscope_image(contour.r, contour.z, outline_psi=contour.psi, rest_radius_px=150.0,
                                    size=(600, 400), seed=3, **CONDITIONS[condition])
    result = extract_contour(image)
    assert result.success, result.message
    line = result.interface
    # the faint line's points scatter by ~0.4 px, seen over ~500 px in a few blocks: 2e-3 there
    assert abs(line.slope - truth["interface_slope"]) < (2e-3 if "5%" in condition else 1e-3)
    assert abs(line.y_at(truth["centre"][0]) - truth["interface_y"]) < 2.0
    assert result.profile.rest_radius == pytest.approx(truth["rest_radius"], rel=1e-3)


def test_noise_alone_shows_no_line():
    # 100 images of white noise: a false line needs three blocks lined up at > 4 noise units each
    for seed in range(100):
        noise = np.random.default_rng(seed).normal(180.0, 6.0, (300, 400))
        assert find_interface_line(np.clip(noise, 0, 255).astype(np.uint8)) is None, seed
