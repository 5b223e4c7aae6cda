"""Accuracy of the contour extraction on images of the independent microscope model.

Usage: python benchmarks/extraction_accuracy.py [--full [--radii R,R,...]] [--quick] [--noiseless] [--rounded]
       [--timeout S]

The images come from tests/independent/microscope.py, a model of bright-field optics
written without the project's renderer (shared with the extractor's design), so they
test the extractor on images it was not made with. For each shape (a shell at
sigma/Y = 0.5, gamma/Y = 0.1, E_B/(Y R0^2) = 1e-3; a membrane at sigma/Y = 0.05), rest
radius, edge profile and point-spread function it prints whether `extract_contour`
succeeded (or its message), the RMS and the mean (bias) of the signed distances of the
extracted outline points from the truth polygon (px, positive outward), the bias of the
points within 30 px of the interface line, and the relative errors of R0, the upper and
lower heights and the contact radius against the solver's (x rest_radius_px). A final
section varies one condition at a time (tilt, illumination, dust, JPEG, RGB, 16 bit,
a thin or bright interface line, a liquid step) on one shell.

By default every edge profile meets every PSF at R0 = 150 px for both shapes, and every
edge profile the Gaussian PSF at R0 = 60 and 400 px for the shell, then the conditions
(about 80 s on a busy 2-core machine); --full crosses everything for both shapes at R0 = 40,
60, 150 and 400 px (about four minutes), --quick runs R0 = 150 px alone (about 30 s). Each
extraction runs in a worker process and counts as failed after --timeout seconds
(default 5; the extractor takes 0.2-1.5 s on these images, but a few minutes on some).

The targets (issue "Real microscope images"): RMS <= 0.1 px, |bias| <= 0.02 px along the
outline and <= 0.03 px near the interface, R0, heights and contact radius within 0.1 %.
A case that misses one is marked with the failing quantities. This script reports; it
does not fix the extractor. After the table and its summary, one line per edge profile x PSF
gives the worst of each measure over shapes and radii, marked where it misses its target.

The camera is an 8-bit one with shot noise (full well 20000 e-), 0.5 DN read noise and a
0.3 % fixed-pattern gain, unless --noiseless (an ideal 16-bit camera).

The extractor draws a kink at the contact points unless told the outline's rounding there;
--rounded tells each shell its true shape's (`fitting.contact_rounding.drawn_rounding`), as
`capsule-fit` tells its second extraction the fitted shape's.
"""

from __future__ import annotations

import argparse
import math
import multiprocessing
import os
import subprocess
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "tests"))

from independent.edge_cases import CAMERA, EDGES, PSFS  # noqa: E402
from independent.microscope import microscope_image, signed_distance  # noqa: E402

from capsule_elastometry.contour.extract import extract_contour  # noqa: E402
from capsule_elastometry.fitting.contact_rounding import drawn_rounding  # noqa: E402
from capsule_elastometry.shape.parameters import ShapeParameters  # noqa: E402
from capsule_elastometry.shape.solver import output_mesh, resolve_on_mesh, solve_shape  # noqa: E402

SHAPES = {
    "shell": ShapeParameters("shell", sigma=0.5, surface_tension=0.1, young_modulus=1.0, bending_modulus=1e-3),
    "membrane": ShapeParameters("membrane", sigma=0.05, surface_tension=0.1, young_modulus=1.0),
}
#: one condition changed at a time on the shell, dark, gauss1.5 (a case that meets the targets)
VARIANTS = {
    "tilt +3 deg": dict(interface_tilt_deg=3.0),
    "tilt -5 deg": dict(interface_tilt_deg=-5.0),
    "gradient 30% + vignetting 50%": dict(illumination=dict(gradient=0.3, gradient_angle_deg=20, vignetting=0.5)),
    "dust 12 (4 touching)": dict(dust=dict(count=12, touching=4, max_size=8.0)),
    "lensing spot + inner ring": dict(edge=dict(EDGES["dark"], spot=0.6, spot_radius=15.0, ring_depth=0.3,
                                                ring_position=25.0, ring_width=2.0)),
    "JPEG quality 80": dict(camera=dict(CAMERA, jpeg_quality=80)),
    "RGB": dict(camera=dict(CAMERA, rgb=True)),
    "16 bit": dict(camera=dict(CAMERA, bits=16, full_well=40000)),
    "interface line 5% contrast": dict(interface_line=dict(kind="dark", contrast=0.05, width=1.0)),
    "bright interface line": dict(interface_line=dict(kind="bright", contrast=0.15, width=1.0)),
    "interface step only": dict(interface_line=dict(kind="none")),
    "liquid step 40%": dict(liquids=(0.8, 0.48)),
}
TARGETS = dict(rms=0.1, bias=0.02, bias_interface=0.03, relative=1e-3)
NEAR_INTERFACE = 30.0  # px


