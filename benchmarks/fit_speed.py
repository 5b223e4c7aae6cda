"""Time `capsule-fit` end to end: one image, and a batch of 20 frames with 1 and 2 worker processes.

Usage: python benchmarks/fit_speed.py [repeats]

* cold start: a fresh interpreter importing the package and fitting one image
  (numba cache load, solver-table load; the one-off numba compile of a new
  install is not included once the cache exists);
* one image after warm-up: `run_task` on a rendered 640 x 400 px shell frame
  (load the PNG, extract, stage-1 estimates, fit Y_2D and E_B with gamma given),
  and the same with gamma free (three moduli);
* a batch of 20 frames (different noise seeds), serially (`run_batch`) and on a
  fresh 2-process pool (`run_parallel`, what `--jobs 2` runs; its start-up counted).
"""

import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from capsule_elastometry.fitting.batch import run_batch, run_parallel
from capsule_elastometry.fitting.pipeline import FitTask, run_task
from capsule_elastometry.shape.parameters import ShapeParameters
from capsule_elastometry.imaging.rendering import Appearance, ImageGeometry, render_shape, write_image
from capsule_elastometry.shape.solver import solve_shape

SIGMA, GAMMA = 0.05, 0.01  # N/m; Y_2D = 0.1 N/m, so sigma/Y = 0.5 and gamma/Y = 0.1


def _frames(folder, count):
    solution = solve_shape(ShapeParameters(model="shell", sigma=0.5, surface_tension=0.1, young_modulus=1.0,
                                           bending_modulus=1e-3))
    geometry = ImageGeometry(rest_radius=150.0, width=640, height=400)
    paths = []
    for seed in range(count):
        path = Path(folder) / f"frame{seed:03d}.png"
        write_image(path, render_shape(solution, geometry, Appearance(blur=1.5, noise=0.02, seed=seed)).image)
        paths.append(str(path))
    return paths


def _timed(function, repeats):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        result = function()
        times.append(time.perf_counter() - start)
    return result, times


def _cold_start(path):
    code = ("import time; t = time.perf_counter(); from capsule_elastometry.fitting.pipeline import FitTask, run_task; "
            f"r = run_task(FitTask({path!r}, {SIGMA}, gamma={GAMMA})); print(time.perf_counter() - t, r.status)")
    output = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    return float(output.split()[0])


def main(repeats=5):
    with tempfile.TemporaryDirectory() as folder:
        paths = _frames(folder, 20)
        print(f"cold start (fresh interpreter: imports, caches, one fit): {_cold_start(paths[0]):.2f} s")
        for label, gamma in (("gamma given (Y_2D, E_B free)", GAMMA), ("gamma free (Y_2D, E_B, gamma)", None)):
            task = FitTask(paths[0], SIGMA, gamma=gamma, model="shell")
            run_task(task)  # warm-up
            result, times = _timed(lambda: run_task(task), repeats)
            assert result.status == "ok", result.message
            print(f"one image end to end, {label}: best {min(times):.2f} s, median {statistics.median(times):.2f} s "
                  f"({result.record['fit']['iterations']} evaluations)")
        tasks = [FitTask(path, SIGMA, gamma=GAMMA, model="shell") for path in paths]
        start = time.perf_counter()
        serial = run_batch(tasks)
        serial_time = time.perf_counter() - start
        start = time.perf_counter()
        parallel = run_parallel(tasks, 2)
        parallel_time = time.perf_counter() - start
        assert all(r.status == "ok" for r in serial + parallel)
        same = all(a.record == b.record for a, b in zip(serial, parallel))
        print(f"batch of 20: --jobs 1 {serial_time:.1f} s, --jobs 2 {parallel_time:.1f} s, "
              f"speed-up {serial_time / parallel_time:.2f}x; records identical: {same}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 5)
