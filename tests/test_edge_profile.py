"""The edge position from the image's own profile (issue 10, part 2), on images of the independent microscope model;
and its panel in the debug plot.

Edge profiles: exponential rim darkening ('rim', 4 and 12 px), a uniform band ('band', 6 px),
a Gaussian band without a step ('gaussian_band', the outline at its centre), a dark
silhouette with a bright halo; point-spread functions: Gaussian (sd 1.5 px), defocus
disk (radius 3 px), Airy (first dark ring at 2.5 px). The model draws each profile
relative to the solver's outline by its own definition (`independent.microscope`).

Targets (the issue's): outline RMS <= 0.1 px, mean signed distance (bias) <= 0.02 px,
<= 0.03 px within 30 px of the interface line, R0 and heights within 0.1%. The camera's
noise (8 bit, shot noise of a 20000 e- well) scatters one image's bias by ~0.002 px
(0.03 px RMS over ~1800 points correlated over ~10: sd 0.03 / sqrt(180)), so a bias
over the target is the extractor's, not the noise's. A target not met yet is an xfail
with the measured value (`KNOWN_SHORTFALLS`); the case's other targets are still asserted.
"""

import math
import warnings

import cv2
import numpy as np
import pytest
from click.testing import CliRunner

from independent import edge_cases
from independent.microscope import microscope_image, signed_distance

from capsule_elastometry.cli.fit import main
from capsule_elastometry.contour import debug_plot, edges
from capsule_elastometry.contour.extract import extract_contour
from capsule_elastometry.shape import ShapeParameters, solve_shape

RMS_PX = 0.1
BIAS_PX = 0.02
BIAS_NEAR_LINE_PX = 0.03
NEAR_LINE_PX = 30.0
RELATIVE = 1e-3
REST_RADIUS_PX = 150.0
#: the profiles with a rim, band or halo (a dark silhouette's outline is tests/test_extraction's)
EDGES = {name: edge for name, edge in edge_cases.EDGES.items() if name != "dark"}
PSFS, CAMERA = edge_cases.PSFS, edge_cases.CAMERA
#: spread over shapes, profiles and PSFs (every profile and every PSF at least twice)
CASES = [("shell", "rim4", "disk3"), ("shell", "halo", "gauss1.5"), ("shell", "gauss2", "airy2.5"),
         ("membrane", "band6", "airy2.5"), ("membrane", "gauss2", "gauss1.5"), ("membrane", "rim12", "disk3"),
         ("shell", "band6", "gauss1.5"), ("membrane", "halo", "airy2.5")]
#: every profile with every PSF, on the shell
SLOW_CASES = [("shell", edge, psf) for edge in EDGES for psf in PSFS if ("shell", edge, psf) not in CASES]
#: (case) -> targets not met yet (measured at these seeds)
KNOWN_SHORTFALLS = {}


@pytest.fixture(scope="module")
def contours():
    return {"shell": solve_shape(ShapeParameters("shell", 0.5, surface_tension=0.1, young_modulus=1.0,
                                                 bending_modulus=1e-3)).contour,
            "membrane": solve_shape(ShapeParameters("membrane", 0.05, surface_tension=0.1,
                                                    young_modulus=1.0)).contour}


def _image(contour, edge, psf, seed, camera=CAMERA, grow=0, rest_radius=REST_RADIUS_PX, **options):
    """The microscope model's image of ``contour`` (a margin of 0.4 R0 + 30 px about it) and its truth; ``grow`` px
    wider and higher moves the capsule by half that against the pixel grid; ``options`` are `microscope_image`'s
    (``centre``, say). ``edge`` names any of `edge_cases.EDGES`, the dark silhouette too."""
    return microscope_image(contour.r, contour.z, outline_psi=contour.psi, rest_radius_px=rest_radius,
                            size=_frame_size(contour, rest_radius, grow), psf=PSFS[psf],
                            edge=edge_cases.EDGES[edge], camera=camera, seed=seed, **options)


