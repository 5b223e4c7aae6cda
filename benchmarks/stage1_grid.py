"""Stage 1 against the truth over the parameter space, printed; not a test (issue 11, part 5).

    python benchmarks/stage1_grid.py [--points N] [--images]

The points are those of benchmarks/fit_grid.py (a fixed Latin hypercube of shells
and membranes over sigma/Y_2D in [0.05, 2], gamma/Y_2D in {0} and [0.01, 10],
E_B/(Y_2D R0^2) in [1e-4, 0.1]; default 120 points) and the corners and middle
points of tests/test_stage1_truth.py (`stage1_trials.POINTS`). Each is solved at
Y_2D = 1 and stage 1 (`estimate_moduli`, gamma given) is run on the solver's own
geometry; with ``--images`` also on the extraction from an image of the independent
microscope model (R0 = 150 px, dark edge, Gaussian PSF of sd 1 px, read noise 2 grey
levels; ~1 s a point). Per point it prints the relative
errors of Y_2D (solver table and cap theory), of E_B/(Y_2D R0^2) at stage 1's Y_2D
(solver table or eq. EBkappa1, and with the paper's prefactor 40.9), of the
thickness H of eq. eb and, with the true H given, of Y_2D and E_B (eq. EBkappa);
then, per regime, the smallest and largest error of each, as the markdown table of
docs/fit_statistics.md, section 10 (rounded outward to the printed digits).
"""

import argparse
import math
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:0] = [HERE, os.path.join(HERE, "..", "tests")]

from fit_grid import design  # noqa: E402
from stage1_trials import (IMAGE_ROWS, POINTS, QUANTITIES, ROWS, exact_geometry, image_geometry,  # noqa: E402
                           image_regime, regime, solve, stage1_errors)

from capsule_elastometry.fitting.solver_table import solver_table  # noqa: E402

LABELS = {"young_table": "Y table", "young_cap": "Y cap", "bending": "E_B", "bending_paper": "E_B 40.9",
          "thickness": "H", "young_given_thickness": "Y, E_B given H", "bending_given_thickness": "E_B given H"}


def describe(point, errors, source):
    model, sigma, gamma, bending = point
    values = " ".join(f"{LABELS[name]} {errors[name]:+.2%}" for name in QUANTITIES if math.isfinite(errors[name]))
    return f"{model:8s} s/Y {sigma:6.3f} g/Y {gamma:7.3f} b {bending:8.1e} {source:5s} {values}  [{errors['method']}]"


def extremes(rows):
    """{regime: [points, {quantity: (smallest, largest) relative error}]} over ``rows`` of (regime, errors)."""
    table = {}
    for name, errors in rows:
        count, columns = table.setdefault(name, [0, {}])
        table[name][0] = count + 1
        for name in QUANTITIES:
            if math.isfinite(errors[name]):
                low, high = columns.get(name, (math.inf, -math.inf))
                columns[name] = (min(low, errors[name]), max(high, errors[name]))
    return table


def outward(low, high):
    """'low to high' in per cent, rounded outward: one decimal below 10%, whole per cent above."""
    def digits(value):
        return 1 if abs(value) < 0.1 else 0

    lo, hi = (round(math.floor(low * 10**(2 + digits(low))) / 10**digits(low), 1),
              round(math.ceil(high * 10**(2 + digits(high))) / 10**digits(high), 1))
    return f"{lo:+.{digits(low)}f} to {hi:+.{digits(high)}f}"


def markdown(rows, order):
    columns = [name for name in QUANTITIES if name != "bending_given_thickness"]
    lines = ["| regime | points | " + " | ".join(LABELS[name] for name in columns) + " |",
             "|---|---|" + "---|" * len(columns)]
    table = extremes(rows)
    for name in (row for row in order if row in table):
        count, ranges = table[name]
        cells = [outward(*ranges[q]) if q in ranges else "-" for q in columns]
        lines.append(f"| {name} | {count} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=120)
    parser.add_argument("--images", action="store_true", help="also from microscope-model images (slow)")
    arguments = parser.parse_args()
    table = solver_table()
    exact, extracted = [], []
    # the image seeds: the design's index, and for `POINTS` the one tests/test_stage1_truth.py uses
    points = [(p["index"], (p["model"], p["sigma"], p["gamma"], p["bending"])) for p in design(arguments.points)]
    for index, point in points + list(enumerate(POINTS)):
        solution = solve(point)
        if not solution.success:
            print(f"{point}: no forward solution ({solution.message})")
            continue
        errors = stage1_errors(exact_geometry(solution), point, table)
        exact.append((regime(point, errors), errors))
        print(describe(point, errors, "exact"), flush=True)
        if arguments.images:
            contour = image_geometry(solution, seed=index)
            if contour.success:
                errors = stage1_errors(contour, point, table)
                extracted.append((image_regime(point, errors, solution), errors))
                print(describe(point, errors, "image"), flush=True)
            else:
                print(f"{'':56s} image: extraction failed ({contour.message})")
    print("\nexact geometry, relative error in per cent (with H given, Y_2D = 12 (1 - nu^2) E_B / H^2: equal errors)")
    print(markdown(exact, ROWS))
    if extracted:
        print("\nextracted from microscope-model images, relative error in per cent")
        print(markdown(extracted, IMAGE_ROWS))


if __name__ == "__main__":
    main()
