"""Contour extraction on rendered images: accuracy targets of issue 4, robustness, bad input.

Targets (R0 = 150 px, blur 1.5 px, noise 2% of the contrast, dark and rim
appearance): outline RMS distance to the true outline <= 0.1 px; mean signed
bias <= 0.02 px overall and within 30 px of the interface line; R0, heights
and contact radius within 0.2%. A target the extractor does not meet yet is
reported as xfail with the measured number, never loosened.
"""

import math

import numpy as np
import pytest

from capsule_elastometry.contour import ImageError, extract_contour, read_contour_file
from capsule_elastometry.shape.parameters import ShapeParameters
from capsule_elastometry.imaging.polygons import signed_distance
from capsule_elastometry.imaging.rendering import Appearance, ImageGeometry, render_profile, render_shape
from capsule_elastometry.shape.solver import solve_shape

RMS_TARGET = 0.1
BIAS_TARGET = 0.02
GEOMETRY_TARGET = 2e-3
NEAR_LINE = 30.0
#: a membrane's corner gets a circle fit, whose radius (~1.5-2 px, the blur) must say "not resolved"
UNRESOLVED_RADIUS = 2.0

#: (model, appearance, image label) -> targets known not to be met yet (xfail with the measured value)
KNOWN_SHORTFALLS = {}

IMAGES = {
    "standard": (ImageGeometry(width=560, height=320), {}),
    "tilted, larger, smaller R0": (ImageGeometry(rest_radius=120.0, width=800, height=600, tilt=0.04,
                                                 axis_x=390.3, interface_y=310.8), {}),
    "uneven lighting, 16 bit, specks": (ImageGeometry(width=600, height=360),
                                        dict(illumination=0.3, vignetting=0.15, specks=8, bit_depth=16,
                                             background_lower=0.7)),
    "tilted, uneven lighting, wide line": (ImageGeometry(width=620, height=380, tilt=-0.03),
                                           dict(illumination=0.2, vignetting=0.1, specks=5, line_width=3.0,
                                                line_darkness=0.35)),
}
CASES = [("shell", "dark", "standard"), ("shell", "rim", "standard"), ("membrane", "dark", "standard"),
         ("membrane", "rim", "standard"), ("shell", "dark", "tilted, larger, smaller R0"),
         ("shell", "rim", "uneven lighting, 16 bit, specks"), ("membrane", "dark", "tilted, uneven lighting, wide line")]


@pytest.fixture(scope="module")
def solutions():
    base = dict(sigma=0.5, surface_tension=0.1, young_modulus=1.0, poisson=0.5, radius=1.0)
    return {"shell": solve_shape(ShapeParameters(model="shell", bending_modulus=1e-3, **base)),
            "membrane": solve_shape(ShapeParameters(model="membrane", **base))}


@pytest.fixture(scope="module")
def extracted(solutions):
    """Each case rendered once and extracted once: (rendered, result)."""
    out = {}
    for seed, case in enumerate(CASES):
        model, kind, label = case
        geometry, options = IMAGES[label]
        rendered = render_shape(solutions[model], geometry, Appearance(kind=kind, seed=seed + 1, **options))
        out[case] = (rendered, extract_contour(rendered.image))
    return out


def errors(rendered, result):
    distance = signed_distance(result.outline_x, result.outline_y, rendered.outline_x, rendered.outline_y)
    near = np.abs(result.interface.offset(result.outline_x, result.outline_y)) < NEAR_LINE
    p = result.profile
    return {
        "rms": float(np.sqrt(np.mean(distance**2))),
        "bias": float(np.mean(distance)),
        "near_line_bias": float(np.mean(distance[near])),
        "rest_radius": p.rest_radius / rendered.rest_radius - 1,
        "height_upper": p.height_upper / rendered.height_upper - 1,
        "height_lower": p.height_lower / rendered.height_lower - 1,
        "contact_radius": p.contact_radius / rendered.contact_radius - 1,
    }


def check(case, name, value, limit):
    if abs(value) <= limit:
        return
    if name in KNOWN_SHORTFALLS.get(case, ()):
        pytest.xfail(f"{case}: {name} measured {value:+.4g}, target |{name}| <= {limit:g}")
    raise AssertionError(f"{case}: {name} = {value:+.4g} exceeds {limit:g}")


