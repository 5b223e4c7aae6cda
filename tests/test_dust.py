"""Dust specks and small debris (up to 8 px) are excluded from the outline, not followed (issue 10).

Images from the independent microscope model (`independent.microscope`): a dark shell,
R0 = 150 px, Gaussian PSF of sd 1.5 px, 8-bit camera, with dust specks touching the
outline from outside or scattered over the image.
"""

import numpy as np
import pytest

from capsule_elastometry.contour.extract import extract_contour
from capsule_elastometry.shape import ShapeParameters, solve_shape
from independent.microscope import microscope_image, signed_distance

# the targets: the outline's RMS and mean distance from the truth, R0 and the heights. Without
# dust this image gives 0.008 px RMS, 0.002 px bias and heights within 0.05% (the heights' share is the
# extractor's own, unrelated to dust), so the targets leave room only for what a speck may still shift
RMS_PX = 0.1
BIAS_PX = 0.02
RELATIVE = 1e-3

TOUCHING = dict(count=6, touching=4, max_size=8.0)
SCATTERED = dict(count=10, touching=0, max_size=8.0)


@pytest.fixture(scope="module")
def shell():
    return solve_shape(ShapeParameters("shell", 0.5, surface_tension=0.1, young_modulus=1.0,
                                       bending_modulus=1e-3)).contour


def _check(contour, dust, seed):
    image, truth = microscope_image(contour.r, contour.z, outline_psi=contour.psi, rest_radius_px=150.0,
                                    size=(600, 400), psf=("gaussian", 1.5), dust=dust, seed=seed)
    result = extract_contour(image)
    assert result.success, result.message
    # the model's signed distance is > 0 inside: a speck followed shows as negative distances
    distance, _ = signed_distance(truth["outline"], np.column_stack([result.outline_x, result.outline_y]))
    assert np.sqrt(np.mean(distance**2)) <= RMS_PX
    assert abs(np.mean(distance)) <= BIAS_PX
    profile = result.profile
    for name in ("rest_radius", "height_upper", "height_lower"):
        assert getattr(profile, name) == pytest.approx(truth[name], rel=RELATIVE), name


@pytest.mark.parametrize("seed", [0, 1, 4])
def test_specks_touching_the_outline_are_not_followed(shell, seed):
    # seed 0 has a speck on the lower apex (it put the lower height 6% off), seed 1 two overlapping ones
    _check(shell, TOUCHING, seed)


def test_scattered_specks_are_ignored(shell):
    _check(shell, SCATTERED, 1)
