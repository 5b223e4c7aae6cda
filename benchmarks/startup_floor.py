"""What a fresh interpreter costs before the project does anything, printed; not a test (issue 14, part 3).

    python benchmarks/startup_floor.py [RUNS]

The one-fit target (1.0 s from the shell) and the one-solve target (0.5 s) include
the interpreter's start, numpy, numba and the first call of a numba kernel loaded
from its cache: that first call sets up numba's CPU target (its type registries and
numpy's ufuncs, and, through numba.np.arraymath, scipy.linalg). This prints the
median time of each step alone, each in a fresh interpreter, after a warm-up run
that fills the cache: a floor that no change inside the project can go below.
"""

import os
import statistics
import subprocess
import sys
import tempfile
import time

KERNEL = """
import numba, numpy
@numba.njit(cache=True)
def total(values):
    return values.sum()
total(numpy.ones(3))
"""
STEPS = (
    ("python -c pass", "pass"),
    ("import numpy", "import numpy"),
    ("import numba", "import numba"),
    ("one cached numba kernel, called", KERNEL),
    ("  + scipy.optimize, cv2, h5py, click", KERNEL + "import scipy.optimize, cv2, h5py, click"),
)


def median_seconds(code, folder, runs):
    path = os.path.join(folder, "step.py")
    with open(path, "w") as handle:
        handle.write(code)
    subprocess.run([sys.executable, path], check=True, capture_output=True)  # fills numba's cache
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        subprocess.run([sys.executable, path], check=True, capture_output=True)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main(runs=7):
    with tempfile.TemporaryDirectory() as folder:
        for label, code in STEPS:
            print(f"{label:<40s} median {median_seconds(code, folder, runs):.3f} s over {runs} runs")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 7)
