"""The independent microscope image model (tests/independent/microscope.py) against closed forms.

Every comparison states where its tolerance comes from. The model's own discretisation
error is the residual of its sub-pixel quadrature (cells h = 1/4 px, each carrying its
mean and first moment): measured ~2e-4 of the contrast for a Gaussian PSF of sd 0.6 px
across an axis-aligned edge in the middle of a cell, zero when the edge lies on a cell
boundary, and falling as h^3 / sd^2.
"""

import math

import numpy as np
import pytest
from scipy import integrate, special

from independent.microscope import (airy_first_zero_px, microscope_image, polygon_area, psf_kernel, render)

FLAT = dict(liquids=(1.0, 1.0), interface_line=dict(kind="none"), camera=dict(bits=None))


def vertical_edge(x_edge):
    """A rectangle far larger than the images whose left side is the line x = x_edge (inside to the right)."""
    return np.array([[x_edge, -500.0], [1000.0, -500.0], [1000.0, 1000.0], [x_edge, 1000.0]])


def pixel_average(f, x, nodes=40):
    """Mean of f over each pixel [x - 1/2, x + 1/2] by Gauss-Legendre quadrature (f smooth)."""
    t, w = np.polynomial.legendre.leggauss(nodes)
    return (f(x[:, None] + 0.5 * t) * w).sum(axis=1) / 2


def erf_edge(x_edge, sigma):
    """Transmission across a straight edge (1 left, 0 right) blurred by a Gaussian of sd sigma."""
    return lambda x: 0.5 * (1 + special.erf((x_edge - x) / (math.sqrt(2) * sigma)))


@pytest.mark.parametrize("sigma, x_edge, tolerance", [(0.6, 100.3, 5e-4), (1.2, 100.3, 1e-4), (3.0, 100.3, 1e-5),
                                                      (1.2, 100.0, 1e-6)])
def test_straight_edge_with_a_gaussian_psf_is_the_pixel_averaged_erf(sigma, x_edge, tolerance):
    # tolerance: the sub-pixel quadrature residual, O(h^3 / sigma^2) (2e-4 measured at sd 0.6 for an edge in the
    # middle of a cell, 10x less at 1.2, nil for an edge on a cell boundary at x = 100.0); the expected value is
    # a 40-point Gauss-Legendre pixel integral of the erf (error < 1e-9)
    image, _ = render(vertical_edge(x_edge), size=(200, 120), psf=("gaussian", sigma),
                      edge=dict(kind="dark", level=0.0), **FLAT)
    x = np.arange(200.0)
    assert np.abs(image - image[60]).max() < 1e-12  # every row alike
    assert np.abs(image[60] - pixel_average(erf_edge(x_edge, sigma), x)).max() < tolerance


def test_oblique_edge_with_a_gaussian_psf_is_the_erf_of_the_distance():
    # an edge at 17 degrees: the exact distance and the moment correction across a tilted edge; tolerance 2e-4
    # (measured 7e-5 at sd 1.2: the cells' coverage is a box in the distance, the true one a trapezoid of the same
    # mean and variance); expected value by 12 x 12 Gauss-Legendre points per pixel (the erf is smooth at sd 1.2)
    sigma, angle = 1.2, math.radians(17)
    normal, point = np.array([math.cos(angle), math.sin(angle)]), np.array([100.3, 60.0])
    along = np.array([-normal[1], normal[0]])
    polygon = np.array([point - 800 * along, point - 800 * along + 800 * normal, point + 800 * along + 800 * normal,
                        point + 800 * along])
    image, _ = render(polygon, size=(200, 120), psf=("gaussian", sigma), edge=dict(kind="dark", level=0.0), **FLAT)
    t, w = np.polynomial.legendre.leggauss(12)
    ys, xs = np.mgrid[40:80, 80:120].astype(float)
    expected = np.zeros_like(xs)
    for ti, wi in zip(t, w):
        for tj, wj in zip(t, w):
            d = (xs + ti / 2 - point[0]) * normal[0] + (ys + tj / 2 - point[1]) * normal[1]
            expected += wi * wj / 4 * 0.5 * (1 - special.erf(d / (math.sqrt(2) * sigma)))
    assert np.abs(image[40:80, 80:120] - expected).max() < 2e-4


