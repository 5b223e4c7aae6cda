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
from capsule_elastometry.contour import interface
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


@pytest.mark.parametrize("shape", [(300, 400), (300, 250)])
def test_noise_alone_shows_no_line(shape):
    # 100 images of white noise: a false line needs three blocks lined up at > 4 noise units each; an image
    # narrower than 256 px is searched in 32 px coarse blocks too
    for seed in range(100):
        noise = np.random.default_rng(seed).normal(180.0, 6.0, shape)
        assert find_interface_line(np.clip(noise, 0, 255).astype(np.uint8)) is None, seed


def _image(shell, **options):
    contour = shell.contour
    return microscope_image(contour.r, contour.z, outline_psi=contour.psi, rest_radius_px=150.0, size=(600, 400),
                            seed=4, **options)


#: (model, sigma/Y, R0 px, PSF, seed) of small capsules with a dark Gaussian band for an edge, under read noise of
#: 4 grey levels, framed with 0.4 R0 + 30 px on each side: the line search took a chance line through one side's
#: blocks and the caps' bands (the shells: the outline's halves 5.3, 26 and 13 px apart), or found none (the
#: membrane, whose frame of 178 px held 44 px of line on each side)
TIGHT_FRAMES = {"shell R0 60 disk": ("shell", 0.5, 60, ("disk", 3.0), 37),
                "shell R0 60 Airy": ("shell", 0.5, 60, ("airy", 2.5), 39),
                "shell R0 40 Gaussian": ("shell", 0.5, 40, ("gaussian", 1.5), 35),
                "membrane R0 40 disk": ("membrane", 0.05, 40, ("disk", 3.0), 85)}


@pytest.mark.parametrize("frame", TIGHT_FRAMES)
def test_a_small_capsule_in_a_tight_frame_leaves_the_line_found(frame):
    model, sigma, radius, psf, seed = TIGHT_FRAMES[frame]
    contour = solve_shape(ShapeParameters(model, sigma, surface_tension=0.1, young_modulus=1.0,
                                          bending_modulus=1e-3 if model == "shell" else 0.0)).contour
    margin = 0.4 * radius + 30
    size = (math.ceil(2 * contour.r.max() * radius + 2 * margin), math.ceil(np.ptp(contour.z) * radius + 2 * margin))
    image, truth = microscope_image(contour.r, contour.z, outline_psi=contour.psi, rest_radius_px=radius, size=size,
                                    psf=psf, edge=dict(kind="gaussian_band", depth=0.7, width=2.0),
                                    camera={"bits": 8, "read_noise": 4.0}, seed=seed)
    result = extract_contour(image)
    assert result.success, result.message
    # a level line through both sides: within the noise of a few blocks' points (~0.1 px over ~200 px)
    assert abs(result.interface.slope - truth["interface_slope"]) < 2e-3
    assert abs(result.interface.y_at(truth["centre"][0]) - truth["interface_y"]) < 0.5
    # R0 within 0.5 %: the 0.1 % is not met at these radii under this noise (docs/README.md)
    assert result.profile.rest_radius == pytest.approx(truth["rest_radius"], rel=5e-3)


def test_a_hint_finds_a_line_too_faint_to_search_for(shell):
    # 2.5% contrast under noise 5: the blind search finds nothing, the line within 8 px of the hint is found
    image, truth = _image(shell, interface_line=LINE | {"contrast": 0.025}, camera={"bits": 8, "read_noise": 5.0})
    blind = extract_contour(image)
    assert not blind.success and blind.message.startswith("interface line: ") and "--interface-y" in blind.message
    hinted = extract_contour(image, interface_y=truth["interface_y"] + 3.0)
    assert hinted.success, hinted.message
    assert abs(hinted.interface.y_at(truth["centre"][0]) - truth["interface_y"]) < 2.0
    assert hinted.profile.rest_radius == pytest.approx(truth["rest_radius"], rel=1e-3)


def test_a_tilt_hint_alone_restricts_the_search_to_that_slope(shell):
    image, truth = _image(shell, interface_tilt_deg=3.0)
    result = extract_contour(image, interface_tilt=math.radians(3.0))
    assert result.success, result.message
    assert abs(result.interface.slope - truth["interface_slope"]) < 1e-3


def test_invert_reads_a_bright_capsule_on_a_dark_background(shell):
    image, truth = _image(shell)
    normal = extract_contour(image)
    inverted = extract_contour(255 - image, invert=True)
    assert normal.success and inverted.success, inverted.message
    # inverted back, the image is the original plus a constant (255 - max - min): the same capsule
    assert inverted.profile.rest_radius == pytest.approx(truth["rest_radius"], rel=1e-3)
    assert inverted.profile.rest_radius == pytest.approx(normal.profile.rest_radius, rel=1e-4)
    assert not extract_contour(255 - image).success


