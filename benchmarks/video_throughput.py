"""Throughput of capsule-fit on a video of 1-megapixel frames, printed; not a test (issue 14: 1,000 frames
in <= 5 min on 2 cores, gamma given).

    python benchmarks/video_throughput.py [FRAMES [DISTINCT]]

Renders DISTINCT frames (default 20) of one shell, 1000 x 1000 px with R0 = 300 px
and a different noise seed each, writes FRAMES frames (default 200) cycling
through them into an MJPEG AVI, then times

    capsule-fit VIDEO --sigma 0.5 --gamma 0.1 --jobs 2 --hdf5 STORE -q

once on the first frame alone (the start: imports, cache loading, the pool)
and once on all FRAMES. It prints frames per second, the cost per frame beyond
the start, and the time for 1,000 frames (measured when FRAMES = 1000, else
the start plus 1,000 times the cost per frame).
"""

import os
import subprocess
import sys
import tempfile
import time

FRAMES = int(sys.argv[1]) if len(sys.argv) > 1 else 200
DISTINCT = int(sys.argv[2]) if len(sys.argv) > 2 else 20


def write_video(path, frames, distinct):
    import cv2

    from capsule_elastometry.imaging.rendering import Appearance, ImageGeometry, render_shape
    from capsule_elastometry.shape import ShapeParameters, solve_shape

    solution = solve_shape(ShapeParameters("shell", 0.5, surface_tension=0.1, young_modulus=1.0,
                                           bending_modulus=1e-3))
    geometry = ImageGeometry(rest_radius=300.0, width=1000, height=1000)
    images = [render_shape(solution, geometry, Appearance(noise=0.01, seed=seed, oversampling=2)).image
              for seed in range(min(distinct, frames))]
    writer = cv2.VideoWriter(path, cv2.VideoWriter_fourcc(*"MJPG"), 25.0, (1000, 1000), isColor=False)
    for index in range(frames):
        writer.write(images[index % len(images)])
    writer.release()


def timed_fit(video, store, frames=None):
    command = ["capsule-fit", video, "--sigma", "0.5", "--gamma", "0.1", "--jobs", "2", "--hdf5", store, "-q"]
    if frames is not None:
        command += ["--frames", frames]
    start = time.perf_counter()
    # in its own interpreter: the start is the cold one, not a resident server's (cli/resident.py)
    subprocess.run(command, check=True, env=dict(os.environ, CAPSULE_ELASTOMETRY_SERVER="0"))
    return time.perf_counter() - start


def main():
    with tempfile.TemporaryDirectory() as folder:
        video = os.path.join(folder, "run.avi")
        start = time.perf_counter()
        write_video(video, FRAMES, DISTINCT)
        print(f"rendered {min(DISTINCT, FRAMES)} distinct frames of 1000 x 1000 px, wrote {FRAMES} "
              f"in {time.perf_counter() - start:.1f} s")
        startup = timed_fit(video, os.path.join(folder, "one.h5"), "0:1")
        elapsed = timed_fit(video, os.path.join(folder, "all.h5"))
        per_frame = (elapsed - startup) / max(FRAMES - 1, 1)
        thousand = elapsed if FRAMES == 1000 else startup + 999 * per_frame
        print(f"one frame: {startup:.1f} s (the start); {FRAMES} frames: {elapsed:.1f} s, {FRAMES / elapsed:.2f} frames/s, "
              f"{per_frame:.3f} s per further frame")
        print(f"1,000 frames: {thousand / 60:.1f} min ({'measured' if FRAMES == 1000 else 'projected'}; "
              f"target <= 5 min on 2 cores)")


if __name__ == "__main__":
    main()