PROFILES = {
    "dark": (dict(kind="dark", level=0.3), lambda d: np.where(d > 0, 0.3, 1.0), []),
    "rim": (dict(kind="rim", level=0.1, interior=0.8, width=3.0),
            lambda d: np.where(d > 0, 0.8 - 0.7 * np.exp(-np.maximum(d, 0) / 3.0), 1.0), []),
    "band": (dict(kind="band", level=0.2, interior=0.9, width=5.0),
             lambda d: np.where(d > 0, np.where(d < 5.0, 0.2, 0.9), 1.0), [5.0]),
    "gaussian_band": (dict(kind="gaussian_band", depth=0.6, width=1.5, offset=0.0, interior=1.0),
                      lambda d: 1.0 - 0.6 * np.exp(-0.5 * (d / 1.5) ** 2), None),
    "halo and ring": (dict(kind="dark", level=0.4, halo=0.3, halo_width=2.0, ring_depth=0.5, ring_position=6.0,
                           ring_width=1.0),
                      lambda d: np.where(d > 0, 0.4 * (1 - 0.5 * np.exp(-0.5 * (d - 6.0) ** 2)),
                                         1 + 0.3 * np.exp(np.minimum(d, 0) / 2.0)), []),
}


@pytest.mark.parametrize("name", PROFILES)
def test_edge_profiles_without_blur_are_their_pixel_averages(name):
    # no PSF: a pixel is the mean of T(d) over its width, d = x - x_edge. The model's cells are box means of T
    # from tables on a 1/64 px grid, linearly interpolated (error T'' (1/64)^2 / 8 <= 1e-5 for these profiles;
    # the step at d = 0 lies on a node and is exact); measured <= 6e-6, tolerance 5e-5 of the contrast, adaptive
    # quadrature of the closed forms for the expected values
    edge, profile, breaks = PROFILES[name]
    x_edge = 60.37
    image, _ = render(vertical_edge(x_edge), size=(120, 40), psf=None, edge=edge, **FLAT)
    x = np.arange(40.0, 90.0)
    expected = [integrate.quad(lambda t: float(profile(np.array(t - x_edge))), xi - 0.5, xi + 0.5,
                               points=None if breaks is None else [x_edge + b for b in [0.0] + breaks
                                                                   if xi - 0.5 < x_edge + b < xi + 0.5] or None,
                               epsabs=1e-11)[0] for xi in x]
    assert np.abs(image[20, 40:90] - expected).max() < 5e-5


@pytest.mark.parametrize("name", ["rim", "band", "gaussian_band", "halo and ring"])
def test_blurred_edge_profiles_are_their_convolution_with_the_psf(name):
    # a straight edge: pixel value = integral of T(y - x_edge) (box * Gaussian)(x - y) dy, the box * Gaussian
    # being Phi((t + 1/2) / s) - Phi((t - 1/2) / s); adaptive quadrature with the profile's steps as break
    # points. Tolerance 5e-5 of the contrast (measured <= 1e-5): the model's sub-pixel quadrature residual at
    # sd 1.5 px (~1e-5 for an edge inside a cell, see the erf test) plus the tables' interpolation error
    edge, profile, breaks = PROFILES[name]
    x_edge, sigma = 60.37, 1.5
    image, _ = render(vertical_edge(x_edge), size=(120, 40), psf=("gaussian", sigma), edge=edge, **FLAT)

    def weight(t):
        return special.ndtr((t + 0.5) / sigma) - special.ndtr((t - 0.5) / sigma)

    x = np.arange(40.0, 90.0)
    points = [x_edge + b for b in [0.0] + (breaks or [])]
    expected = [integrate.quad(lambda y: float(profile(np.array(y - x_edge))) * weight(xi - y), xi - 12, xi + 12,
                               points=[p for p in points if xi - 12 < p < xi + 12] or None, epsabs=1e-11,
                               limit=200)[0] for xi in x]
    assert np.abs(image[20, 40:90] - expected).max() < 5e-5


