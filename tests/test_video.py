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
