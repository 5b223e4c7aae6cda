"""Throughput of capsule-fit on a video of 1-megapixel frames, printed; not a test (issue 14: 1,000 frames
in <= 5 min on 2 cores, gamma given).

    python benchmarks/video_throughput.py [FRAMES]

Renders FRAMES frames (default 40) of one shell, 1000 x 1000 px with R0 = 300 px and a
different noise seed each, into an MJPEG AVI, then times

    capsule-fit VIDEO --sigma 0.5 --gamma 0.1 --jobs 2 --hdf5 STORE -q

and prints frames per second and the time that rate gives for 1,000 frames.
"""

import os
import subprocess
import sys
import tempfile
import time

FRAMES = int(sys.argv[1]) if len(sys.argv) > 1 else 40


def write_video(path, frames):
    import cv2

    from capsule_elastometry.imaging.rendering import Appearance, ImageGeometry, render_shape
    from capsule_elastometry.shape import ShapeParameters, solve_shape

    solution = solve_shape(ShapeParameters("shell", 0.5, surface_tension=0.1, young_modulus=1.0,
                                           bending_modulus=1e-3))
    geometry = ImageGeometry(rest_radius=300.0, width=1000, height=1000)
    writer = cv2.VideoWriter(path, cv2.VideoWriter_fourcc(*"MJPG"), 25.0, (1000, 1000), isColor=False)
    for seed in range(frames):
        writer.write(render_shape(solution, geometry, Appearance(noise=0.01, seed=seed, oversampling=2)).image)
    writer.release()


def main():
    with tempfile.TemporaryDirectory() as folder:
        video, store = os.path.join(folder, "run.avi"), os.path.join(folder, "run.h5")
        start = time.perf_counter()
        write_video(video, FRAMES)
        print(f"rendered {FRAMES} frames of 1000 x 1000 px in {time.perf_counter() - start:.1f} s")
        start = time.perf_counter()
        subprocess.run(["capsule-fit", video, "--sigma", "0.5", "--gamma", "0.1", "--jobs", "2", "--hdf5", store, "-q"],
                       check=True)
        elapsed = time.perf_counter() - start
        print(f"fitted {FRAMES} frames in {elapsed:.1f} s: {FRAMES / elapsed:.2f} frames/s, "
              f"{1000 * elapsed / FRAMES / 60:.1f} min for 1,000 frames (target <= 5 min on 2 cores)")


if __name__ == "__main__":
    main()