def extractor_version():
    """The checkout's commit, and whether the extractor has uncommitted changes (others may edit it while this runs)."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True, text=True,
                              check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "capsule_elastometry/contour"], cwd=root,
                               capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown (no git)"
    return f"{head}{' with uncommitted changes in capsule_elastometry/contour' if dirty else ''}"


def truth_solution(parameters):
    """The solver's shape on its mesh refined four times (the outline's interpolation error is then negligible)."""
    solution = solve_shape(parameters)
    if not solution.success:
        raise RuntimeError(f"the solver failed: {solution.message}")
    return resolve_on_mesh(solution, output_mesh(solution, 4)) or solution


def image_size(solution, rest_radius_px):
    """Width and height that hold the capsule with a margin of 0.4 R0 + 30 px on every side."""
    margin = 0.4 * rest_radius_px + 30
    width = 2 * solution.contour.r.max() * rest_radius_px + 2 * margin
    height = (solution.height + solution.height_lower) * rest_radius_px + 2 * margin
    return int(math.ceil(width)), int(math.ceil(height))


class Extractor:
    """`extract_contour` (or another top-level ``work``) in a worker process, abandoned after a timeout."""

    def __init__(self, timeout, work=None):
        self.timeout = timeout
        self.work = _extract if work is None else work
        self.pool = None

    def __call__(self, *arguments):
        """The work's result (for the extraction a plain dict), or raises TimeoutError."""
        if self.pool is None:
            self.pool = multiprocessing.get_context("spawn").Pool(1)
        job = self.pool.apply_async(self.work, arguments)
        try:
            return job.get(self.timeout)
        except multiprocessing.TimeoutError:
            self.close()
            raise TimeoutError(f"no result after {self.timeout:.0f} s") from None

    def close(self):
        if self.pool is not None:
            self.pool.terminate()
            self.pool.join()
            self.pool = None


def _extract(image, rounding=0.0):
    """Worker: the fields of the `ContourResult` the benchmark reads, its contact curves rounded with ``rounding``
    px (`extract_contour`'s ``contact_rounding``)."""
    result = extract_contour(image, contact_rounding=rounding)
    fields = dict(success=result.success, message=result.message, blur=result.blur, appearance=result.appearance)
    if result.success:
        fields.update(outline_x=result.outline_x, outline_y=result.outline_y,
                      **{key: getattr(result.profile, key)
                         for key in ("rest_radius", "height_upper", "height_lower", "contact_radius")})
    return fields


def measure(extract, solution, rest_radius_px, rounding=0.0, **options):
    """Render one image, extract its contour (the contact curves rounded with ``rounding`` px) and compare: a dict
    of the errors, or of the failure."""
    c = solution.contour
    options.setdefault("camera", CAMERA)
    options.setdefault("size", image_size(solution, rest_radius_px))
    start = time.perf_counter()
    image, truth = microscope_image(c.r, c.z, outline_psi=c.psi, rest_radius_px=rest_radius_px, **options)
    rendered = time.perf_counter() - start
    try:
        result = extract(image, rounding)
    except Exception as error:  # a crash or a timeout is a result to report, not the end of the benchmark
        return dict(success=False, message=f"{type(error).__name__}: {error}",
                    time=(rendered, time.perf_counter() - start - rendered))
    extracted = time.perf_counter() - start - rendered
    if not result["success"]:
        return dict(success=False, message=result["message"], time=(rendered, extracted))
    return dict(success=True, time=(rendered, extracted), **errors(result, truth, solution, rest_radius_px))


def errors(result, truth, solution, rest_radius_px):
    """Outline distances (px, + outward) and the relative errors of the geometry."""
    points = np.column_stack([result["outline_x"], result["outline_y"]])
    outward = -signed_distance(truth["outline"], points)[0]
    (x0, y0), slope = truth["centre"], truth["interface_slope"]
    from_interface = np.abs((points[:, 1] - y0) - slope * (points[:, 0] - x0)) / math.hypot(1.0, slope)
    near = from_interface < NEAR_INTERFACE
    expected = dict(rest_radius=1.0, height_upper=solution.height, height_lower=solution.height_lower,
                    contact_radius=solution.contact_radius)
    relative = {key: result[key] / (value * rest_radius_px) - 1.0 for key, value in expected.items()}
    return dict(rms=float(np.sqrt(np.mean(outward**2))), bias=float(outward.mean()),
                bias_interface=float(outward[near].mean()) if near.any() else math.nan,
                n_points=len(outward), relative=relative, blur=result["blur"], appearance=result["appearance"])


