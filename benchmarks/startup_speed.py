"""How fast the commands start and answer, printed; not a test (issue 14's targets beside each).

    python benchmarks/startup_speed.py

Each command runs as from the shell (a fresh interpreter per run, through its
console script), after a first run has filled numba's cache; the median of the
runs is printed next to its target:
- ``--help`` of the three commands (0.3 s);
- ``capsule-fit`` of one shipped sample, gamma given, end to end (1.0 s);
- the imports that fit needs, without fitting (0.3 s);
- ``capsule-solve`` of one shell (0.5 s).
"""

import os
import shutil
import statistics
import subprocess
import sys
import time

SAMPLE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "sample_contours", "shell_clean.png")
IMPORTS = ("import capsule_elastometry.fitting.pipeline as p, capsule_elastometry.fitting.shape_fit, "
           "capsule_elastometry.contour.extract, capsule_elastometry.shape.solver")
CASES = (
    ("capsule-fit --help", ["capsule-fit", "--help"], 0.3, 15),
    ("capsule-solve --help", ["capsule-solve", "--help"], 0.3, 15),
    ("capsule-study --help", ["capsule-study", "--help"], 0.3, 15),
    ("capsule-fit one image (gamma given)", ["capsule-fit", SAMPLE, "--sigma", "0.05", "--gamma", "0.01", "-q"], 1.0, 5),
    ("imports of a fit", [sys.executable, "-c", IMPORTS], 0.3, 5),
    ("capsule-solve one shell", ["capsule-solve", "--model", "shell", "--sigma", "0.5", "--gamma", "0.1", "--young", "1",
                                 "--bending", "1e-3", "-q"], 0.5, 5),
)


def median_seconds(command, runs) -> float:
    subprocess.run(command, capture_output=True, cwd=os.path.dirname(SAMPLE))  # warm numba's and the table's caches
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        subprocess.run(command, capture_output=True, cwd=os.path.dirname(SAMPLE))
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main():
    for label, command, target, runs in CASES:
        if shutil.which(command[0]) is None:
            print(f"{label}: {command[0]} not installed (pip install .)")
            continue
        print(f"{label:<38s} median {median_seconds(command, runs):.3f} s over {runs} runs (target <= {target} s)")


if __name__ == "__main__":
    main()
