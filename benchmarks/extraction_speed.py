"""Time the contour extraction of a 1-megapixel image (1200 x 834 px, R0 = 150 px).

Usage: python benchmarks/extraction_speed.py [repeats]
Prints the best and median wall-clock time of `extract_contour` (the first,
untimed call compiles and loads everything).
"""

import statistics
import sys
import time

from capsule_elastometry.contour import extract_contour
from capsule_elastometry.shape.parameters import ShapeParameters
from capsule_elastometry.imaging.rendering import Appearance, ImageGeometry, render_shape
from capsule_elastometry.shape.solver import solve_shape


def main(repeats=5):
    solution = solve_shape(ShapeParameters(model="shell", sigma=0.5, surface_tension=0.1, young_modulus=1.0,
                                           bending_modulus=1e-3))
    geometry = ImageGeometry(rest_radius=150.0, width=1200, height=834)
    image = render_shape(solution, geometry, Appearance(kind="rim", specks=10, illumination=0.2)).image
    extract_contour(image)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        result = extract_contour(image)
        times.append(time.perf_counter() - start)
    assert result.success, result.message
    print(f"extract_contour on {image.shape[1]} x {image.shape[0]} px ({image.size / 1e6:.2f} MP): "
          f"best {min(times):.3f} s, median {statistics.median(times):.3f} s over {repeats} runs")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 5)