def test_a_failure_names_the_capsule_stage_and_what_to_try():
    noise = np.random.default_rng(3).normal(180.0, 2.0, (300, 400))
    noise[150:152] -= 40.0  # a line, no capsule
    result = extract_contour(np.clip(noise, 0, 255).astype(np.uint8))
    assert not result.success
    assert result.message.startswith("capsule region: no capsule") and "--invert" in result.message


@pytest.mark.parametrize("tilt_deg", [0.0, -4.0])
def test_large_images_are_searched_binned_and_located_at_full_resolution(shell, tilt_deg, monkeypatch):
    # 3200 x 2400 px (7.7 MP): the candidate lines come from the image binned by 2 and are then located
    # at full resolution, which must give the line found without binning; a faint line (6% under noise
    # 6) on a step of 10% between the liquids, whose detector response peaks ~2 px towards the darker
    # liquid (the step's foot): its height within 3 px, the slope within 1e-3 as on small images
    contour = shell.contour
    image, truth = microscope_image(contour.r, contour.z, outline_psi=contour.psi, rest_radius_px=500.0,
                                    size=(3200, 2400), interface_tilt_deg=tilt_deg, seed=5,
                                    interface_line=LINE | {"contrast": 0.06}, camera={"bits": 8, "read_noise": 6.0})
    line = find_interface_line(image)
    assert line is not None
    assert abs(line.slope - truth["interface_slope"]) < 1e-3
    assert abs(line.y_at(truth["centre"][0]) - truth["interface_y"]) < 3.0
    monkeypatch.setattr(interface, "BINNED_SEARCH_ABOVE", image.size + 1)
    assert find_interface_line(image) == line


def test_band_jacobian_is_the_models_derivative():
    # the meniscus trace fits the band with the model's analytic Jacobian: it must be the
    # model's derivative, here against central differences of step 1e-6 (truncation ~1e-12,
    # rounding ~1e-16 / 1e-6 = 1e-10; observed <= 9e-10), over random bands
    from capsule_elastometry.contour.interface import _band_jacobian, _band_model

    rng = np.random.default_rng(1)
    offsets = np.linspace(-8.0, 8.0, 60)
    for _ in range(5):
        p = np.array([rng.uniform(-2, 2), rng.uniform(0.5, 5), rng.uniform(0.05, 0.9), rng.uniform(0.5, 2),
                      rng.uniform(0.3, 3)])
        numeric = np.column_stack([(_band_model(p + h, offsets, 1.3) - _band_model(p - h, offsets, 1.3)) / 2e-6
                                   for h in 1e-6 * np.eye(5)])
        assert np.allclose(_band_jacobian(p, offsets, 1.3), numeric, rtol=0, atol=1e-8)


@pytest.mark.parametrize("kind", ["dark", "bright", "step"])
def test_band_fit_finds_the_centre_of_each_kind(kind):
    # noise-free profiles drawn with scipy's erf, not the module's model: the liquids' levels 1 above and 0.9
    # below, times 0.7 (dark) or 1.3 (bright) within a sharp band of 2 px, or no band (step), blurred by a
    # Gaussian: each sharp jump of the scene becomes an erf. The band model is exact for these, so the centre
    # is found to the least squares' tolerance (observed < 1e-6 px); 1e-4 px is far below the trace's noise
    from scipy.special import erf

    blur, centre, offsets = 1.2, 0.37, np.arange(-8.0, 8.01, 0.25)
    band = {"dark": 0.7, "bright": 1.3, "step": 1.0}[kind]
    levels = [1.0, band, 0.9 * band, 0.9]  # above, the band's upper and lower halves, below
    profile = levels[0] + sum((after - before) * 0.5 * (1.0 + erf((offsets - edge) / (math.sqrt(2.0) * blur)))
                              for before, after, edge in zip(levels, levels[1:], centre + np.array([-1.0, 0, 1.0])))
    line = interface.InterfaceLine(100.0, 0.0, 0, math.nan, kind=kind)
    fitted = interface.fit_line_profile(line, offsets, profile, blur, exact_jacobian=True)
    assert fitted.intercept == pytest.approx(100.0 + centre, abs=1e-4)
    assert fitted.darkness == pytest.approx({"dark": 0.3, "bright": -0.3, "step": 0.0}[kind], abs=1e-4)