@pytest.mark.parametrize("case", CASES, ids=[" / ".join(case) for case in CASES])
def test_outline_accuracy(extracted, case):
    rendered, result = extracted[case]
    assert result.success, result.message
    measured = errors(rendered, result)
    check(case, "rms", measured["rms"], RMS_TARGET)
    check(case, "bias", measured["bias"], BIAS_TARGET)
    check(case, "near_line_bias", measured["near_line_bias"], BIAS_TARGET)


@pytest.mark.parametrize("case", CASES, ids=[" / ".join(case) for case in CASES])
def test_geometry_accuracy(extracted, case):
    rendered, result = extracted[case]
    assert result.success, result.message
    measured = errors(rendered, result)
    for name in ("rest_radius", "height_upper", "height_lower", "contact_radius"):
        check(case, name, measured[name], GEOMETRY_TARGET)


@pytest.mark.parametrize("case", CASES, ids=[" / ".join(case) for case in CASES])
def test_interface_axis_and_symmetry(extracted, case):
    rendered, result = extracted[case]
    assert abs(result.interface_tilt - rendered.tilt) < 2e-4
    assert abs(result.axis_x - rendered.axis_x) < 0.05
    assert abs(result.interface_y - rendered.interface_y) < 0.05
    assert result.profile.asymmetry < 0.3
    assert not any("tilted or not axisymmetric" in warning for warning in result.warnings)
    assert result.appearance == case[1]


#: the boundary-layer fit reads kappa_s 2.4% low on the exact outline (the layer is not exactly
#: exponential) and the 1.5 px blur, against a layer ~7 px long, takes up to ~5% more
EDGE_CURVATURE_TOLERANCE = 0.10


@pytest.mark.parametrize("case", [case for case in CASES if case[0] == "shell"],
                         ids=[" / ".join(case) for case in CASES if case[0] == "shell"])
def test_edge_curvature_of_the_shell_rim(extracted, solutions, case):
    rendered, result = extracted[case]
    true_curvature = solutions["shell"].edge_curvature / rendered.rest_radius
    assert result.profile.edge_resolved
    assert result.profile.edge_curvature == pytest.approx(true_curvature, rel=EDGE_CURVATURE_TOLERANCE)


def test_edge_curvature_on_the_exact_shell_outline(solutions):
    from capsule_elastometry.contour.profile import half_profile_geometry
    from capsule_elastometry.imaging.rendering import densify_profile

    contour = solutions["shell"].contour
    r, z = densify_profile(contour.s0, contour.r, contour.z, 0.5 / 150.0)
    profile = half_profile_geometry(150.0 * r, 150.0 * z)
    assert profile.edge_curvature == pytest.approx(solutions["shell"].edge_curvature / 150.0, rel=0.03)


def test_the_folded_halves_keep_every_point_of_a_flat_lower_apex():
    # a circle of radius 50 px across the line (its lower apex 40 px below it), counter-clockwise with z up, whose
    # lowest right-hand point is 6 px off the axis (noise does that on a flat apex): the right half used to start
    # there, the points before it were dropped and the apex extrapolated from r >= 6 px
    from capsule_elastometry.contour.profile import fold_outline

    angle = -0.5 * np.pi + np.linspace(0.0, 2.0 * np.pi, 628, endpoint=False)
    u, z = 50.0 * np.cos(angle), 10.0 + 50.0 * np.sin(angle)
    off_axis = np.argmin(np.abs(u - 6.0))
    z[off_axis] -= 0.5
    profile = fold_outline(u, z)
    assert profile.r.size == u.size
    # the displaced point lies within the apex fit's reach (0.3 x 50 px) and pulls it by its share of 0.5 px, ~0.01 px
    assert profile.height_lower == pytest.approx(40.0, abs=0.02)


def test_kinked_rim_is_not_resolved(extracted):
    _, kinked = extracted[("membrane", "rim", "standard")]
    assert kinked.profile.edge_radius < UNRESOLVED_RADIUS



