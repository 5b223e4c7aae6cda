"""Extraction on the images users bring (issue 10, part 1), from the independent microscope model.

A shell (sigma/Y = 0.5, gamma/Y = 0.1, E_B/(Y R0^2) = 1e-3) rendered by
`independent.microscope` under each condition the issue names: edge profiles
(dark throughout, a rim 2-15 px wide, a dark band, a Gaussian darkening), with
a bright lensing spot, an inner ring or a bright halo; 8 and 16 bit, RGB and
JPEG at quality 70, also as files; Gaussian, defocus and Airy PSFs; a tilt
of +-5 degrees, R0 from 40 to 600 px, a 4000 x 3000 image and a capsule a few
px from each border; some of these together; and the issue's frame (a
lensing spot and a faint tilted line), which must come out right, flagged or
refused, never wrong and clean.

Tolerances. A dark capsule must meet the accuracy targets of issue 4 (outline
RMS distance to the truth <= 0.1 px, R0 within 0.2%); measured here: 0.006 px
on clean 8-bit images, 0.04 px after JPEG 70, R0 within 2e-5. For the other
profiles the sub-pixel position of the edge is another part of the issue
(the edge model), so they are tested for robustness: the extraction succeeds,
both contact points are fitted, the halves agree (no asymmetry warning), and
the outline lies within `ROBUST_PX` of the truth on average and within
`ROBUST_PX` + 1 px everywhere (a wrong topology, a lost contact point or a
speck followed would be several px). A rim today sits ~0.4 px outside the
truth (the model's exponential rim is not the edge model's sharp one).
A Gaussian band's truth is its centre (the membrane's mid-surface) while the
extractor marks where the darkening begins, about one band sd further out:
its tolerance is the band's sd plus `ROBUST_PX`.
"""

import math

import cv2
import numpy as np
import pytest

from capsule_elastometry.contour import extract_contour
from capsule_elastometry.contour.profile import UNRESOLVED_EDGE_RADIUS
from capsule_elastometry.shape import ShapeParameters, solve_shape
from independent.microscope import densify_meridian, microscope_image, outline_polygon, signed_distance

#: issue 4's targets for a dark capsule: outline RMS distance (px) and R0 (relative)
RMS_PX, RADIUS_RELATIVE = 0.1, 2e-3
#: robustness tolerance (px) of the other profiles, see the module's docstring
ROBUST_PX = 1.0
#: read noise of the 8-bit camera, grey levels (~1.5% of the capsule's contrast)
CAMERA = dict(bits=8, read_noise=2.0)


@pytest.fixture(scope="module")
def shell():
    return solve_shape(ShapeParameters("shell", 0.5, surface_tension=0.1, young_modulus=1.0,
                                       bending_modulus=1e-3)).contour


def render(shell, rest_radius=150.0, size=(600, 400), camera=CAMERA, **options):
    return microscope_image(shell.r, shell.z, outline_psi=shell.psi, rest_radius_px=rest_radius, size=size,
                            camera=camera, **options)


def distances(result, truth):
    """Signed distances (px, > 0 inside the truth) of the extracted outline's points from the true outline."""
    distance, _ = signed_distance(truth["outline"], np.column_stack([result.outline_x, result.outline_y]))
    return distance


def area_ratio(truth):
    """Surface area of the true outline's solid of revolution over that of the sphere of equal volume."""
    slope = truth["interface_slope"]
    cos_t, sin_t = 1.0 / math.hypot(1.0, slope), slope / math.hypot(1.0, slope)
    dx, dy = (truth["outline"] - truth["centre"]).T
    r, z = dx * cos_t + dy * sin_t, dx * sin_t - dy * cos_t  # from the axis and up from the interface
    right = r >= 0
    r, z = r[right], z[right]
    order = np.argsort(np.arctan2(z, r))  # the half outline is star-shaped about the axis' foot
    r, z = np.concatenate([[0.0], r[order], [0.0]]), np.concatenate([[-truth["height_lower"]], z[order],
                                                                      [truth["height_upper"]]])
    area = np.sum(math.pi * (r[1:] + r[:-1]) * np.hypot(np.diff(r), np.diff(z)))
    return area / (4.0 * math.pi * truth["rest_radius"] ** 2)


def check_accurate(result, truth):
    """Issue 4's targets for a dark capsule."""
    assert result.success, result.message
    distance = distances(result, truth)
    assert np.sqrt(np.mean(distance**2)) <= RMS_PX
    assert result.profile.rest_radius == pytest.approx(truth["rest_radius"], rel=RADIUS_RELATIVE)
    assert not result.warnings, result.warnings