def _frame_size(contour, rest_radius, grow=0):
    """(width, height) px of a frame with a margin of 0.4 R0 + 30 px about ``contour``, ``grow`` px larger."""
    margin = 0.4 * rest_radius + 30
    return (int(2 * contour.r.max() * rest_radius + 2 * margin) + grow,
            int((contour.z.max() - contour.z.min()) * rest_radius + 2 * margin) + grow)


def _measured(contour, case, seed):
    image, truth = _image(contour, case[1], case[2], seed)
    result = extract_contour(image)
    assert result.success, result.message
    points = np.column_stack([result.outline_x, result.outline_y])
    outward = -signed_distance(truth["outline"], points)[0]
    (x0, y0), slope = truth["centre"], truth["interface_slope"]
    near = np.abs((points[:, 1] - y0) - slope * (points[:, 0] - x0)) / math.hypot(1.0, slope) < NEAR_LINE_PX
    measured = dict(rms=float(np.sqrt(np.mean(outward**2))), bias=float(np.mean(outward)),
                    bias_near_line=float(np.mean(outward[near])))
    for name in ("rest_radius", "height_upper", "height_lower"):
        measured[name] = getattr(result.profile, name) / truth[name] - 1.0
    return measured


def _check(case, measured):
    limits = dict(rms=RMS_PX, bias=BIAS_PX, bias_near_line=BIAS_NEAR_LINE_PX, rest_radius=RELATIVE,
                  height_upper=RELATIVE, height_lower=RELATIVE)
    missed = {name: value for name, value in measured.items() if not abs(value) <= limits[name]}
    expected = KNOWN_SHORTFALLS.get(case, ())
    unexpected = {name: value for name, value in missed.items() if name not in expected}
    assert not unexpected, f"{case}: {unexpected} exceed {limits}"
    if missed:
        pytest.xfail(f"{case}: {missed} (targets {limits})")


@pytest.mark.parametrize("case", CASES, ids=["/".join(case) for case in CASES])
def test_outline_on_target_for_every_edge_profile(contours, case):
    _check(case, _measured(contours[case[0]], case, seed=CASES.index(case)))


@pytest.mark.slow
@pytest.mark.parametrize("case", SLOW_CASES, ids=["/".join(case) for case in SLOW_CASES])
def test_outline_on_target_for_every_profile_and_psf(contours, case):
    _check(case, _measured(contours[case[0]], case, seed=50 + SLOW_CASES.index(case)))


#: seeds of the R0 = 60 px images: one image's bias scatters by sd 0.009 px (~700 outline points, the rim's
#: levels trading off against the step), their mean by 0.0037 px, so a mean over the target is the extractor's
SMALL_SEEDS = range(1, 7)
#: the estimated rim's interior level, averaged over those images, against the model's (edge_cases.EDGES):
#: within 3 standard errors of the mean (one image's scatters by sd 0.0008, measured), 0.001; each 0.001 moves
#: the step by ~0.003 px (`edges._typical`)
INTERIOR_LEVEL = 0.001


def test_a_small_rimmed_capsule_is_unbiased(contours):
    # R0 = 60 px, a 4 px exponential rim: near the contact points the profiles' deep samples, which read the
    # interior, would read the interface line and the other liquid (the interior level 0.0023 low on average)
    contour = contours["shell"]
    margin = 0.4 * 60 + 30
    size = (int(2 * contour.r.max() * 60 + 2 * margin), int((contour.z.max() - contour.z.min()) * 60 + 2 * margin))
    biases, interiors = [], []
    for seed in SMALL_SEEDS:
        image, truth = microscope_image(contour.r, contour.z, outline_psi=contour.psi, rest_radius_px=60.0, size=size,
                                        psf=PSFS["gauss1.5"], edge=EDGES["rim4"], camera=CAMERA, seed=seed)
        result = extract_contour(image)
        assert result.success, result.message
        points = np.column_stack([result.outline_x, result.outline_y])
        biases.append(np.mean(-signed_distance(truth["outline"], points)[0]))
        estimate = result.extra["edge_model"].profile
        assert estimate.hypothesis == "rim"
        interiors.append(estimate.levels[1] / estimate.levels[0])  # the columns: background, interior, rim
    assert abs(np.mean(biases)) <= BIAS_PX
    assert np.mean(interiors) == pytest.approx(EDGES["rim4"]["interior"], abs=INTERIOR_LEVEL)


