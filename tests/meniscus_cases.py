"""Images of shells under gravity from the independent microscope model, with the solver's meniscus as truth.

Shared by the tests of the traced meniscus and of sigma from the meniscus. In the
solver's units (R0 = 1, Y_2D = 1, g = 1) a density difference is a Bond number times
sigma: a heavy shell at Bond number (R0/L_c)^2 = 1 (the meniscus descends to it, 13 px
deep at R0 = 60 px), a light one at 0.3 (it rises to it, 7 px at R0 = 40 px), and a
heavy one at 0.05, the Bond number of a 1 mm capsule between water and oil (9 px at
R0 = 40 px; L_c = 4.5 R0, so the image, 30 R0 wide, holds only 3.3 L_c on each side
and the meniscus' tails reach its borders).
"""

import math

import numpy as np

from capsule_elastometry.shape.parameters import ShapeParameters
from capsule_elastometry.shape.solver import solve_shape
from independent.microscope import LINE_DEFAULTS, microscope_image

SHELL = dict(model="shell", sigma=0.1, surface_tension=0.05, young_modulus=1.0, bending_modulus=1e-2, gravity=1.0)
#: (densities, R0 in px, image size (width, height) px)
CASES = {
    "heavy, Bond 1": (dict(density_lower=0.1, density_upper=0.0, density_inside=0.14), 60.0, (800, 300)),
    "light, Bond 0.3": (dict(density_lower=0.13, density_upper=0.10, density_inside=0.08), 40.0, (1000, 300)),
    "heavy, Bond 0.05": (dict(density_lower=0.1, density_upper=0.095, density_inside=0.12), 40.0, (1200, 300)),
}
LIQUIDS = (0.78, 0.70)
PSF_SD, READ_NOISE = 1.0, 2.0

_SOLVED = {}


def solved(name):
    """The converged solution of a case (cached: the cases are solved once per session)."""
    if name not in _SOLVED:
        solution = solve_shape(ShapeParameters(**SHELL, **CASES[name][0]))
        assert solution.success, solution.message
        _SOLVED[name] = solution
    return _SOLVED[name]


#: the interface's looks besides the default dark line: (the microscope model's ``interface_line``, ``liquids``);
#: a step with the lower liquid darker too, since the straight line's search misses the step of the default
#: liquids at Bond number 0.05 (its tails reach the image's borders)
LOOKS = {
    "bright line": (dict(kind="bright"), LIQUIDS),
    "step": (dict(kind="none"), LIQUIDS),
    "step, lower liquid darker": (dict(kind="none"), LIQUIDS[::-1]),
}


def meniscus_image(name, seed=1, flat=False, tilt_deg=0.0, look=None):
    """(solution, image, truth) of a case; ``flat``: the same scene with a straight interface; ``tilt_deg``: the
    interface (and the capsule with it) turned clockwise on screen; ``look``: a key of `LOOKS` (default: the
    dark line)."""
    _, radius_px, size = CASES[name]
    solution = solved(name)
    profile = None if flat else (solution.meniscus.r, solution.meniscus.z)
    line, liquids = LOOKS[look] if look else (None, LIQUIDS)
    image, truth = microscope_image(solution.contour.r, solution.contour.z, outline_psi=solution.contour.psi,
                                    rest_radius_px=radius_px, size=size, liquids=liquids, psf=("gaussian", PSF_SD),
                                    camera=dict(read_noise=READ_NOISE), interface_profile=profile,
                                    interface_tilt_deg=tilt_deg, interface_line=line, seed=seed)
    return solution, image, truth


def line_position_bound(columns=4):
    """Cramer-Rao sd (px) of the centre of a Gaussian dip of amplitude A and sd s under white noise sd n per pixel:
    var = 2 s n^2 / (columns A^2 sqrt(pi)); s the line's sd with the PSF and the pixel, A in grey levels."""
    s = math.sqrt(LINE_DEFAULTS["width"] ** 2 + PSF_SD**2 + 1.0 / 12.0)
    amplitude = LINE_DEFAULTS["contrast"] * np.mean(LIQUIDS) * 255.0
    noise2 = READ_NOISE**2 + 1.0 / 12.0  # read noise and 8-bit quantisation
    return math.sqrt(2.0 * s * noise2 / (columns * amplitude**2 * math.sqrt(math.pi)))


def step_position_bound(columns=4):
    """Cramer-Rao sd (px) of the position of a step of height D, blurred by a Gaussian of sd s, under white noise
    sd n per pixel: the Fisher information is columns D^2 / n^2 times the integral of the blur's density squared,
    1 / (2 s sqrt(pi)); s the PSF with the pixel, D the liquids' difference in grey levels."""
    s = math.sqrt(PSF_SD**2 + 1.0 / 12.0)
    step = abs(LIQUIDS[0] - LIQUIDS[1]) * 255.0
    noise2 = READ_NOISE**2 + 1.0 / 12.0
    return math.sqrt(2.0 * s * math.sqrt(math.pi) * noise2 / (columns * step**2))
