"""`capsule-fit` on the inputs the README names (issue 11, part 7): TIFF (8 and 16 bit) and JPEG files, a glob
pattern, the input hash and a resume after an input changed, and joint fits by --joint, also with --thickness."""

import hashlib
import json
import math
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest
from click.testing import CliRunner
from counting import Counting

from capsule_elastometry.cli.fit import main
from capsule_elastometry.fitting import batch
from capsule_elastometry.fitting.fit_store import read_fit_store
from capsule_elastometry.imaging.rendering import Appearance, ImageGeometry, render_shape, write_image
from capsule_elastometry.shape.parameters import ShapeParameters
from capsule_elastometry.shape.solver import solve_shape

SAMPLES = Path(__file__).resolve().parent.parent / "sample_contours"
SAMPLE = SAMPLES / "shell_clean.png"
TRUTH = json.loads((SAMPLES / "shell_clean.json").read_text())["physical"]
SIGMA, GAMMA = str(TRUTH["sigma_N_per_m"]), str(TRUTH["gamma_N_per_m"])


def run(*args):
    result = CliRunner().invoke(main, [str(a) for a in args])
    assert "Traceback" not in result.output
    return result


def fit_record(path, tmp_path, *extra):
    out = tmp_path / f"{Path(path).name}.json"
    result = run(path, "--sigma", SIGMA, "--gamma", GAMMA, "--json", out, "-q", *extra)
    assert result.exit_code == 0, result.output
    return json.loads(out.read_text())


@pytest.fixture(scope="module")
def png_record(tmp_path_factory):
    return fit_record(SAMPLE, tmp_path_factory.mktemp("png"))


def test_tiff_8_bit_gives_the_png_result_exactly(png_record, tmp_path):
    path = tmp_path / "shell.tif"
    cv2.imwrite(str(path), cv2.imread(str(SAMPLE), cv2.IMREAD_UNCHANGED))
    record = fit_record(path, tmp_path)
    assert record["young_modulus"] == png_record["young_modulus"]  # the same pixels
    assert record["reduced_bending"] == png_record["reduced_bending"]


def test_tiff_16_bit_gives_the_png_result_to_rounding(png_record, tmp_path):
    # the same image times 257 (0..255 -> 0..65535): the normalised image is the same up to rounding, so the
    # fits agree far inside their standard errors. Both end where ftol stops the least squares (the cost's relative
    # change below 1e-10), which leaves the end points ~1e-5 of a standard error apart (2e-8 relative in E_B, 2e-5
    # of its standard error, measured), depending on the path: 1e-3 of a standard error is rounding, not a result
    path = tmp_path / "shell16.tif"
    cv2.imwrite(str(path), cv2.imread(str(SAMPLE), cv2.IMREAD_UNCHANGED).astype(np.uint16) * 257)
    record = fit_record(path, tmp_path)
    for key in ("young_modulus", "reduced_bending"):
        assert abs(record[key]["value"] - png_record[key]["value"]) < 1e-3 * png_record[key]["stderr"]


def test_jpeg_gives_the_truth_within_its_errors(tmp_path):
    # JPEG at quality 95 moves the edge by its block artefacts: the result must stay within 3 of its
    # standard errors of the truth (0.3% two-sided miss rate for a correct error bar)
    path = tmp_path / "shell.jpg"
    cv2.imwrite(str(path), cv2.imread(str(SAMPLE), cv2.IMREAD_UNCHANGED), [cv2.IMWRITE_JPEG_QUALITY, 95])
    record = fit_record(path, tmp_path)
    young = record["young_modulus"]
    assert abs(young["value"] - TRUTH["young_2d_N_per_m"]) < 3 * young["stderr"]


def test_a_glob_pattern_fits_the_matching_files_in_sorted_order(tmp_path):
    for name in ("b.png", "a.png"):
        shutil.copyfile(SAMPLE, tmp_path / name)
    (tmp_path / "notes.txt").write_text("not an image")
    out = tmp_path / "glob.json"
    result = run(tmp_path / "*.png", "--stage", "contour", "--json", out, "-q")
    assert result.exit_code == 0, result.output
    assert [r["source"] for r in json.loads(out.read_text())] == [str(tmp_path / "a.png"), str(tmp_path / "b.png")]


