"""Timings of the paper's studies on their full grids (issue 3), printed; not a test.

    python benchmarks/studies_speed.py [--jobs N]

For each study: the number of points, the wall time of `compute` run serially
and on a process pool of N workers (default 2, the pool started and warmed
beforehand), and the number of failed points. The numba cache load of the
first solve in this process is timed separately.
"""

import argparse
import time
from concurrent.futures import ProcessPoolExecutor

from capsule_elastometry import studies
from capsule_elastometry.shape.parameters import ShapeParameters
from capsule_elastometry.shape.solver import solve_shape


def warm_up() -> float:
    start = time.perf_counter()
    solve_shape(ShapeParameters("shell", 0.5, surface_tension=0.1, young_modulus=1.0, bending_modulus=1e-3))
    return time.perf_counter() - start


def timed(study, executor):
    start = time.perf_counter()
    result = study.compute(executor=executor)
    return time.perf_counter() - start, result


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=2)
    jobs = parser.parse_args().jobs
    print(f"first solve in this process (numba cache load or compile): {warm_up():.2f} s")
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        list(pool.map(warm_up_remote, range(jobs)))
        print(f"{'study':22s} {'points':>6s} {'serial':>9s} {f'{jobs} jobs':>9s} {'failed':>6s}")
        total_serial = total_parallel = 0.0
        for name in studies.STUDIES:
            study = studies.load_study(name)
            points = study.total_points(study.Config())
            serial, result = timed(study, None)
            parallel, _ = timed(study, pool)
            total_serial, total_parallel = total_serial + serial, total_parallel + parallel
            print(f"{name:22s} {points:6d} {serial:8.2f}s {parallel:8.2f}s {len(result.failures):6d}")
        print(f"{'all':22s} {'':6s} {total_serial:8.2f}s {total_parallel:8.2f}s")


def warm_up_remote(_):
    return warm_up()


if __name__ == "__main__":
    main()
