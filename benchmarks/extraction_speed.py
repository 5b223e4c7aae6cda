"""Time the contour extraction of a 1-megapixel and a 12-megapixel image (issue 10: <= 0.3 s and <= 2 s).

Usage: python benchmarks/extraction_speed.py [repeats]

Prints the best and median wall-clock time of `extract_contour` on

- a 1200 x 834 px image (1 MP, R0 = 150 px, rim mode, ten specks, a 20%
  illumination gradient) from the project's renderer, and
- a 4000 x 3000 px image (12 MP, R0 = 600 px, an exponential rim, read noise 3)
  from the independent microscope model (tests/independent/microscope.py; the
  project's renderer needs more memory than a laptop has at that size).

The first, untimed call compiles and loads everything. BLAS is held to one
thread, as in a batch (a matrix product with two threads on a busy machine is
slower than with one). The kernel's transparent-huge-page settings are printed
first: the extraction switches numpy's huge-page advice off while it runs
(`contour/_huge_pages.py`), and with ``defrag`` at ``madvise`` that is what
keeps 12 MP frames from stalling in memory compaction.
"""

import os
import statistics
import sys
import time

from threadpoolctl import threadpool_limits

from capsule_elastometry.contour import extract_contour
from capsule_elastometry.imaging.rendering import Appearance, ImageGeometry, render_shape
from capsule_elastometry.shape.parameters import ShapeParameters
from capsule_elastometry.shape.solver import solve_shape

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "tests"))


def images(solution):
    """(label, image) of the two sizes."""
    from independent.microscope import microscope_image

    small = render_shape(solution, ImageGeometry(rest_radius=150.0, width=1200, height=834),
                         Appearance(kind="rim", specks=10, illumination=0.2)).image
    contour = solution.contour
    large, _ = microscope_image(contour.r, contour.z, outline_psi=contour.psi, rest_radius_px=600.0,
                                size=(4000, 3000), edge="rim", camera=dict(bits=8, read_noise=3.0), seed=1)
    return (("1 MP, target 0.3 s", small), ("12 MP, target 2 s", large))


def timed(image, repeats):
    extract_contour(image)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        result = extract_contour(image)
        times.append(time.perf_counter() - start)
    assert result.success, result.message
    return min(times), statistics.median(times)


def huge_page_settings():
    """The kernel's transparent-huge-page settings ('enabled', 'defrag'), the chosen value of each, or 'unknown'."""
    settings = []
    for name in ("enabled", "defrag"):
        try:
            with open(f"/sys/kernel/mm/transparent_hugepage/{name}") as file:
                text = file.read()
            chosen = text[text.index("[") + 1:text.index("]")]
        except (OSError, ValueError):
            chosen = "unknown"
        settings.append(f"{name} {chosen}")
    return ", ".join(settings)


def main(repeats=5):
    print(f"transparent huge pages: {huge_page_settings()}")
    solution = solve_shape(ShapeParameters(model="shell", sigma=0.5, surface_tension=0.1, young_modulus=1.0,
                                           bending_modulus=1e-3))
    with threadpool_limits(1):
        for label, image in images(solution):
            best, median = timed(image, repeats)
            print(f"extract_contour on {image.shape[1]} x {image.shape[0]} px ({label}): "
                  f"best {best:.3f} s, median {median:.3f} s over {repeats} runs")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 5)