@pytest.mark.parametrize("psf", [None, ("gaussian", 0.3), ("gaussian", 2.0), ("disk", 3.5), ("airy", 2.5)])
def test_psfs_are_normalised_and_the_edge_band_joins_the_far_field(psf):
    # an invisible capsule (transmission 1 everywhere) across a tilted interface with a dark line: the pixels of
    # the supersampled edge band must equal the 1D far-field solution, which itself equals the no-capsule image.
    # Normalised kernels keep a uniform field uniform exactly (to float rounding, 1e-12); the interface line
    # crossing the band is the same up to the sub-pixel quadrature residual (measured <= 1.4e-4 on the 0.18 deep
    # line, largest for a blur of sd 0.3 px, about the cell size, where the moment correction is least accurate)
    common = dict(size=(160, 120), psf=psf, interface_tilt_deg=2.0, liquids=(0.8, 0.6),
                  interface_line=dict(kind="dark", contrast=0.3, width=1.0, inside=1.0), camera=dict(bits=None))
    angle = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    circle = np.column_stack([80.2 + 40 * np.cos(angle), 60.1 + 40 * np.sin(angle)])
    invisible, _ = render(circle, edge=dict(kind="dark", level=1.0), **common)
    nothing, _ = render(None, **common)
    assert np.abs(invisible - nothing).max() < 2e-4
    uniform, _ = render(circle, edge=dict(kind="dark", level=1.0), **dict(common, **FLAT))
    assert np.abs(uniform - 1.0).max() < 1e-12


def test_disk_psf_has_its_radius_in_the_edge_spread():
    # a uniform disk of radius R spreads an edge over exactly [-R, R] with the closed-form
    # ESF(x) = 1/2 + (x sqrt(R^2 - x^2) / R^2 + asin(x / R)) / pi; pixels are its pixel means. Tolerance 2e-3 of
    # the contrast: the disk's rim is sampled on an h/8 grid (weights linear in the radial distance) and the
    # sub-pixel quadrature meets the kink of the ESF at |x| = R
    radius, x_edge = 3.5, 100.3

    def esf(x):
        t = np.clip((x_edge - x) / radius, -1, 1)
        return 0.5 + (t * np.sqrt(1 - t * t) + np.arcsin(t)) / np.pi

    image, _ = render(vertical_edge(x_edge), size=(200, 40), psf=("disk", radius), edge=dict(kind="dark", level=0.0),
                      **FLAT)
    x = np.arange(200.0)
    assert np.abs(image[20] - pixel_average(esf, x, nodes=200)).max() < 2e-3
    inside_spread = (image[20] > 1e-9) & (image[20] < 1 - 1e-9)  # pixels the spread reaches: |x - x_edge| < R + 1/2
    assert set(np.nonzero(inside_spread)[0]) == set(np.nonzero(np.abs(x - x_edge) < radius + 0.5)[0])


def test_airy_psf_has_its_first_dark_ring_at_its_size():
    # [2 J1(x)/x]^2 has its first zero at x = 3.8317: with x = 3.8317 rho / size the ring is at rho = size; its
    # second maximum (x = 5.1356, 1.75 % of the peak) at 1.3403 size. Sampled on a 1/32 px grid: the ring's
    # minimum is found to half a sample
    size, spacing = 3.0, 1.0 / 32
    kernel = psf_kernel(("airy", size), spacing)
    centre = kernel.shape[0] // 2
    radial = kernel[centre, centre:] / kernel[centre, centre]
    rho = np.arange(radial.size) * spacing
    first = np.argmin(radial[: int(1.2 * size / spacing)])
    assert abs(rho[first] - size) <= spacing / 2 and radial[first] < 1e-6
    second = first + np.argmax(radial[first: int(1.6 * size / spacing)])
    assert abs(rho[second] - 1.3403 * size) <= spacing and radial[second] == pytest.approx(0.0175, abs=3e-4)
    assert airy_first_zero_px(0.5e-6, 0.25, 1e-6, 10.0) == pytest.approx(12.2)  # 0.61 lambda / NA, magnified


