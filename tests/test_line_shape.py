"""The interface line's centre and the PSF from the line's own profile, where the capsule's edge does not tell the
blur (contour/line_shape.py, interface.fit_line_profile's ``centre_at_free_blur``).

The 1D profiles are made here from the independent microscope model's line spreads
(tests/independent/microscope.py: its own PSF code, on its 1/64 px grid), not from the
extractor's kernel: the two liquids' levels (the microscope model's 0.70 above, 0.78 below)
times a dark line, convolved with the line spread and the pixel's 1 px, read every 0.25 px.
The images are the microscope model's Gaussian bands (a membrane's mid-surface, no step into
the capsule), the truth the solver's shape.
"""

import math

import numpy as np
import pytest

from independent import microscope
from independent.edge_cases import EDGES, PSFS
from capsule_elastometry.contour import extract_contour
from capsule_elastometry.contour.edge_profile import EdgeProfile
from capsule_elastometry.contour.interface import InterfaceLine, fit_line_profile
from capsule_elastometry.fitting.contact_rounding import drawn_rounding
from capsule_elastometry.shape.parameters import ShapeParameters
from capsule_elastometry.shape.solver import output_mesh, resolve_on_mesh, solve_shape

FINE = microscope._FINE
UPPER, LOWER = 0.70, 0.78


def _profile(line_shape, width, psf, contrast=0.15):
    """(offsets px, profile / upper level) across a dark line of ``line_shape`` ('gaussian': sd ``width``;
    'uniform': full width) under ``psf`` (kind, size)."""
    u = np.arange(-40.0, 40.0 + FINE / 2, FINE)
    liquids = np.where(u < 0, UPPER, np.where(u > 0, LOWER, 0.5 * (UPPER + LOWER)))
    if line_shape == "gaussian":
        line = contrast * np.exp(-0.5 * (u / width) ** 2)
    else:
        line = contrast * np.clip((0.5 * width - np.abs(u)) / FINE + 0.5, 0.0, 1.0)
    spread = microscope._line_spread(*psf)
    assert spread.size % 2 == 1  # centred on its middle sample: no shift of the line
    pixel = np.ones(int(round(1.0 / FINE)) + 1)
    pixel[[0, -1]] = 0.5  # 1 px exactly, centred
    blurred = np.convolve(np.convolve(liquids * (1.0 - line), spread, "same"), pixel / pixel.sum(), "same")
    offsets = np.arange(-10.0, 10.0 + 0.125, 0.25)
    return offsets, np.interp(offsets, u, blurred) / UPPER


#: (line shape, its width px) of the lines, and the PSFs with their sd-equivalent blur (px)
LINES = [("gaussian", 1.0), ("gaussian", 2.0), ("uniform", 3.0)]
LINE_PSFS = {"gaussian 1.5": (("gaussian", 1.5), 1.5), "disk 3": (("disk", 3.0), 1.6), "airy 2.5": (("airy", 2.5), 1.0)}
#: px: the centre on noiseless profiles, limited by the 1D model's 0.25 px grid and the fits' tolerances
CENTRE_PX = 0.02


@pytest.mark.parametrize("line_shape, width", LINES)
@pytest.mark.parametrize("psf", LINE_PSFS)
def test_the_lines_centre_and_psf_under_a_blur_given_too_small(line_shape, width, psf):
    # the blur given is 0.6 times the PSF's: a Gaussian band's edge profile gave 0.88 px for a 1.5 px PSF
    (kind, size), blur = LINE_PSFS[psf]
    offsets, profile = _profile(line_shape, width, (kind, size))
    given = math.sqrt((0.6 * blur) ** 2 + 1.0 / 12.0)
    line = InterfaceLine(0.0, 0.0, 100, 0.0, kind="dark")
    at_given = fit_line_profile(line, offsets, profile, given)
    assert abs(at_given.intercept) > 0.1  # the blur given moves the centre: this case can fail
    free = fit_line_profile(line, offsets, profile, given, centre_at_free_blur=True)
    assert abs(free.intercept) < CENTRE_PX
    # the PSF measured: its kind, and its size within 3 % (the line's shape trades off a little against it)
    assert free.psf[0] == kind and free.psf[1] == pytest.approx(size, rel=0.03)


#: sd of the noise added to the 1D profile (of the liquids' level): a median over ~75 columns of a camera's ~0.01
NOISE_SD = 0.002
NOISE_SEEDS = 20