def _coverage_image(contour, edge, seed):
    """An image of benchmarks/extraction_systematic.py's coverage check (R0 = 100 px, Gaussian PSF 1 px, shot noise)
    and its truth."""
    size = (int(2 * contour.r.max() * 100 + 120), int(np.ptp(contour.z) * 100 + 120))
    return microscope_image(contour.r, contour.z, outline_psi=contour.psi, rest_radius_px=100.0, size=size,
                            edge=EDGES[edge], camera=CAMERA, seed=seed)


def test_a_contact_corner_cut_off_by_the_opening_is_not_bridged_as_dust(contours):
    # the coverage image of the shell with a 6 px band, shot noise, seed 1020 (benchmarks/extraction_systematic.py:
    # R0 = 100 px, Gaussian PSF 1 px): the mask's opening cut the right corner's tip off, a column 4 px high that
    # reached 0.1 px past the band about the (not yet fitted) line within which a cut-off pixel is the corner's; the
    # rest counted as dust, and bridging it put the first pass 5.5 px inside, the contact fit's curve 11 px out
    # (outline RMS 0.91 px, contact radius 4% out, E_B 31 total standard errors off)
    image, truth = _coverage_image(contours["shell"], "band6", seed=1020)
    result = extract_contour(image)
    assert result.success, result.message
    outward = -signed_distance(truth["outline"], np.column_stack([result.outline_x, result.outline_y]))[0]
    assert np.sqrt(np.mean(outward**2)) <= RMS_PX
    assert result.profile.contact_radius == pytest.approx(truth["contact_radius"], rel=RELATIVE)



@pytest.mark.parametrize("psf", PSFS)
@pytest.mark.parametrize("grow", [0, 1])
def test_a_uniform_band_in_a_membranes_kink_gives_its_contact_radius(contours, psf, grow):
    # noise-free 16-bit images, so that what is left is the extractor's, at two placements on the pixel grid half a
    # px apart: the contact fits drew a 6 px band as an offset polygon whose inner edge ran on into a loop in the
    # kink and, from the corners of the curve's closure, into the fitted pixels (contact radius 0.05-0.06% out at
    # one placement, 0.12-0.15% at the other, where the accuracy benchmark's images sit); the model draws the band
    # as the union of the walls'
    image, truth = _image(contours["membrane"], "band6", psf, seed=0, camera=dict(bits=16), grow=grow)
    result = extract_contour(image)
    assert result.success, result.message
    assert result.profile.contact_radius == pytest.approx(truth["contact_radius"], rel=RELATIVE)



#: how far a membrane's contact point may move with the line's placement on the pixel grid, px: a third of the 0.1%
#: target at R0 = 60 px (0.06 px), so that the placement leaves room for the rest of the extractor's error
PLACEMENT_PX = 0.02