@pytest.mark.parametrize("rim_width", [6.0, 10.0])
def test_a_wide_rim_in_a_membranes_kink_is_followed_to_its_corner(solutions, rim_width):
    # the rim's inner edge in the kink is the inner parallel curve (imaging.polygons.offset_polygon): with the loop
    # of the kink's offset left in, a 10 px rim had a bright wedge in its dark corner, which the outline followed
    # ~12 px in (contact radius 7.7% in, and both contact fits' pixels 0.06 off, normalised, without noise)
    rendered = render_shape(solutions["membrane"], IMAGES["standard"][0],
                            Appearance(kind="rim", rim_width=rim_width, seed=3))
    result = extract_contour(rendered.image)
    assert result.success, result.message
    for name in ("rest_radius", "contact_radius"):
        check(("membrane", "rim", f"{rim_width:g} px"), name, errors(rendered, result)[name], GEOMETRY_TARGET)


def test_specks_are_ignored_and_16_bit_is_read(extracted):
    rendered, result = extracted[("shell", "rim", "uneven lighting, 16 bit, specks")]
    assert rendered.image.dtype == np.uint16 and result.success
    assert result.extra["ignored_objects"] >= 1


def test_colour_input_and_region_of_interest_give_the_same_outline(extracted):
    import cv2
    rendered, result = extracted[("shell", "dark", "standard")]
    colour = extract_contour(cv2.cvtColor(rendered.image, cv2.COLOR_GRAY2BGR))
    assert np.allclose(colour.outline_x, result.outline_x) and np.allclose(colour.outline_y, result.outline_y)
    cropped = extract_contour(rendered.image, roi=(20, 10, 520, 300))
    assert cropped.success
    assert cropped.profile.rest_radius == pytest.approx(result.profile.rest_radius, abs=0.02)
    assert cropped.axis_x == pytest.approx(result.axis_x, abs=0.02)
    assert cropped.interface_y == pytest.approx(result.interface_y, abs=0.02)


def test_asymmetric_capsule_is_flagged():
    s = np.linspace(0, np.pi, 400)
    r, z = np.sin(s), -0.6 * np.cos(s)
    # a lens whose upper half leans to the right
    rendered = render_profile(s, r, z, ImageGeometry(width=480, height=300), Appearance(seed=3))
    image = rendered.image.copy()
    rows = slice(0, int(rendered.interface_y) - 3)
    shifted = np.roll(image[rows], 3, axis=1)
    image[rows] = shifted
    result = extract_contour(image)
    assert result.success
    assert any("tilted or not axisymmetric" in warning for warning in result.warnings)


# ---- bad input -------------------------------------------------------------------------------

def test_missing_unreadable_not_image_empty_and_constant_files_raise(tmp_path):
    import cv2
    with pytest.raises(ImageError, match="no such file"):
        extract_contour(tmp_path / "missing.png")
    text = tmp_path / "notes.png"
    text.write_text("not an image")
    with pytest.raises(ImageError, match="not an image"):
        extract_contour(text)
    empty = tmp_path / "empty.png"
    empty.write_bytes(b"")
    with pytest.raises(ImageError, match="empty"):
        extract_contour(empty)
    flat = tmp_path / "flat.png"
    cv2.imwrite(str(flat), np.full((50, 60), 128, np.uint8))
    with pytest.raises(ImageError, match="constant"):
        extract_contour(flat)
    with pytest.raises(ValueError, match="roi"):
        extract_contour(np.random.default_rng(0).random((40, 40)), roi=(30, 30, 20, 20))


def sphere_image(**options):
    s = np.linspace(0, np.pi, 400)
    return render_profile(s, np.sin(s), -0.7 * np.cos(s), options.pop("geometry", ImageGeometry(
        rest_radius=60.0, width=300, height=200)), Appearance(**options))


def test_no_interface_line():
    # no line and the same grey level in both liquids: nothing marks the interface
    result = extract_contour(sphere_image(line_width=0.0, background_lower=0.80).image)
    assert not result.success and "no interface line" in result.message


def test_the_step_between_two_liquids_is_an_interface_without_a_line():
    # no line drawn, but the liquids differ (0.80 above, 0.74 below): the step is the interface
    image = sphere_image(line_width=0.0)
    result = extract_contour(image.image)
    assert result.success, result.message
    assert result.interface.kind == "step"
    assert abs(result.interface.y_at(image.axis_x) - image.interface_y) < 0.5


