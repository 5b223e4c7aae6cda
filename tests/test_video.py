"""Video files as input: one task per selected frame, each frame read alone, with its index and time stamp.

The video is written here with OpenCV's own MJPEG encoder from rendered frames of one capsule
(four noise seeds), so the truth is known: Y_2D = 1 (sigma, gamma in units of Y_2D). JPEG
compression at OpenCV's default quality moves the outline by ~0.01 px, within the 1% asked.
"""

import json

import cv2
import numpy as np
import pytest
from click.testing import CliRunner

from capsule_elastometry.cli.fit import main
from capsule_elastometry.fitting.fit_store import read_fit_store
from capsule_elastometry.imaging.rendering import Appearance, ImageGeometry, render_shape
from capsule_elastometry.shape import ShapeParameters, solve_shape

RATE = 25.0


@pytest.fixture(scope="module")
def video(tmp_path_factory):
    solution = solve_shape(ShapeParameters("shell", 0.5, surface_tension=0.1, young_modulus=1.0,
                                           bending_modulus=1e-3))
    geometry = ImageGeometry(rest_radius=100.0, width=400, height=240)
    path = tmp_path_factory.mktemp("video") / "capsule.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), RATE, (400, 240), isColor=False)
    assert writer.isOpened()
    for seed in range(4):
        writer.write(render_shape(solution, geometry, Appearance(noise=0.01, seed=seed)).image)
    writer.release()
    return path


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def test_selected_frames_are_fitted_with_their_index_and_time(video, tmp_path):
    out = tmp_path / "fits.json"
    result = run(video, "--sigma", 0.5, "--gamma", 0.1, "--frames", "1:4:2", "--json", out)
    assert result.exit_code == 0, result.output
    records = json.loads(out.read_text())
    assert [r["frame"] for r in records] == [1, 3]
    assert [r["time_s"] for r in records] == pytest.approx([1 / RATE, 3 / RATE])
    for record in records:
        assert record["converged"] and record["young_modulus"]["value"] == pytest.approx(1.0, rel=0.01)
    assert records[0]["input_sha256"] != records[1]["input_sha256"]  # each frame hashed by its own pixels
    assert "capsule.avi frame 1:" in result.output


def test_a_video_batch_resumes_frame_by_frame(video, tmp_path, monkeypatch):
    from capsule_elastometry.fitting import batch

    store = tmp_path / "fits.h5"
    first = run(video, "--sigma", 0.5, "--gamma", 0.1, "--frames", ":2", "--hdf5", store, "-q")
    assert first.exit_code == 0, first.output
    fitted, original = [], batch.run_task
    monkeypatch.setattr(batch, "run_task", lambda task: fitted.append(task.frame) or original(task))
    again = run(video, "--sigma", 0.5, "--gamma", 0.1, "--hdf5", store, "--resume", "-q")
    assert again.exit_code == 0, again.output
    assert fitted == [2, 3]  # frames 0 and 1 came from the store
    entries = read_fit_store(store)["entries"]
    assert sorted(entry["record"]["frame"] for entry in entries) == [0, 1, 2, 3]


@pytest.mark.parametrize("arguments, message", [
    (["--frames", "1:x"], "START:STOP:STEP"),
    (["--frames", "0:4:0"], "STEP must be a positive"),
    (["--frames", "9:12"], "selects none of its 4 frames"),
])
def test_bad_frame_selections_are_one_line_errors(video, arguments, message):
    result = run(video, "--sigma", 0.5, *arguments)
    assert result.exit_code == 2 and message in result.stderr, result.output
    assert len(result.stderr.strip().splitlines()) == 1


def test_frames_without_a_video_is_an_error(tmp_path):
    image = tmp_path / "image.png"
    cv2.imwrite(str(image), (255 * np.eye(8)).astype("uint8"))
    result = run(image, "--sigma", 0.5, "--frames", "0:1")
    assert result.exit_code == 2 and "video inputs" in result.stderr


def _decoded_in_order(path):
    """Every frame of ``path`` by one plain sequential read: the reference, independent of `read_frame`."""
    capture = cv2.VideoCapture(str(path))
    frames = []
    while True:
        ok, frame = capture.read()
        if not ok:
            break
        frames.append(frame)
    capture.release()
    return frames


def test_frames_read_on_or_by_seeking_are_the_decoded_frames(tmp_path):
    """Distinct frames (a moving bright square) in an order that reads on, skips, rewinds and repeats.

    The kept reader must return exactly what a plain sequential decode returns, so the
    comparison is bitwise.
    """
    from capsule_elastometry.contour import video

    path = tmp_path / "moving.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), RATE, (64, 48), isColor=False)
    for index in range(24):
        frame = np.full((48, 64), 40, np.uint8)
        frame[10:20, 2 * index:2 * index + 10] = 220
        writer.write(frame)
    writer.release()
    reference = _decoded_in_order(path)
    assert len(reference) == 24
    order = [0, 1, 3, 4, 4 + video.READ_ON_REACH, 23, 2, 2, 0, 12]
    for index in order:
        frame, time_s = video.read_frame(path, index)
        assert np.array_equal(frame, reference[index]), index
        assert time_s == pytest.approx(index / RATE)


def test_a_rewritten_video_is_reopened(tmp_path):
    """The reader kept open must not serve the frames of a file replaced under the same name."""
    from capsule_elastometry.contour import video

    path = tmp_path / "clip.avi"
    for level, count in ((60, 5), (200, 7)):
        writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), RATE, (32, 32), isColor=False)
        for _ in range(count):
            writer.write(np.full((32, 32), level, np.uint8))
        writer.release()
        frame, _ = video.read_frame(path, 4)
        assert abs(float(frame.mean()) - level) < 3  # MJPEG of a flat frame is within a few grey levels
    with pytest.raises(video.ImageError, match="frames 0 to 6"):
        video.read_frame(path, 7)


def _read_in_child(path, queue):
    from capsule_elastometry.contour import video

    queue.put(float(video.read_frame(path, 3)[0].mean()))


def test_a_forked_child_reads_a_video_its_parent_has_open(video):
    """A reader inherited through fork must be left alone: releasing it waits for decoder threads
    that the fork did not copy, and the child hangs (which the timeout turns into a failure)."""
    import multiprocessing

    from capsule_elastometry.contour import video as videos

    expected = float(videos.read_frame(video, 3)[0].mean())  # the parent's reader is now open
    context = multiprocessing.get_context("fork")
    queue = context.Queue()
    child = context.Process(target=_read_in_child, args=(video, queue))
    child.start()
    child.join(timeout=60)
    if child.is_alive():
        child.kill()
        pytest.fail("the forked child hung reading the video")
    assert child.exitcode == 0 and queue.get(timeout=5) == expected