@pytest.mark.parametrize("phase", [0.0, 0.25, 0.5, 0.75])
def test_a_membranes_contact_point_does_not_follow_the_lines_place_on_the_pixel_grid(contours, phase):
    # noise-free 16-bit, dark, R0 = 60 px, the axis meeting the interface ``phase`` px below a pixel centre: the
    # liquids' background stepped at the pixels' centres, so the row the line crosses counted wholly as one liquid
    # and the contact fits' scene (multiplied by that field) put the contact point +0.093, -0.059, -0.004 and
    # +0.043 px off at these phases; the crossed row now mixes the two surfaces by its share on either side
    contour, rest_radius = contours["membrane"], 60.0
    width, height = _frame_size(contour, rest_radius)
    image, truth = _image(contour, "dark", "gauss1.5", seed=0, camera=dict(bits=16), rest_radius=rest_radius,
                          centre=(width / 2, height // 2 + phase))
    result = extract_contour(image)
    assert result.success, result.message
    assert abs(result.profile.contact_radius - truth["contact_radius"]) < PLACEMENT_PX


#: the interface line's centre at the axis, px: a line found elsewhere (a capsule's edge) is several px off, and the
#: line's own systematic error next to a Gaussian band is < 0.1 px
LINE_PX = 0.2


@pytest.mark.parametrize("psf", PSFS)
def test_the_line_beside_a_small_capsule_that_hides_most_of_it(contours, psf):
    # R0 = 40 px: the membrane spans 86 of the image's 178 columns, the line is seen over 46 on each side, less than
    # a coarse block (64 columns); the blocks started at column 0 read the left stretch alone, and one block is no
    # candidate ("no interface line"), until a block flush with the right border reads the right stretch
    image, truth = _image(contours["membrane"], "gauss2", psf, seed=3, rest_radius=40.0)
    result = extract_contour(image)
    assert result.success, result.message
    (x0, y0), slope = truth["centre"], truth["interface_slope"]
    assert abs(result.interface.y_at(x0) - y0) < LINE_PX and abs(result.interface.slope - slope) < 1e-3


def test_the_line_beside_a_small_capsule_whose_edge_outshines_it_in_its_block(contours):
    # R0 = 40 px, noise-free 16 bit, placed as in the accuracy benchmark (grow=1): the leftmost coarse block holds
    # 46 columns of the line and the shell's edge, a Gaussian band 70% deep, whose response is that block's
    # strongest; with the strongest alone taken, the line was seen in one block (the right border's) and the
    # image refused ("no interface line")
    image, truth = _image(contours["shell"], "gauss2", "disk3", seed=0, camera=dict(bits=16), rest_radius=40.0, grow=1)
    result = extract_contour(image)
    assert result.success, result.message
    (x0, y0), slope = truth["centre"], truth["interface_slope"]
    assert abs(result.interface.y_at(x0) - y0) < LINE_PX and abs(result.interface.slope - slope) < 1e-3


@pytest.mark.parametrize("edge", ["rim4", "rim12"])
def test_a_small_capsules_rim_is_estimated_from_profiles_clear_of_the_line(contours, edge):
    # R0 = 40 px: the shell's caps are 26 px high, so no profile 25 px deep stays clear of the line; every point's
    # then was used, and their samples, across the line and up to the other cap's rim, put a 4 px exponential rim
    # at 5 px and its interior 0.15 too dark, the outline 0.13 px out and R0 0.4% large (12 px rim: 0.09 px);
    # the profiles are now cut to the depth at which enough of them are clear (16 px here)
    image, truth = _image(contours["shell"], edge, "gauss1.5", seed=4, rest_radius=40.0)
    result = extract_contour(image)
    assert result.success, result.message
    outward = -signed_distance(truth["outline"], np.column_stack([result.outline_x, result.outline_y]))[0]
    assert abs(np.mean(outward)) <= BIAS_PX and np.sqrt(np.mean(outward**2)) <= RMS_PX
    assert result.profile.rest_radius == pytest.approx(truth["rest_radius"], rel=RELATIVE)


#: residual RMS of a contact fit (normalised levels) that models the pixels: the camera's noise there is ~0.009
#: (shot noise of ~14000 e-, 8-bit steps, 0.5 DN read noise), so twice that
CONTACT_FIT_RMS = 0.02


def test_the_contact_fits_draw_a_gaussian_band_as_estimated(contours, monkeypatch):
    # the coverage image of the shell with a Gaussian band, shot noise, seed 1024 (R0 = 100 px, Gaussian PSF 1 px):
    # drawn as the edge model's uniform band, as sharp as the small blur the profile's fit left it, the contact
    # fits' pixels were off by 0.10 RMS, their curves 0.25 px in, the contact radius 0.2% in
    image, truth = _coverage_image(contours["shell"], "gauss2", seed=1024)
    fits, fit_contacts = [], edges.fit_contacts

    def recording(*arguments):
        found = fit_contacts(*arguments)
        fits.extend(found[2])
        return found

    monkeypatch.setattr(edges, "fit_contacts", recording)
    result = extract_contour(image)
    assert result.success, result.message
    assert result.extra["edge_model"].profile.hypothesis == "band"
    assert len(fits) == 2 and all(fit.rms < CONTACT_FIT_RMS for fit in fits)
    assert result.profile.contact_radius == pytest.approx(truth["contact_radius"], rel=RELATIVE)


#: half-width (px) of the stretch about the axis where a Gaussian band's outline ran in at the apexes
APEX_REACH = 12.0


def test_a_gaussian_band_is_located_at_the_apexes(contours):
    # the coverage image of the shell with a Gaussian band, seed 1024: drawn in the edge model as a uniform band of
    # the Gaussian's variance, whose flat bottom's minimum followed the pixel grid, the outline within 12 px of each
    # apex (where it runs along the pixel rows) came out 0.034 and 0.025 px in (0.03-0.06 px on the six images of
    # seeds 1020-1025, the upper apex 0.21-0.34% low); now within 0.01 px
    image, truth = _coverage_image(contours["shell"], "gauss2", seed=1024)
    result = extract_contour(image)
    assert result.success, result.message
    points = np.column_stack([result.outline_x, result.outline_y])
    outward = -signed_distance(truth["outline"], points)[0]
    x0, y0 = truth["centre"]
    for apex in (points[:, 1] < y0, points[:, 1] > y0):
        assert abs(np.mean(outward[apex & (np.abs(points[:, 0] - x0) < APEX_REACH)])) <= BIAS_PX


#: the estimated step against the truth: its error is the outline's bias, so the bias target bounds it
STEP_PX = 0.02


@pytest.mark.parametrize("edge, psf, hypotheses", [("rim4", "gauss1.5", ("rim",)), ("band6", "disk3", ("rim",)),
                                                   ("halo", "airy2.5", ("halo", "halo rim")), ("gauss2", "disk3", ("band",)),
                                                   ("rim12", "airy2.5", ("rim",))])
def test_estimated_profile_steps_where_the_outline_is(contours, edge, psf, hypotheses):
    # sampling lines 0.7 px outside the truth outline (the model's own polygon), away from the interface line:
    # the estimate must put the step 0.7 px in, whatever the profile, and name the PSF's family
    image, truth = _image(contours["shell"], edge, psf, seed=7)
    polygon = truth["outline"]
    x, y, normal_x, normal_y = edges.resample(*edges.orient(polygon[:, 0], polygon[:, 1]))
    shift = 0.7
    x, y = x + shift * normal_x, y + shift * normal_y
    rows = np.arange(image.shape[0])[:, None]
    # normalised by the liquids' known grey levels (8 bit, lower 0.78, upper 0.70 of full scale)
    background = np.where(rows > truth["interface_y"], 0.78, 0.70) * 255.0 * np.ones(image.shape)
    offset = truth["interface_y"] - y
    model = edges.estimate_edge_model(image / background, x, y, normal_x, normal_y, offset > 15.0, offset < -15.0)
    estimate = model.profile
    assert estimate.hypothesis in hypotheses
    assert estimate.psf == PSFS[psf][0]
    assert estimate.step == pytest.approx(-shift, abs=STEP_PX)


#: the fitted profile against the mean measured one (RMS, normalised levels): the 8-bit camera's noise on the
#: mean of the outline's profiles is ~6e-4 (measured misfits 2e-4 to 8e-4 on the calibration images); a profile
#: the fit did not follow, or a model drawn from other parameters, is off by far more
PROFILE_MISFIT = 2e-3


def test_the_debug_plot_shows_the_estimated_edge_profile(contours):
    # below the four image panels: the mean profile across the outline, the model fitted to it, the hypothesis
    image, _ = _image(contours["shell"], "rim4", "gauss1.5", seed=7)
    stages = {}
    result = extract_contour(image, stages=stages)
    estimate = result.extra["edge_model"].profile
    figure = debug_plot.stages_figure(stages, result)
    *image_panels, panel = figure.axes
    assert len(image_panels) == 4
    assert panel.get_title() == f"edge profile: {estimate.hypothesis}" and estimate.hypothesis == "rim"
    measured, fitted = panel.get_lines()[:2]
    np.testing.assert_array_equal(measured.get_ydata(), estimate.measured)
    assert np.sqrt(np.mean((np.interp(estimate.offsets, fitted.get_xdata(), fitted.get_ydata())
                            - estimate.measured) ** 2)) < PROFILE_MISFIT
    # an extraction stopped before the edge profile says so in its place
    stages = {}
    failed = extract_contour(image, invert=True, stages=stages)
    assert not failed.success
    assert debug_plot.stages_figure(stages, failed).axes[-1].get_title() == "edge profile: not reached"


def test_the_command_line_draws_the_edge_profile_panel(contours, tmp_path, monkeypatch):
    image, _ = _image(contours["membrane"], "band6", "disk3", seed=8)
    path, plot = tmp_path / "capsule.png", tmp_path / "debug.png"
    assert cv2.imwrite(str(path), image)
    titles, write = [], debug_plot.write_figure
    monkeypatch.setattr(debug_plot, "write_figure", lambda figure, *arguments, **options: (
        titles.extend(axis.get_title() for axis in figure.axes), write(figure, *arguments, **options)))
    outcome = CliRunner().invoke(main, [str(path), "--stage", "contour", "--debug-plot", str(plot), "-q"])
    assert outcome.exit_code == 0, outcome.output
    assert plot.read_bytes().startswith(b"\x89PNG\r\n\x1a\n")
    assert len(titles) == 5 and titles[-1].startswith("edge profile: ") and "not reached" not in titles[-1]


def test_a_contact_fit_gone_astray_is_not_refitted_and_fails():
    # A membrane at sigma/Y = 1 under a Gaussian band: one contact fit's cubics wandered along their valley to
    # coefficients of ~10^4 px (start: a few px); refitted from there, each model image covered a huge polygon
    # and the extraction ran for minutes. Now the fit counts as failed and is not refitted: the extraction ends
    # (the outline, which crosses the line 8-10 times here, is refused at the contact points, as before)
    c = solve_shape(ShapeParameters("membrane", 1.0, surface_tension=0.05, young_modulus=1.0)).contour
    image, _ = microscope_image(c.r, c.z, outline_psi=c.psi, rest_radius_px=120.0, size=(900, 600),
                                edge="gaussian_band", camera=dict(bits=8, read_noise=2.0), seed=3)
    result = extract_contour(image)
    assert not result.success and result.message.startswith("contact points:")
    start = np.array([400.0, 3.0, -1.0, 0.5, 2.0, 1.0, -0.5])
    # its contact point near the start's, its upper cubic's coefficients gone to ~10^4 px
    assert edges._left_the_corner(np.array([400.5, 13226.5, -25662.6, 12227.9, 2.0, 1.0, -0.5]), start, 2.0,
                                  edges.CONTACT_REACH)
    assert not edges._left_the_corner(start + np.array([0.8, 6.0, -9.0, 4.0, 3.0, -2.0, 1.0]), start, 2.0,
                                      edges.CONTACT_REACH)


def test_a_small_thick_shell_is_extracted_without_numpys_warnings():
    # a thick shell (sigma/Y = 1, E_B/(Y R0^2) = 0.1) at R0 = 40 px, dark: its caps let the edge's mean profile be
    # read only 12.8 px deep, and the rim hypothesis's start took the median of the samples deeper than 15 px, an
    # empty slice ("RuntimeWarning: Mean of empty slice" on the user's terminal, then a refused start)
    contour = solve_shape(ShapeParameters("shell", 1.0, surface_tension=0.1, young_modulus=1.0,
                                          bending_modulus=0.1)).contour
    image, truth = _image(contour, "dark", "gauss1.5", seed=0, camera=dict(bits=16), grow=1, rest_radius=40.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = extract_contour(image)
    assert result.success, result.message
    assert result.appearance == "dark"
    assert result.profile.rest_radius == pytest.approx(truth["rest_radius"], rel=RELATIVE)