def test_no_capsule_crossing_the_line():
    image = sphere_image(line_width=0.0, background_lower=0.80).image.astype(float)
    image[185:187] *= 0.5  # a line far below the capsule
    result = extract_contour(image)
    assert not result.success and "no capsule crossing" in result.message
    line_only = np.full((200, 300), 200.0)
    line_only[100:102] = 100.0
    line_only += np.random.default_rng(1).normal(0, 2, line_only.shape)
    result = extract_contour(line_only)
    assert not result.success and "no capsule" in result.message


def test_capsule_cut_by_the_border():
    image = sphere_image(geometry=ImageGeometry(rest_radius=60.0, width=300, height=200, axis_x=30.0)).image
    result = extract_contour(image)
    assert not result.success and "border" in result.message


def test_several_candidate_capsules():
    image = sphere_image().image
    result = extract_contour(np.hstack([image, image]))
    assert not result.success and "several candidate" in result.message


# ---- contour files ---------------------------------------------------------------------------

def test_contour_file_xy_with_interface_comments(tmp_path, extracted):
    rendered, _ = extracted[("shell", "dark", "standard")]
    path = tmp_path / "outline.csv"
    rows = "\n".join(f"{x:.6f},{y:.6f}" for x, y in zip(rendered.outline_x, rendered.outline_y))
    path.write_text(f"# interface_y_at_x0 = {rendered.interface_y}\n# interface_tilt = 0\nx,y\n{rows}\n")
    result = read_contour_file(path)
    assert result.success and result.source == "contour file" and result.warnings == ()
    assert result.profile.rest_radius == pytest.approx(rendered.rest_radius, rel=1e-5)
    assert result.profile.height_upper == pytest.approx(rendered.height_upper, rel=1e-5)
    assert result.profile.contact_radius == pytest.approx(rendered.contact_radius, rel=1e-5)
    assert result.axis_x == pytest.approx(rendered.axis_x, abs=1e-4)


def test_contour_file_rz_half_profile(tmp_path, solutions):
    contour = solutions["shell"].contour
    path = tmp_path / "profile.csv"
    path.write_text("r,z\n" + "\n".join(f"{r:.9f},{z:.9f}" for r, z in zip(contour.r, contour.z)) + "\n")
    result = read_contour_file(path)
    assert result.success
    assert result.profile.rest_radius == pytest.approx(1.0, rel=1e-4)
    assert result.profile.height_upper == pytest.approx(solutions["shell"].height, rel=1e-4)
    assert result.profile.contact_radius == pytest.approx(solutions["shell"].contact_radius, rel=1e-4)