@pytest.mark.parametrize("psf", ["gaussian 1.5", "airy 2.5"])
def test_under_noise_the_lines_centre_is_unbiased(psf):
    # 20 seeds of a Gaussian line (sd 1 px) under a blur given 0.6 times too small; measured: mean -0.033 and
    # -0.003 px, sd 0.078 and 0.031 px (the sharp band with the blur free, the fit before: -0.093 and -0.094 px,
    # sd 0.046 and 0.011). The bound, 3 standard errors of the mean, is 0.052 px under the Gaussian PSF: a bias
    # of 0.09 px is 5.2 standard errors from 0 and passes it with probability ~1.4% (power ~99%)
    (kind, size), blur = LINE_PSFS[psf]
    offsets, clean = _profile("gaussian", 1.0, (kind, size))
    line = InterfaceLine(0.0, 0.0, 100, 0.0, kind="dark")
    given = math.sqrt((0.6 * blur) ** 2 + 1.0 / 12.0)
    centres = np.array([fit_line_profile(line, offsets, clean + np.random.default_rng(seed).normal(0, NOISE_SD,
                                                                                                   clean.size),
                                         given, centre_at_free_blur=True).intercept for seed in range(NOISE_SEEDS)])
    standard_error = centres.std(ddof=1) / math.sqrt(NOISE_SEEDS)
    assert abs(centres.mean()) < 3.0 * standard_error
    assert centres.std(ddof=1) < 0.1  # px: a line's centre to a tenth of a px under this noise


def test_a_line_fitted_at_a_known_blur_measures_no_psf():
    offsets, profile = _profile("gaussian", 1.0, ("gaussian", 1.5))
    line = fit_line_profile(InterfaceLine(0.0, 0.0, 100, 0.0, kind="dark"), offsets, profile, math.sqrt(1.5**2 + 1 / 12))
    assert line.psf is None and abs(line.intercept) < 0.05


@pytest.fixture(scope="module")
def shapes():
    """The solver's shell and membrane of the accuracy cases, on their mesh refined four times."""
    parameters = {"shell": ShapeParameters(model="shell", sigma=0.5, surface_tension=0.1, young_modulus=1.0,
                                           bending_modulus=1e-3),
                  "membrane": ShapeParameters(model="membrane", sigma=0.05, surface_tension=0.1, young_modulus=1.0)}
    solutions = {name: solve_shape(p) for name, p in parameters.items()}
    return {name: resolve_on_mesh(s, output_mesh(s, 4)) or s for name, s in solutions.items()}


#: the targets of the issue "Real microscope images" for R0, the heights and the contact radius
RELATIVE = 1e-3
RADIUS = 40.0


@pytest.mark.parametrize("shape", ["shell", "membrane"])
@pytest.mark.parametrize("psf", PSFS)
def test_a_gaussian_band_at_forty_px_meets_the_geometry_targets(shapes, shape, psf):
    # noise-free 16-bit images; the blur estimated from the band alone (0.88-0.92 px for PSFs of 1.5-1.6 px)
    # put the contact radius 0.25-0.77 % small and, with the line's centre fitted as a sharp band, the heights
    # up to 0.37 % off
    solution = shapes[shape]
    c = solution.contour
    margin = 0.4 * RADIUS + 30
    size = (math.ceil(2 * c.r.max() * RADIUS + 2 * margin),
            math.ceil((solution.height + solution.height_lower) * RADIUS + 2 * margin))
    image, _ = microscope.microscope_image(c.r, c.z, outline_psi=c.psi, rest_radius_px=RADIUS, size=size,
                                           edge=EDGES["gauss2"], psf=PSFS[psf], camera=dict(bits=16), seed=0)
    rounding = drawn_rounding(solution, RADIUS) if shape == "shell" else 0.0
    result = extract_contour(image, contact_rounding=rounding)
    assert result.success, result.message
    p = result.profile
    assert p.height_upper == pytest.approx(solution.height * RADIUS, rel=RELATIVE)
    assert p.height_lower == pytest.approx(solution.height_lower * RADIUS, rel=RELATIVE)
    assert p.contact_radius == pytest.approx(solution.contact_radius * RADIUS, rel=RELATIVE)
    assert p.rest_radius == pytest.approx(RADIUS, rel=RELATIVE)
    # the blur is the PSF's, as the line measured it (its sd-equivalent, by the extractor's own conversion)
    truth = EdgeProfile("band", *PSFS[psf], 0.0, {}, (), 0.0, None, None).blur
    assert result.blur == pytest.approx(truth, rel=0.05)