def check_robust(result, truth, tolerance=ROBUST_PX, rim_radius=math.inf):
    """Success, both contact points, halves that agree, and the outline and geometry within ``tolerance`` px.

    A warning about the contact points fails, except that a rim whose true radius ``rim_radius`` (px) is under
    `UNRESOLVED_EDGE_RADIUS` may be said to be unresolved.
    """
    assert result.success, result.message
    resolvable = rim_radius >= UNRESOLVED_EDGE_RADIUS
    assert not [w for w in result.warnings if w.startswith("contact points") and (resolvable or "rim radius" not in w)
                or "halves differ" in w], result.warnings
    distance = distances(result, truth)
    assert abs(np.mean(distance)) <= tolerance
    assert np.max(np.abs(distance)) <= tolerance + 1.0
    profile = result.profile
    # R0 moves by the outline's mean distance times the capsule's area over that of the sphere of equal
    # volume (1.21 for this shell); the contact radius and heights by at most the largest distance
    assert abs(profile.rest_radius - truth["rest_radius"]) <= area_ratio(truth) * tolerance
    for name in ("contact_radius", "height_upper", "height_lower"):
        assert abs(getattr(profile, name) - truth[name]) <= tolerance + 1.0, name
    # the contact points: the contact radius's reach plus 0.5 px for the axis (the halves agree to < 0.3 px)
    axis_x = result.axis_x
    for (x_true, _), side in zip(truth["contact_points"], (-1, 1)):
        x_found = axis_x + side * profile.contact_radius * math.cos(result.interface_tilt)
        assert abs(x_found - x_true) <= tolerance + 1.5


# ---- edge profiles ---------------------------------------------------------------------------------

DARK_CASES = {
    "dark": dict(kind="dark"),
    "dark, bright lensing spot": dict(kind="dark", spot=1.5, spot_radius=20.0),
    "dark, bright halo": dict(kind="dark", halo=0.3, halo_width=3.0),
}


@pytest.mark.parametrize("case", DARK_CASES)
def test_a_dark_capsule_meets_the_accuracy_targets(shell, case):
    image, truth = render(shell, edge=DARK_CASES[case], seed=1)
    result = extract_contour(image)
    if "halo" in case:
        # a halo brightens the outside of the edge, which the dark edge model does not draw: robust, not exact
        check_robust(result, truth)
    else:
        check_accurate(result, truth)


ROBUST_CASES = {
    "rim 2 px": dict(kind="rim", width=2.0),
    "rim 6 px": dict(kind="rim", width=6.0),
    "rim 15 px": dict(kind="rim", width=15.0),
    "band 2 px": dict(kind="band", width=2.0),
    "band 8 px": dict(kind="band", width=8.0),
    "band 15 px": dict(kind="band", width=15.0),
    "rim, bright lensing spot": dict(kind="rim", width=5.0, spot=0.8, spot_radius=25.0),
    "band, bright lensing spot": dict(kind="band", width=4.0, spot=1.0, spot_radius=30.0),
    "rim, inner ring": dict(kind="rim", width=5.0, ring_depth=0.5, ring_position=25.0, ring_width=2.0),
    "band, inner ring": dict(kind="band", width=3.0, ring_depth=0.4, ring_position=15.0, ring_width=3.0),
    "rim, bright halo": dict(kind="rim", width=5.0, halo=0.3, halo_width=6.0),
}


@pytest.mark.parametrize("case", ROBUST_CASES)
def test_a_bright_capsule_with_a_dark_rim_is_extracted(shell, case):
    seed = list(ROBUST_CASES).index(case)
    image, truth = render(shell, edge=ROBUST_CASES[case], seed=seed)
    check_robust(extract_contour(image), truth)


#: a rim with a narrow bright halo (0.3, 3 px): the halo's bright responses along the capsule's flat top and
#: bottom, at several slopes, take the line search's first 8 candidates; the interface is the 9th
NARROW_HALO = dict(kind="rim", width=5.0, halo=0.3, halo_width=3.0)


def test_a_rim_with_a_narrow_bright_halo(shell):
    image, truth = render(shell, edge=NARROW_HALO, seed=10)
    check_robust(extract_contour(image), truth)


def test_the_interface_hint_rescues_a_rim_with_a_narrow_bright_halo(shell):
    image, truth = render(shell, edge=NARROW_HALO, seed=10)
    check_robust(extract_contour(image, interface_y=truth["interface_y"] + 2.0), truth)


@pytest.mark.parametrize("width, interior", [(2.0, 1.0), (3.0, 0.85)])
def test_a_gaussian_darkening_is_extracted(shell, width, interior):
    image, truth = render(shell, edge=dict(kind="gaussian_band", width=width, depth=0.6, interior=interior), seed=2)
    check_robust(extract_contour(image), truth, tolerance=width + ROBUST_PX)


