"""Named edge profiles, point-spread functions and the camera of the microscope model's accuracy cases.

Shared by tests/test_edge_profile.py and benchmarks/extraction_accuracy.py (and through it
benchmarks/extraction_systematic.py), so that a test and its benchmark read the same images.
Each is an option of `independent.microscope.microscope_image` (lengths in px, levels as
transmissions).
"""

EDGES = {
    "dark": dict(kind="dark", level=0.25),
    "rim4": dict(kind="rim", level=0.15, interior=0.85, width=4.0),
    "rim12": dict(kind="rim", level=0.15, interior=0.85, width=12.0),
    "band6": dict(kind="band", level=0.2, interior=0.85, width=6.0),
    "gauss2": dict(kind="gaussian_band", depth=0.7, width=2.0),
    "halo": dict(kind="dark", level=0.3, halo=0.25, halo_width=3.0),
}
PSFS = {"gauss1.5": ("gaussian", 1.5), "disk3": ("disk", 3.0), "airy2.5": ("airy", 2.5)}
#: 8 bit, shot noise of a 20000 e- well, a little read noise and fixed-pattern gain
CAMERA = dict(bits=8, full_well=20000, read_noise=0.5, prnu=0.003)