def test_airy_psf_edge_spread_matches_the_integrated_pattern():
    # the line-spread function of the truncated, normalised Airy pattern, integrated here by quadrature from the
    # formula, gives the edge spread; tolerance 1e-3 of the contrast (the model samples the pattern on an
    # h/8 grid, this test integrates it adaptively)
    size, x_edge = 2.0, 100.3
    x1 = 3.8317059702075125
    cutoff = special.jn_zeros(1, 5)[-1] / x1 * size

    def psf(rho):
        x = x1 * rho / size
        return (2 * special.j1(x) / x) ** 2 if x > 0 else 1.0

    total = integrate.quad(lambda r: 2 * np.pi * r * psf(r), 0, cutoff, limit=200)[0]
    grid = np.linspace(-cutoff, cutoff, 801)
    lsf = np.array([2 * integrate.quad(lambda v: psf(math.hypot(u, v)), 0, math.sqrt(max(cutoff**2 - u**2, 0)),
                                       limit=200)[0] for u in grid]) / total
    esf = np.concatenate([[0], np.cumsum((lsf[1:] + lsf[:-1]) / 2 * np.diff(grid))])
    image, _ = render(vertical_edge(x_edge), size=(200, 40), psf=("airy", size), edge=dict(kind="dark", level=0.0),
                      **FLAT)
    x = np.arange(200.0)
    expected = pixel_average(lambda t: np.interp(x_edge - t, grid, esf, left=0, right=1), x, nodes=100)
    assert np.abs(image[20] - expected).max() < 1e-3


FLAT_FIELD = dict(size=(512, 512), psf=None, edge="dark", liquids=(0.5, 0.5), interface_line=dict(kind="none"))
N_PIXELS = 512 * 512


def flat_field(**camera):
    image, _ = render(None, camera=camera, seed=3, **FLAT_FIELD)
    return image.astype(float)


def test_shot_noise_is_poisson():
    # 16 bit, full well 65535 e-: one electron per grey level, so a pixel is exactly a Poisson count of mean
    # 0.5 * 65535. With N = 512^2 pixels the sample mean has sd sqrt(mean / N) = 0.35 DN and the sample variance
    # a relative sd sqrt(2 / N) = 0.28 %: tolerances of 5 sd (a false failure once in 10^6 runs)
    mean = 0.5 * 65535
    image = flat_field(bits=16, full_well=65535)
    assert image.mean() == pytest.approx(mean, abs=5 * math.sqrt(mean / N_PIXELS))
    assert image.var() == pytest.approx(mean, rel=5 * math.sqrt(2 / N_PIXELS))


def test_shot_noise_at_8_bit_includes_the_quantisation():
    # 8 bit, full well 10^4 e-: 39.2 e- per level, variance mean/39.2 = 3.25 DN^2 plus 1/12 DN^2 from the
    # rounding (2.5 % of it, 9 times the 5-sd tolerance of 0.28 % * 5 = 1.4 %: the test sees the rounding)
    per_level = 1e4 / 255
    mean = 0.5 * 255
    image = flat_field(bits=8, full_well=1e4)
    assert image.mean() == pytest.approx(mean, abs=5 * math.sqrt(mean / per_level / N_PIXELS))
    assert image.var() == pytest.approx(mean / per_level + 1 / 12, rel=5 * math.sqrt(2 / N_PIXELS))