@pytest.mark.parametrize("psf", [("gaussian", 1.5), ("disk", 2.5), ("airy", 2.0)], ids=lambda psf: psf[0])
@pytest.mark.parametrize("edge", ["dark", "band 2 px"])
def test_point_spread_functions(shell, psf, edge):
    # defocus (disk) and diffraction (Airy, its first dark ring at 2 px) besides the Gaussian
    image, truth = render(shell, psf=psf, edge="dark" if edge == "dark" else ROBUST_CASES[edge], seed=3)
    (check_accurate if edge == "dark" else check_robust)(extract_contour(image), truth)


# ---- camera ----------------------------------------------------------------------------------------

CAMERAS = {
    "8 bit": CAMERA,
    "16 bit": dict(bits=16, read_noise=2.0 * 257),
    "RGB": dict(CAMERA, rgb=True),
    "JPEG 70": dict(CAMERA, jpeg_quality=70),
}


@pytest.mark.parametrize("camera", CAMERAS)
def test_camera_formats_of_a_dark_capsule(shell, camera):
    image, truth = render(shell, camera=CAMERAS[camera], seed=5)
    check_accurate(extract_contour(image), truth)


FILES = {
    "8-bit PNG": (CAMERA, ".png", []),
    "16-bit PNG": (CAMERAS["16 bit"], ".png", []),
    "16-bit RGB TIFF": (dict(CAMERAS["16 bit"], rgb=True), ".tif", []),
    "RGB JPEG at quality 70": (dict(CAMERA, rgb=True), ".jpg", [cv2.IMWRITE_JPEG_QUALITY, 70]),
}


@pytest.mark.parametrize("kind", FILES)
def test_image_files(shell, kind, tmp_path):
    camera, suffix, flags = FILES[kind]
    image, truth = render(shell, camera=camera, seed=12)
    path = tmp_path / f"capsule{suffix}"
    assert cv2.imwrite(str(path), image[..., ::-1] if image.ndim == 3 else image, flags)  # cv2 writes BGR
    check_accurate(extract_contour(path), truth)


@pytest.mark.parametrize("camera", ["16 bit", "JPEG 70"])
def test_camera_formats_of_a_rim(shell, camera):
    image, truth = render(shell, camera=CAMERAS[camera], edge=dict(kind="rim", width=4.0), seed=6)
    check_robust(extract_contour(image), truth)


# ---- geometry --------------------------------------------------------------------------------------

@pytest.mark.parametrize("tilt, edge", [(5.0, "dark"), (-5.0, "dark"), (5.0, "rim"), (-3.0, "band")])
def test_a_tilted_interface(shell, tilt, edge):
    image, truth = render(shell, interface_tilt_deg=tilt, edge=edge, seed=7)
    result = extract_contour(image)
    (check_accurate if edge == "dark" else check_robust)(result, truth)
    # 1e-3 in slope: 0.4 px over the capsule's base (as in tests/test_interface_line.py)
    assert abs(result.interface.slope - truth["interface_slope"]) < 1e-3


@pytest.mark.parametrize("edge", ["dark", "rim"])
def test_the_smallest_capsule(shell, edge):
    # R0 = 40 px spans 115 px of a 200 px wide image: the line's profile must come from the columns beside it
    image, truth = render(shell, rest_radius=40.0, size=(200, 140), edge=dict(kind=edge, width=3.0) if edge == "rim"
                          else edge, seed=8)
    result = extract_contour(image)
    (check_accurate if edge == "dark" else check_robust)(result, truth)


def test_the_largest_capsule(shell):
    image, truth = render(shell, rest_radius=600.0, size=(2000, 1200), edge=dict(kind="rim", width=12.0), seed=9)
    check_robust(extract_contour(image), truth)


@pytest.mark.slow
def test_a_4000_by_3000_image(shell):
    image, truth = render(shell, rest_radius=600.0, size=(4000, 3000), camera=dict(bits=16, read_noise=300.0),
                          interface_tilt_deg=2.0, seed=10)
    check_accurate(extract_contour(image), truth)


def near_the_border(shell, border, margin):
    """Image and truth of the capsule (R0 = 150 px, 600 x 400) ``margin`` px from one border, centred otherwise."""
    rest_radius, (width, height) = 150.0, (600, 400)
    polygon = outline_polygon(*densify_meridian(shell.r, shell.z, shell.psi, 1e-3), rest_radius, (0.0, 0.0))
    (left, top), (right, bottom) = polygon.min(axis=0), polygon.max(axis=0)
    x = {"left": margin - left, "right": width - 1 - margin - right}.get(border, (width - 1) / 2)
    y = {"top": margin - top, "bottom": height - 1 - margin - bottom}.get(border, (height - 1) / 2)
    return render(shell, rest_radius=rest_radius, size=(width, height), centre=(x, y), seed=11)