def test_input_hash_and_resume_after_an_input_changed(tmp_path, monkeypatch):
    first, second = tmp_path / "first.png", tmp_path / "second.png"
    shutil.copyfile(SAMPLE, first)
    shutil.copyfile(SAMPLE, second)
    store, out = tmp_path / "store.h5", tmp_path / "out.json"
    counter = Counting(batch.run_task)
    monkeypatch.setattr(batch, "run_task", counter)
    common = ("--stage", "contour", "--hdf5", store, "--jobs", 1, "-q")
    assert run(first, second, *common).exit_code == 0
    entries = read_fit_store(store)["entries"]
    for entry, path in zip(entries, (first, second)):
        assert entry["record"]["input_sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()

    # the second image changes (one pixel): a resumed run fits it again and keeps the first
    image = cv2.imread(str(second), cv2.IMREAD_UNCHANGED)
    image[0, 0] = 255 - image[0, 0]
    write_image(second, image)
    counter.paths.clear()
    assert run(first, second, *common, "--resume", "--json", out).exit_code == 0
    assert counter.paths == [str(second)]
    records = json.loads(out.read_text())
    assert records[0] == entries[0]["record"]
    assert records[1]["input_sha256"] == hashlib.sha256(second.read_bytes()).hexdigest()
    assert records[1]["input_sha256"] != entries[1]["record"]["input_sha256"]


@pytest.fixture(scope="module")
def same_sigma_images(tmp_path_factory):
    """Two noisy renderings of one shell at one sigma (different noise seeds)."""
    folder = tmp_path_factory.mktemp("joint")
    solution = solve_shape(ShapeParameters(model="shell", sigma=0.5, surface_tension=0.1, young_modulus=1.0,
                                           bending_modulus=1e-3))
    paths = []
    for seed in (21, 22):
        path = folder / f"seed{seed}.png"
        write_image(path, render_shape(solution, ImageGeometry(rest_radius=120.0, width=460, height=300),
                                       Appearance(noise=0.02, seed=seed)).image)
        paths.append(path)
    return folder, paths


def test_joint_flag_fits_images_at_one_sigma_jointly(same_sigma_images):
    # the joint Y_2D is a weighted mean of the two images' information: it must lie within 3 joint
    # standard errors of the truth, and its error must be below either image's alone
    folder, paths = same_sigma_images
    out = folder / "joint.json"
    result = run(*paths, "--sigma", "0.5", "--gamma", "0.1", "--joint", "--json", out, "-q")
    assert result.exit_code == 0, result.output
    *images, joint = json.loads(out.read_text())
    assert joint["kind"] == "joint" and joint["sources"] == [str(p) for p in paths]
    young = joint["young_modulus"]
    assert abs(young["value"] - 1.0) < 3 * young["stderr"]
    assert young["stderr"] < min(image["young_modulus"]["stderr"] for image in images)


def test_joint_fit_with_a_thickness_fixes_the_bending_modulus(same_sigma_images):
    folder, paths = same_sigma_images
    out = folder / "joint_thickness.json"
    thickness = 4.0  # px, no pixel size: E_B/(Y_2D R0^2) = H^2 / (12 (1 - nu^2) R0^2)
    result = run(*paths, "--sigma", "0.5", "--gamma", "0.1", "--joint", "--thickness", thickness, "--json", out, "-q")
    assert result.exit_code == 0, result.output
    *images, joint = json.loads(out.read_text())
    bending = joint["reduced_bending"]
    assert bending["fitted"] is False and bending["method"] == "given thickness"
    # the thickness is converted with the first image's extracted R0, which differs from its fitted R0 by
    # ~0.1% (b ~ R0^-2): 0.5%
    radius = images[0]["rest_radius"]["value"]
    assert bending["value"] == pytest.approx(thickness**2 / (12 * (1 - 0.25) * radius**2), rel=5e-3)
    assert math.isfinite(joint["young_modulus"]["value"]) and joint["young_modulus"]["stderr"] > 0