def misses(row):
    """Names of the targets a successful case misses."""
    if not row["success"]:
        return ["failed"]
    missed = [name for name in ("rms", "bias", "bias_interface") if not abs(row[name]) <= TARGETS[name]]
    missed += [key for key, value in row["relative"].items() if not abs(value) <= TARGETS["relative"]]
    return missed


HEADER = (f"{'shape':<9}{'R0':>5} {'edge':<7}{'psf':<9}{'ok':<3}{'rms':>7}{'bias':>8}{'b@iface':>8}"
          f"{'dR0 %':>8}{'dh_up %':>8}{'dh_lo %':>8}{'drc %':>8}{'blur':>6} {'s/render+extract':>17}  misses")


def row_line(label, row):
    """One printed line of the table."""
    rendered, extracted = row["time"]
    timing = f"{rendered:6.2f}+{extracted:5.2f}"
    if not row["success"]:
        return f"{label}{'no':<3}{'':>63} {timing:>17}  FAILED: {row['message'][:90]}"
    r = row["relative"]
    numbers = (f"{row['rms']:7.3f}{row['bias']:+8.3f}{row['bias_interface']:+8.3f}"
               f"{100 * r['rest_radius']:+8.3f}{100 * r['height_upper']:+8.3f}{100 * r['height_lower']:+8.3f}"
               f"{100 * r['contact_radius']:+8.3f}{row['blur']:6.2f}")
    missed = misses(row)
    return f"{label}{'yes':<3}{numbers} {timing:>17}  {', '.join(missed) if missed else 'all targets met'}"


def shell_rounding(shape, solution, rest_radius_px):
    """The contact rounding (px) that `capsule-fit`'s second extraction gives a shell (its fitted shape's; here
    the truth's), 0 for a membrane."""
    return drawn_rounding(solution, rest_radius_px) if shape == "shell" else 0.0


def run_grid(extract, solutions, cases, camera, rounded=False):
    """The main table over (shapes, rest radius, edges, PSFs) cases, the shells' contact curves rounded as their
    shape is where ``rounded``; returns its rows."""
    rows = []
    print(HEADER)
    for shape, solution in solutions.items():
        for shapes, radius, edges, psfs in cases:
            if shape not in shapes:
                continue
            rounding = shell_rounding(shape, solution, radius) if rounded else 0.0
            for edge_name in edges:
                for psf_name in psfs:
                    row = measure(extract, solution, radius, rounding, edge=EDGES[edge_name], psf=PSFS[psf_name],
                                  camera=camera, seed=len(rows))
                    row.update(shape=shape, radius=radius, edge=edge_name, psf=psf_name)
                    rows.append(row)
                    print(row_line(f"{shape:<9}{radius:>5} {edge_name:<7}{psf_name:<9}", row), flush=True)
    return rows


def run_variants(extract, solution, radius, camera):
    """One condition changed at a time on the shell, dark, with a Gaussian PSF of sd 1.5 px."""
    print(f"\nOne condition at a time: shell, R0 = {radius} px, edge dark, psf gauss1.5")
    print(f"{'condition':<31}" + HEADER[31:])
    rows = []
    for name, change in VARIANTS.items():
        options = dict(edge=EDGES["dark"], psf=PSFS["gauss1.5"], camera=camera, seed=100 + len(rows))
        options.update(change)
        row = measure(extract, solution, radius, **options)
        row.update(variant=name)
        rows.append(row)
        print(row_line(f"{name:<31}", row), flush=True)
    return rows


def summary(rows, keys=("edge", "psf", "shape", "radius")):
    """Counts of the cases that fail, miss or meet the targets, in all and grouped by ``keys``."""
    print(f"\n{len(rows)} cases: {sum(not r['success'] for r in rows)} failed, "
          f"{sum(r['success'] and not misses(r) for r in rows)} met every target")
    for key in keys:
        groups = {}
        for row in rows:
            groups.setdefault(row[key], []).append(row)
        parts = []
        for value, members in groups.items():
            good = [r for r in members if r["success"]]
            worst = max((abs(r["bias"]) for r in good), default=math.nan)
            parts.append(f"{value}: {len(members) - len(good)} failed, {sum(not misses(r) for r in good)}/"
                         f"{len(members)} on target, worst |bias| {worst:.3f} px")
        print(f"  by {key:<7}" + "; ".join(parts))