# 4 px from the right border the line shows only in the columns after the last whole block of the line
# search (600 = 37 x 16 + 8), and on the left over less than half the width; 8 px from it, in the last block
@pytest.mark.parametrize("border, margin", [("left", 4.0), ("top", 4.0), ("bottom", 4.0), ("right", 4.0),
                                            ("right", 8.0)])
def test_a_capsule_near_the_border(shell, border, margin):
    image, truth = near_the_border(shell, border, margin)
    check_accurate(extract_contour(image), truth)


# ---- never a wrong outline reported as a success --------------------------------------------------

@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("tilt", [4.0, -4.5])
def test_a_lensing_spot_with_a_faint_tilted_line_is_right_flagged_or_refused(shell, tilt, seed):
    # the frame: a bright lensing spot and a faint (5%) tilted line, under noise of 3 grey levels.
    # The issue saw halves 49 px apart and Y_2D 37% low, reported with exit 0. Now: the line search may miss
    # the line (the failure names its stage); a line found a little off in slope (seed 1 at +4 degrees:
    # 4e-3, the halves 1.7 px apart) is flagged; a line found right gives a clean result
    image, truth = render(shell, edge=dict(kind="rim", width=5.0, spot=1.5, spot_radius=30.0), seed=seed,
                          interface_tilt_deg=tilt, interface_line=dict(kind="dark", contrast=0.05, width=1.0),
                          camera=dict(bits=8, read_noise=3.0))
    result = extract_contour(image)
    if not result.success:
        assert result.message.split(":")[0] in ("interface line", "capsule region", "outline", "contact points")
        return
    distance = distances(result, truth)
    assert abs(np.mean(distance)) <= ROBUST_PX and np.max(np.abs(distance)) <= ROBUST_PX + 1.0
    flagged = any(warning.startswith("outline: left and right halves differ") for warning in result.warnings)
    # 2e-3 in slope: the faint line's tolerance in tests/test_interface_line.py
    assert flagged or abs(result.interface.slope - truth["interface_slope"]) < 2e-3


# ---- conditions together ---------------------------------------------------------------------------

#: in the last case the fine blocks that hold the contact points see the line 2.5 px high, 2 of its 8 detections
COMBINED = {
    "R0 40, tilt -5, JPEG 70": (dict(rest_radius=40.0, size=(200, 140), interface_tilt_deg=-5.0,
                                     camera=dict(CAMERA, jpeg_quality=70)), "dark"),
    "R0 40, tilt +5, rim 3 px, JPEG 70": (dict(rest_radius=40.0, size=(200, 140), interface_tilt_deg=5.0,
                                               edge=dict(kind="rim", width=3.0), camera=dict(CAMERA, jpeg_quality=70)),
                                          "rim"),
    "R0 300, tilt +5, rim 15 px, spot": (dict(rest_radius=300.0, size=(1000, 600), interface_tilt_deg=5.0,
                                              edge=dict(kind="rim", width=15.0, spot=1.0, spot_radius=60.0)), "rim"),
    "R0 80, band 3 px, ring, RGB": (dict(rest_radius=80.0, size=(320, 220), camera=dict(CAMERA, rgb=True),
                                         edge=dict(kind="band", width=3.0, ring_depth=0.3, ring_position=10.0)),
                                    "band"),
    "R0 80, band 3 px, ring, halo, RGB": (dict(rest_radius=80.0, size=(320, 220), camera=dict(CAMERA, rgb=True),
                                               edge=dict(kind="band", width=3.0, ring_depth=0.3, ring_position=10.0,
                                                         halo=0.2, halo_width=5.0)), "band"),
}


@pytest.mark.parametrize("case", COMBINED)
def test_conditions_together(shell, case):
    options, edge = COMBINED[case]
    image, truth = render(shell, seed=4, **options)
    result = extract_contour(image)
    if edge == "dark":
        check_accurate(result, truth)
    else:
        # the shell's rim radius, 1 / kappa_s at the contact point, is 1.8 px at R0 = 40: a 3 px rim's corner is
        # rightly called unresolved there (measured 0.56 px; a dark capsule's, rounded by the blur, 2.4 px). The
        # halves of this 3 px rim under JPEG 70 were 1.3 px apart while its contact fits drew the rim as a band
        # (strict xfail until then), 0.24 px since they draw the estimated profile
        check_robust(result, truth, rim_radius=truth["rest_radius"] / np.max(np.abs(shell.kappa_s)))