def test_contour_file_rejects_bad_content(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("a,b\n1,2\n")
    with pytest.raises(ImageError, match="header"):
        read_contour_file(path)
    path.write_text("x,y\n" + "1,2\n" * 7 + "1,oops\n")
    with pytest.raises(ImageError, match="two numbers"):
        read_contour_file(path)


def measured_table():
    """Per-case figures (run this file as a script: ``python tests/test_extraction.py``)."""
    base = dict(sigma=0.5, surface_tension=0.1, young_modulus=1.0, poisson=0.5, radius=1.0)
    shapes = {"shell": solve_shape(ShapeParameters(model="shell", bending_modulus=1e-3, **base)),
              "membrane": solve_shape(ShapeParameters(model="membrane", **base))}
    header = ("case", "rms", "bias", "near", "R0 %", "h_up %", "h_low %", "r_c %", "kappa", "true")
    print("{:52s} {:>6s} {:>7s} {:>7s} {:>7s} {:>7s} {:>7s} {:>7s} {:>7s} {:>7s}".format(*header))
    for seed, case in enumerate(CASES):
        model, kind, label = case
        geometry, options = IMAGES[label]
        rendered = render_shape(shapes[model], geometry, Appearance(kind=kind, seed=seed + 1, **options))
        result = extract_contour(rendered.image)
        e = errors(rendered, result)
        truth = shapes[model].edge_curvature
        truth = truth / rendered.rest_radius if truth is not None else math.nan
        print(f"{' / '.join(case):52s} {e['rms']:6.3f} {e['bias']:+7.3f} {e['near_line_bias']:+7.3f} "
              f"{100 * e['rest_radius']:+7.3f} {100 * e['height_upper']:+7.3f} {100 * e['height_lower']:+7.3f} "
              f"{100 * e['contact_radius']:+7.3f} {result.profile.edge_curvature:7.4f} {truth:7.4f}")


if __name__ == "__main__":
    measured_table()


def test_trimmed_mean_is_scipys_trim_mean():
    # the extractor's robust profile average replaces scipy.stats.trim_mean (0.5 s of imports);
    # it must give the same doubles, or every extracted outline would move
    from scipy.stats import trim_mean

    from capsule_elastometry.contour.edges import _trimmed_mean

    rng = np.random.default_rng(7)
    for shape in ((37, 11), (200, 31), (5, 3), (10, 1)):
        values = rng.normal(size=shape) * rng.uniform(0.1, 10.0)
        assert np.array_equal(_trimmed_mean(values, 0.1), trim_mean(values, 0.1, axis=0))


@pytest.mark.parametrize("kind", ["shell", "membrane"])
def test_apex_heights_average_the_noise_of_the_cap_points(kind):
    # outlines at R0 = 60 px with points 1 px apart (a shell at sigma/Y = 0.5, a membrane at 0.05, the accuracy
    # benchmark's pair): exact, the apex fit's own error is below 1e-5 of the heights (the quartic in r^2 against
    # the solver's cap); with 0.03 px of noise on every point (the microscope model's outline scatter) the RMS over
    # 40 trials is 0.008 px for the shell and 0.009 px for the membrane. The former fit (a quadratic within 0.05 of
    # the largest radius, 6 points a half) gave 0.020 and 0.016 px; the bound 0.012 px lies at least 2.8 standard
    # errors of the RMS estimate (11 % with 40 trials) above the new fit's and below the former's
    from capsule_elastometry.contour.profile import fold_outline
    from capsule_elastometry.imaging.rendering import densify_profile
    from capsule_elastometry.shape.parameters import ShapeParameters
    from capsule_elastometry.shape.solver import solve_shape

    parameters = {"shell": ShapeParameters("shell", sigma=0.5, surface_tension=0.1, young_modulus=1.0,
                                           bending_modulus=1e-3),
                  "membrane": ShapeParameters("membrane", sigma=0.05, surface_tension=0.1, young_modulus=1.0)}
    solution = solve_shape(parameters[kind])
    contour, rest_radius = solution.contour, 60.0
    r, z = densify_profile(contour.s0, contour.r, contour.z, 1.0 / rest_radius)
    u = rest_radius * np.concatenate([r, -r[::-1][1:-1]])
    z = rest_radius * np.concatenate([z, z[::-1][1:-1]])
    exact = fold_outline(u, z)
    assert exact.height_upper == pytest.approx(solution.height * rest_radius, rel=1e-5)
    assert exact.height_lower == pytest.approx(solution.height_lower * rest_radius, rel=1e-5)
    rng = np.random.default_rng(1)
    errors = [fold_outline(u, z + rng.normal(0.0, 0.03, z.size)).height_upper - solution.height * rest_radius
              for _ in range(40)]
    assert np.sqrt(np.mean(np.square(errors))) < 0.012


def test_extraction_runs_without_numpy_huge_page_advice_and_restores_it(monkeypatch, solutions):
    # the kernel's synchronous compaction for madvised huge pages stalled 12 MP extractions (docs in
    # contour/_huge_pages.py); the switch is numpy's process-wide one, so it must be back as it was afterwards
    multiarray = pytest.importorskip("numpy._core.multiarray")
    if not hasattr(multiarray, "_get_madvise_hugepage"):
        pytest.skip("this numpy has no huge-page switch")
    from capsule_elastometry.contour import extract
    from capsule_elastometry.imaging.rendering import ImageGeometry, render_shape

    seen, inner = [], extract._extract

    def spying(*arguments):
        seen.append(multiarray._get_madvise_hugepage())
        return inner(*arguments)

    monkeypatch.setattr(extract, "_extract", spying)
    image = render_shape(solutions["shell"], ImageGeometry(rest_radius=60.0, width=300, height=220)).image
    for advice in (True, False):
        previous = multiarray._set_madvise_hugepage(advice)
        try:
            assert extract.extract_contour(image).success
            assert multiarray._get_madvise_hugepage() is advice
        finally:
            multiarray._set_madvise_hugepage(previous)
    assert seen == [False, False]