def profile_table(rows):
    """Per edge profile x PSF, over shapes and radii: the worst of each measure, '*' where it misses its target."""
    print(f"\nWorst over shapes and radii, per edge profile x PSF ('*': misses the target; failed cases counted apart)")
    print(f"{'edge':<8}{'psf':<10}{'cases':>6}{'failed':>7}{'rms':>9}{'|bias|':>9}{'|b@if|':>9}{'|dR0| %':>9}"
          f"{'|dh| %':>9}{'|drc| %':>9}")
    for edge in EDGES:
        for psf in PSFS:
            members = [r for r in rows if r["edge"] == edge and r["psf"] == psf]
            good = [r for r in members if r["success"]]
            if not members:
                continue
            worst = {name: max((abs(r[name]) for r in good), default=math.nan)
                     for name in ("rms", "bias", "bias_interface")}
            for name, keys in (("rest", ("rest_radius",)), ("height", ("height_upper", "height_lower")),
                               ("contact", ("contact_radius",))):
                worst[name] = max((abs(r["relative"][key]) for r in good for key in keys), default=math.nan)
            limits = dict(rms=TARGETS["rms"], bias=TARGETS["bias"], bias_interface=TARGETS["bias_interface"],
                          rest=TARGETS["relative"], height=TARGETS["relative"], contact=TARGETS["relative"])
            scale = dict(rest=100, height=100, contact=100)
            cells = "".join(f"{scale.get(name, 1) * value:8.3f}{'*' if not value <= limits[name] else ' '}"
                            for name, value in worst.items())
            print(f"{edge:<8}{psf:<10}{len(members):>6}{len(members) - len(good):>7} {cells}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--full", action="store_true", help="every edge and PSF at R0 = 40, 60, 150 and 400 px")
    parser.add_argument("--radii", default="40,60,150,400",
                        help="--full's rest radii, whole px (comma-separated; the noise seeds follow the cases' order)")
    parser.add_argument("--quick", action="store_true", help="only R0 = 150 px, without the variants")
    parser.add_argument("--noiseless", action="store_true",
                        help="an ideal 16-bit camera (rounding only): the extractor's systematic errors alone")
    parser.add_argument("--rounded", action="store_true",
                        help="the shells' contact curves rounded as their shape is (capsule-fit's second extraction)")
    parser.add_argument("--timeout", type=float, default=5.0, help="seconds before an extraction counts as failed")
    args = parser.parse_args(argv)
    both, every = list(SHAPES), (list(EDGES), list(PSFS))
    if args.full:
        cases = [(both, int(radius), *every) for radius in args.radii.split(",")]
    elif args.quick:
        cases = [(both, 150, *every)]
    else:
        gaussian = (list(EDGES), ["gauss1.5"])
        cases = [(["shell"], 60, *gaussian), (both, 150, *every), (["shell"], 400, *gaussian)]
    # 16 bits: without noise to dither them, 8-bit rounding errors repeat along a straight interface line
    # and put its centre up to ~0.05 px off (shell, R0 = 60 px), which no noisy camera does
    camera = dict(bits=16) if args.noiseless else CAMERA
    start = time.perf_counter()
    solutions = {name: truth_solution(parameters) for name, parameters in SHAPES.items()}
    print(f"extractor at commit {extractor_version()}")
    print(f"contact curves: {'rounded as each shell is' if args.rounded else 'kinked'}")
    print(f"camera: {camera}; targets: RMS <= {TARGETS['rms']} px, |bias| <= {TARGETS['bias']} px, "
          f"<= {TARGETS['bias_interface']} px within {NEAR_INTERFACE:.0f} px of the interface, "
          f"R0/heights/contact radius within {100 * TARGETS['relative']:.1f} %\n"
          "distances: extracted outline points from the truth polygon, px, + outward; times: render + extract, s\n")
    extract = Extractor(args.timeout)
    try:
        rows = run_grid(extract, solutions, cases, camera, args.rounded)
        summary(rows)
        profile_table(rows)
        if not args.quick:
            summary(run_variants(extract, solutions["shell"], 150, camera), keys=())
    finally:
        extract.close()
    print(f"\ntotal {time.perf_counter() - start:.0f} s; extractor at commit {extractor_version()}")


if __name__ == "__main__":
    main()