def test_read_noise_has_its_standard_deviation():
    # Gaussian read noise of sd 3 DN on a noiseless signal, rounded: sd sqrt(9 + 1/12); the sample sd has a
    # relative sd sqrt(1 / (2 N)) = 0.14 %: 5 sd
    image = flat_field(bits=16, read_noise=3.0)
    assert image.std() == pytest.approx(math.sqrt(9 + 1 / 12), rel=5 * math.sqrt(1 / (2 * N_PIXELS)))
    assert image.mean() == pytest.approx(0.5 * 65535, abs=5 * 3 / math.sqrt(N_PIXELS))


def test_fixed_pattern_gain_has_its_spread_and_stays_fixed():
    # per-pixel gain 1 + 0.01 g, g standard normal: the relative sd of a noiseless flat field is 0.01 (the
    # rounding adds 0.3 DN / 327 DN in quadrature, nil), known to 5 sd = 5 * 0.14 %; the pattern depends on
    # pattern_seed only, not on the noise seed
    image = flat_field(bits=16, prnu=0.01)
    assert image.std() / image.mean() == pytest.approx(0.01, rel=5 * math.sqrt(1 / (2 * N_PIXELS)))
    again, _ = render(None, camera=dict(bits=16, prnu=0.01), seed=99, **FLAT_FIELD)
    other, _ = render(None, camera=dict(bits=16, prnu=0.01, pattern_seed=1), seed=3, **FLAT_FIELD)
    assert np.array_equal(again, image) and not np.array_equal(other, image)


@pytest.fixture(scope="module")
def shell():
    from capsule_elastometry.shape.parameters import ShapeParameters
    from capsule_elastometry.shape.solver import solve_shape

    solution = solve_shape(ShapeParameters("shell", sigma=0.5, surface_tension=0.1, young_modulus=1.0,
                                           bending_modulus=1e-3))
    assert solution.success
    return solution


@pytest.mark.parametrize("psf", [None, ("gaussian", 1.5)])
def test_darkened_area_of_a_dark_capsule_is_the_polygon_area(shell, psf):
    # transmission 0 inside, 1 outside: without blur each pixel is its covered fraction, whose sum is the area
    # up to the cells' box approximation of the coverage across a tilted edge (zero-mean along the outline:
    # measured < 1e-5 of the area); a normalised blur moves no light in or out of the image
    c = shell.contour
    image, truth = microscope_image(c.r, c.z, outline_psi=c.psi, rest_radius_px=60, size=(240, 160), psf=psf,
                                    edge=dict(kind="dark", level=0.0), **FLAT)
    area = polygon_area(truth["outline"])
    assert (1 - image).sum() == pytest.approx(area, rel=2e-5)


def test_truth_geometry(shell):
    c = shell.contour
    _, truth = microscope_image(c.r, c.z, outline_psi=c.psi, rest_radius_px=80, size=(320, 200),
                                interface_tilt_deg=-3.0, camera=dict(bits=None))
    slope, (x0, y0) = truth["interface_slope"], truth["centre"]
    assert slope == pytest.approx(math.tan(math.radians(-3.0)))
    for x, y in truth["contact_points"]:  # on the interface line, at the contact radius from the axis
        assert y - y0 == pytest.approx(slope * (x - x0), abs=1e-9)
        assert math.hypot(x - x0, y - y0) == pytest.approx(80 * shell.contact_radius, rel=1e-12)
    assert truth["height_upper"] == pytest.approx(80 * shell.height, rel=1e-9)
    outline = truth["outline"]
    steps = np.hypot(*np.diff(np.vstack([outline, outline[:1]]), axis=0).T)
    assert steps.max() <= 0.25 + 1e-9  # the truth polygon: chords <= 0.25 px
    assert outline[:, 0].mean() == pytest.approx(x0, abs=0.01)


@pytest.mark.parametrize("tilt", [-5.0, 1.5, 5.0])
def test_interface_line_has_the_given_tilt(tilt):
    # the darkness of a column across a thin dark line (no step: equal liquids) has its centroid exactly on the
    # line (blur and pixel area keep first moments), so the fitted slope is tan(tilt) to rounding; tolerance
    # 1e-5 in slope (0.0006 degrees), 1e-3 px in the intercept
    size, centre = (600, 200), (300.0, 100.4)
    image, _ = render(None, size=size, interface_point=centre, interface_tilt_deg=tilt, psf=("gaussian", 1.0),
                      liquids=(0.8, 0.8), interface_line=dict(kind="dark", contrast=0.3, width=1.2),
                      camera=dict(bits=None))
    darkness = 0.8 - image
    x = np.arange(size[0], dtype=float)
    y_line = centre[1] + math.tan(math.radians(tilt)) * (x - centre[0])
    rows = np.arange(size[1], dtype=float)[:, None]
    window = np.abs(rows - y_line) < 15
    y_found = (darkness * window * rows).sum(axis=0) / (darkness * window).sum(axis=0)
    slope, intercept = np.polyfit(x - centre[0], y_found, 1)
    assert slope == pytest.approx(math.tan(math.radians(tilt)), abs=1e-5)
    assert intercept == pytest.approx(centre[1], abs=1e-3)


def test_output_types_and_jpeg_round_trip(shell):
    c = shell.contour
    common = dict(outline_psi=c.psi, rest_radius_px=40, size=(160, 120), psf=("gaussian", 1.0), edge="rim")
    grey8, _ = microscope_image(c.r, c.z, **common)
    grey16, _ = microscope_image(c.r, c.z, camera=dict(bits=16), **common)
    assert grey8.dtype == np.uint8 and grey8.shape == (120, 160)
    assert grey16.dtype == np.uint16 and abs(grey16.astype(float) / 257 - grey8).max() <= 1.0  # same scene
    rgb, _ = microscope_image(c.r, c.z, camera=dict(rgb=True, channel_gains=(1.0, 0.9, 0.8)), **common)
    assert rgb.dtype == np.uint8 and rgb.shape == (120, 160, 3)
    assert rgb[..., 0].mean() > rgb[..., 1].mean() > rgb[..., 2].mean()  # R, G, B order
    jpeg, _ = microscope_image(c.r, c.z, camera=dict(jpeg_quality=90), **common)
    assert jpeg.dtype == np.uint8 and jpeg.shape == grey8.shape
    assert 0 < np.abs(jpeg.astype(float) - grey8).mean() < 1.0  # lossy, but at quality 90 well below 1 DN
    jpeg_rgb, _ = microscope_image(c.r, c.z, camera=dict(rgb=True, channel_gains=(1.0, 0.9, 0.8), jpeg_quality=95),
                                   **common)
    assert jpeg_rgb.shape == rgb.shape and np.abs(jpeg_rgb.astype(float) - rgb).mean() < 1.5
    assert np.abs(jpeg_rgb.astype(float) - rgb[..., ::-1]).mean() > 10  # channel order kept through cv2's BGR
    with pytest.raises(ValueError, match="8-bit"):
        microscope_image(c.r, c.z, camera=dict(bits=16, jpeg_quality=90), **common)


def test_dust_touching_the_outline_stays_outside_it(shell):
    c = shell.contour
    image, truth = microscope_image(c.r, c.z, outline_psi=c.psi, rest_radius_px=60, size=(240, 160), psf=None,
                                    dust=dict(count=6, touching=3, max_size=8.0), camera=dict(bits=None), seed=5)
    specks = truth["dust"]
    assert len(specks) == 6 and sum(s["touching"] for s in specks) == 3
    assert all(max(s["axes"]) <= 4.0 for s in specks)  # up to 8 px across
    outline = truth["outline"]
    for speck in specks[:3]:  # each touching speck's centre lies one semi-axis reach outside the outline
        distance = np.hypot(*(outline - speck["centre"]).T).min()
        assert min(speck["axes"]) - 0.3 <= distance <= max(speck["axes"]) + 0.3
