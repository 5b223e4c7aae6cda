"""`capsule-fit --stage full`: single fits, batches over processes, resume, joint fits, errors (CLI level).

Every expensive command runs once in a module-scoped fixture; several tests then check its output.
Truths come from the `sample_contours/*.json` files shipped next to the images.
"""

import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from counting import Counting

from capsule_elastometry.fitting import batch, report, shape_fit
from capsule_elastometry.fitting.fit_store import read_fit_store
from capsule_elastometry.shape.parameters import ShapeParameters
from capsule_elastometry.imaging.rendering import Appearance, ImageGeometry, render_shape, write_image
from capsule_elastometry.shape.solver import solve_shape
from capsule_elastometry.cli.common import not_converged
from capsule_elastometry.cli.fit import main

SAMPLES = Path(__file__).resolve().parent.parent / "sample_contours"
#: working directory of subprocesses: not the repository root, whose source tree would shadow the installed package
TESTS = Path(__file__).resolve().parent
NAMES = ("shell_clean", "shell_hard", "membrane_clean", "membrane_hard")
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
QUANTITY_KEYS = {"value", "stderr", "unit", "fitted"}


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def one_line_error(result, code, text):
    assert result.exit_code == code, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and text in lines[0], result.output
    assert "Traceback" not in result.output


def sample(name):
    return SAMPLES / f"{name}.png"


def truth(name):
    return json.loads((SAMPLES / f"{name}.json").read_text())


PHYSICAL = truth("shell_clean")["physical"]
SIGMA, GAMMA = PHYSICAL["sigma_N_per_m"], PHYSICAL["gamma_N_per_m"]
PIXEL = PHYSICAL["pixel_size_m"]


# ------------------------------------------------------------------------------ 1. one image, metric units


@pytest.fixture(scope="module")
def metric_fit(tmp_path_factory):
    folder = tmp_path_factory.mktemp("metric")
    out, plot, store = folder / "out.json", folder / "out.png", folder / "out.h5"
    result = run(sample("shell_clean"), "--sigma", SIGMA, "--gamma", GAMMA, "--pixel-size", repr(PIXEL),
                 "--json", out, "--plot", plot, "--hdf5", store)
    return result, out, plot, store


def test_single_fit_exit_and_terminal_table(metric_fit):
    result, *_ = metric_fit
    assert result.exit_code == 0, result.output
    assert "Traceback" not in result.output
    lines = {line.split()[0]: line for line in result.output.splitlines() if line.strip()}
    # the fitted moduli are shown with their errors and units; the given gamma with its unit and "(given)"
    assert "+-" in lines["Y_2D"] and lines["Y_2D"].rstrip().endswith("N/m"), lines["Y_2D"]
    assert "+-" in lines["E_B"] and lines["E_B"].rstrip().endswith("N m"), lines["E_B"]
    assert "N/m" in lines["gamma"] and "given" in lines["gamma"], lines["gamma"]


def test_single_fit_json_record(metric_fit):
    _, out, _, _ = metric_fit
    record = json.loads(out.read_text())
    assert isinstance(record, dict)
    for key in ("young_modulus", "reduced_bending", "bending_modulus", "surface_tension"):
        assert QUANTITY_KEYS <= set(record[key]), record[key]
    for key in ("rest_radius", "height", "contact_radius", "edge_curvature", "residual_rms_px", "converged",
                "message", "warnings", "model", "stage"):
        assert key in record, key
    assert record["converged"] is True and record["model"] == "shell" and record["stage"] == "full"
    assert record["units"] == "m"
    # 1% on Y_2D and 10% on E_B: the accuracy tests/test_shape_fit.py demands of the same fit on a clean
    # rendered shell (Y_2D is measured to ~1e-4 here; E_B, a small rim effect, to ~1%)
    assert record["young_modulus"]["value"] == pytest.approx(PHYSICAL["young_2d_N_per_m"], rel=0.01)
    assert record["young_modulus"]["unit"] == "N/m" and record["young_modulus"]["fitted"] is True
    assert record["bending_modulus"]["unit"] == "N m"
    assert record["bending_modulus"]["value"] == pytest.approx(PHYSICAL["bending_modulus_N_m"], rel=0.10)
    assert record["surface_tension"]["fitted"] is False
    assert record["surface_tension"]["value"] == pytest.approx(GAMMA, rel=1e-12)  # given, passed through
    # R0 is fitted from ~1000 edge points of a 150 px circle: 0.5% is ~0.75 px, far above its ~1e-3 px stderr
    assert record["rest_radius"]["unit"] == "m"
    assert record["rest_radius"]["value"] == pytest.approx(PHYSICAL["rest_radius_m"], rel=0.005)
    assert record["residual_rms_px"] < 0.5  # sub-pixel edges of a clean image


def test_single_fit_derived_values_follow_closed_forms(metric_fit):
    _, out, _, _ = metric_fit
    record = json.loads(out.read_text())
    young, bending = record["young_modulus"]["value"], record["bending_modulus"]["value"]
    radius = record["rest_radius"]["value"]
    poisson = PHYSICAL["poisson"]  # the CLI default 0.5, used by this run
    derived = record["derived"]
    thickness = math.sqrt(12 * (1 - poisson**2) * bending / young)
    # rel 1e-6: the same closed forms evaluated from the (full-precision) JSON numbers, only rounding differs
    assert derived["thickness"]["value"] == pytest.approx(thickness, rel=1e-6)
    assert derived["thickness"]["unit"] == "m"
    assert derived["young_modulus_3d"]["value"] == pytest.approx(young / thickness, rel=1e-6)
    assert derived["young_modulus_3d"]["unit"] == "Pa"
    assert derived["foppl_von_karman_number"]["value"] == pytest.approx(young * radius**2 / bending, rel=1e-6)
    for key in ("thickness", "young_modulus_3d", "foppl_von_karman_number"):
        stderr = derived[key]["stderr"]
        assert stderr is not None and math.isfinite(stderr) and stderr > 0


def test_single_fit_plot_and_hdf5(metric_fit):
    _, out, plot, store = metric_fit
    assert plot.read_bytes()[:8] == PNG_MAGIC
    data = read_fit_store(store)
    assert len(data["entries"]) == 1
    entry = data["entries"][0]
    assert entry["status"] == "ok"
    for name in ("contour/x", "model/x", "residuals", "covariance"):
        assert name in entry["arrays"], sorted(entry["arrays"])
    assert entry["arrays"]["model/x"].size > 10 and entry["arrays"]["covariance"].ndim == 2
    assert np.all(np.isfinite(entry["arrays"]["residuals"]))
    assert "--sigma" in data["attrs"]["command_line"]
    # the stored record is the JSON record (the store nulls NaN; the record has none)
    assert entry["record"] == json.loads(out.read_text())


# ------------------------------------------------------------------------------ 2. no pixel size: px units


def test_without_pixel_size_lengths_in_px(tmp_path):
    out = tmp_path / "px.json"
    result = run(sample("shell_clean"), "--sigma", SIGMA, "--gamma", GAMMA, "--json", out, "-q")
    assert result.exit_code == 0, result.output
    record = json.loads(out.read_text())
    assert record["units"] == "px"
    assert record["reduced_bending"]["unit"] == "E_B/(Y_2D R0^2)"
    assert record["bending_modulus"]["value"] is None and record["bending_modulus"]["unit"] == "N m"
    assert record["rest_radius"]["unit"] == "px" and record["derived"]["thickness"]["unit"] == "px"
    assert record["derived"]["young_modulus_3d"] is None  # Y_3D needs a thickness in m
    shell = truth("shell_clean")
    # same tolerances as the metric run (0.5% on R0, 10% on E_B), now in px and in the dimensionless E_B
    assert record["rest_radius"]["value"] == pytest.approx(shell["image"]["rest_radius_px"], rel=0.005)
    assert record["reduced_bending"]["value"] == pytest.approx(shell["dimensionless"]["bending"], rel=0.10)
    assert record["young_modulus"]["value"] == pytest.approx(PHYSICAL["young_2d_N_per_m"], rel=0.01)


# ------------------------------------------------------------------------------ 3. gamma free


def test_gamma_free_is_fitted(tmp_path):
    out = tmp_path / "free.json"
    result = run(sample("shell_clean"), "--sigma", SIGMA, "--pixel-size", repr(PIXEL), "--json", out, "-q")
    assert result.exit_code == 0, result.output
    record = json.loads(out.read_text())
    tension = record["surface_tension"]
    assert record["converged"] is True and tension["fitted"] is True and tension["unit"] == "N/m"
    assert tension["stderr"] is not None and math.isfinite(tension["stderr"]) and tension["stderr"] > 0
    # 3 standard errors: a consistent estimator misses by more only ~0.3% of the time; 5%: the accuracy a
    # clean image must give for gamma free (a coarser check that does not depend on the stderr being right)
    assert abs(tension["value"] - GAMMA) < 3 * tension["stderr"], tension
    assert tension["value"] == pytest.approx(GAMMA, rel=0.05)
    assert record["young_modulus"]["value"] == pytest.approx(PHYSICAL["young_2d_N_per_m"], rel=0.05)


# ------------------------------------------------------------------------------ 4. batch over 1 and 2 processes


def run_subprocess(*args, timeout=180):
    """The CLI in a fresh process: `--jobs 2` forks workers, which must not inherit this process's
    running OpenCV thread pool (see test_jobs_after_opencv_in_parent_does_not_hang)."""
    completed = subprocess.run([sys.executable, "-m", "capsule_elastometry.cli.fit", *[str(a) for a in args]],
                               capture_output=True, text=True, timeout=timeout, cwd=TESTS)
    return completed.returncode, completed.stdout + completed.stderr


@pytest.fixture(scope="module")
def batch_runs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("batch")
    images = [sample(name) for name in NAMES]
    common = ("--gamma", GAMMA, "--sigma", SIGMA)
    out1, out2 = folder / "jobs1.json", folder / "jobs2.json"
    result = run(*images, *common, "--json", out1, "--jobs", 1)
    runs = {1: (result.exit_code, result.output, out1),
            2: (*run_subprocess(*images, *common, "--json", out2, "--jobs", 2), out2)}
    return images, runs


def test_batch_records_in_input_order(batch_runs):
    images, runs = batch_runs
    for jobs, (code, output, out) in runs.items():
        assert code == 0, (jobs, output)
        records = json.loads(out.read_text())
        assert isinstance(records, list) and len(records) == len(images)
        assert [r["source"] for r in records] == [str(p) for p in images]
        assert all(r["converged"] is True and r["kind"] == "image" for r in records)
        assert "4 of 4 images done" in output
        for name, r in zip(NAMES, records):
            # model auto picks the model the sample was rendered with (rim resolved or not);
            # 5% on Y_2D: the hard samples (rim, tilt, specks, vignetting) are not clean
            assert r["model"] == truth(name)["model"], (name, r["model"], r["warnings"])
            assert r["young_modulus"]["value"] == pytest.approx(truth(name)["physical"]["young_2d_N_per_m"],
                                                                rel=0.05), name


def test_batch_is_deterministic_across_process_counts(batch_runs):
    _, runs = batch_runs
    # each image is fitted on its own from its own start, so the records must be identical, bit for bit
    assert json.loads(runs[1][2].read_text()) == json.loads(runs[2][2].read_text())


_FORK_AFTER_OPENCV = """
from capsule_elastometry.contour import extract_contour
from capsule_elastometry.fitting.batch import run_parallel
from capsule_elastometry.fitting.pipeline import FitTask
extract_contour({image!r})  # OpenCV's worker threads now run in this (the parent) process
results = run_parallel([FitTask({image!r}, {sigma}, gamma={gamma}, stage="contour")] * 3, 2)
print(sum(r.status == "ok" for r in results))
"""


def test_jobs_after_opencv_in_parent_does_not_hang():
    # what `capsule-fit --jobs 2` does when called in-process (CliRunner, a notebook) after any extraction:
    # a forked child that touched OpenCV's inherited thread pool deadlocked here once.
    # 60 s: the script needs ~3 s (imports, four extractions, two forks), so only a hang reaches it
    code = _FORK_AFTER_OPENCV.format(image=str(sample("shell_clean")), sigma=SIGMA, gamma=GAMMA)
    try:
        completed = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                                   cwd=TESTS)
    except subprocess.TimeoutExpired:
        pytest.fail("the worker processes hung")
    assert completed.returncode == 0 and completed.stdout.strip() == "3", completed.stderr


# ------------------------------------------------------------------------------ 5. a batch with a bad file


def test_batch_with_failures_keeps_going(tmp_path):
    good = tmp_path / "good.png"
    shutil.copyfile(sample("shell_clean"), good)
    missing = tmp_path / "missing.png"
    text = tmp_path / "text.png"
    text.write_text("not an image")
    out = tmp_path / "batch.json"
    result = run(missing, good, text, "--sigma", SIGMA, "--gamma", GAMMA, "--json", out)
    assert result.exit_code == 1, result.output
    assert "Traceback" not in result.output
    assert "2 of 3 fits failed" in result.output.strip().splitlines()[-1], result.output
    records = json.loads(out.read_text())
    assert [r["source"] for r in records] == [str(missing), str(good), str(text)]
    assert records[1]["converged"] is True and records[1]["young_modulus"]["value"] is not None
    for record, why in ((records[0], "no such file"), (records[2], "not an image")):
        assert record["status"] == "failed" and record["converged"] is False
        assert why in record["message"], record["message"]


# ------------------------------------------------------------------------------ 6. resume


def test_resume_skips_finished_images(tmp_path, monkeypatch):
    store = tmp_path / "store.h5"
    first, second, third = sample("shell_clean"), sample("membrane_clean"), sample("shell_hard")
    counter = Counting(batch.run_task)
    monkeypatch.setattr(batch, "run_task", counter)
    common = ("--sigma", SIGMA, "--gamma", GAMMA, "--hdf5", store, "--jobs", 1, "-q")
    result = run(first, second, *common)
    assert result.exit_code == 0, result.output
    assert counter.paths == [str(first), str(second)]
    before = read_fit_store(store)["entries"]
    assert len(before) == 2

    counter.paths.clear()
    out = tmp_path / "resumed.json"
    result = run(first, second, third, *common, "--resume", "--json", out)
    assert result.exit_code == 0, result.output
    assert counter.paths == [str(third)]  # the first two came from the store
    after = read_fit_store(store)["entries"]
    assert len(after) == 3 and [e["status"] for e in after] == ["ok"] * 3
    for old, new in zip(before, after):
        assert (new["name"], new["key"], new["record"]) == (old["name"], old["key"], old["record"])
    assert after[2]["name"] == str(third)
    records = json.loads(out.read_text())
    assert [r["source"] for r in records] == [str(first), str(second), str(third)]
    assert records[:2] == [old["record"] for old in before]


def test_resume_into_something_not_a_store(tmp_path):
    text = tmp_path / "text.h5"
    text.write_text("hello")
    one_line_error(run(sample("shell_clean"), "--sigma", SIGMA, "--hdf5", text, "--resume"), 2,
                   "not a capsule-elastometry fit store")
    import h5py

    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as file:
        file["data"] = np.arange(3)
    one_line_error(run(sample("shell_clean"), "--sigma", SIGMA, "--hdf5", other), 2,
                   "not a capsule-elastometry fit store")
    with h5py.File(other, "r") as file:  # left alone
        assert list(file) == ["data"]


# ------------------------------------------------------------------------------ 7. joint fit


JOINT_SIGMAS = (0.5, 0.25)  # in units of Y_2D = 1
JOINT_GAMMA = 0.1


@pytest.fixture(scope="module")
def joint_images(tmp_path_factory):
    folder = tmp_path_factory.mktemp("joint")
    paths = []
    for index, sigma in enumerate(JOINT_SIGMAS):
        solution = solve_shape(ShapeParameters(model="shell", sigma=sigma, surface_tension=JOINT_GAMMA,
                                               young_modulus=1.0, bending_modulus=1e-3))
        rendered = render_shape(solution, ImageGeometry(rest_radius=150.0, width=560, height=340),
                                Appearance(blur=1.5, noise=0.02, seed=11 + index))
        path = folder / f"sigma{index}.png"
        write_image(path, rendered.image)
        paths.append(path)
    return folder, paths


@pytest.fixture(scope="module")
def joint_cli(joint_images):
    folder, paths = joint_images
    out = folder / "cli.json"
    args = [paths[0], paths[1]]
    for sigma in JOINT_SIGMAS:
        args += ["--sigma", sigma]
    return run(*args, "--json", out), out


@pytest.fixture(scope="module")
def joint_manifest(joint_images):
    folder, paths = joint_images
    manifest = folder / "m.csv"
    manifest.write_text("image,sigma\n" + "".join(f"{p.name},{s}\n" for p, s in zip(paths, JOINT_SIGMAS)))
    out = folder / "manifest.json"
    return run("--manifest", manifest, "--json", out, "-q"), out


def test_joint_fit_recovers_shared_moduli(joint_images, joint_cli):
    _, paths = joint_images
    result, out = joint_cli
    assert result.exit_code == 0, result.output
    assert "joint fit" in result.output
    records = json.loads(out.read_text())
    assert len(records) == 3 and [r["kind"] for r in records] == ["image", "image", "joint"]
    joint = records[-1]
    assert joint["converged"] is True and joint["stage"] == "joint"
    assert joint["sources"] == [str(p) for p in paths]
    assert [image["sigma"] for image in joint["images"]] == list(JOINT_SIGMAS)
    # 5%: two clean noisy renderings (noise 0.02); gamma is free, so the two sigmas are what separate
    # gamma from Y_2D, and the joint fit must do at least as well as a single gamma-free fit
    assert joint["young_modulus"]["value"] == pytest.approx(1.0, rel=0.05)
    assert joint["surface_tension"]["fitted"] is True
    assert joint["surface_tension"]["value"] == pytest.approx(JOINT_GAMMA, rel=0.05)


def test_joint_fit_from_manifest_is_the_same(joint_cli, joint_manifest):
    cli_result, cli_out = joint_cli
    result, out = joint_manifest
    assert result.exit_code == 0, result.output
    cli_records, records = json.loads(cli_out.read_text()), json.loads(out.read_text())
    # same images (paths resolved relative to the manifest) and sigmas: the same fits, exactly
    assert records == cli_records


def test_joint_table_prints_a_dash_for_a_missing_residual(joint_cli):
    _, out = joint_cli
    joint = json.loads(out.read_text())[-1]
    joint["residual_rms_px"] = joint["images"][0]["residual_rms_px"] = None
    lines = {line.split(":")[0].strip(): line for line in report.format_fit(joint).splitlines()}
    assert lines[joint["images"][0]["source"]].endswith("residual RMS -")
    assert lines[joint["images"][1]["source"]].endswith(" px")
    (total,) = [line for line in lines.values() if line.lstrip().startswith("residual RMS")]
    assert total.split()[2] == "-", total


# ------------------------------------------------------------------------------ 8. bad input


def test_bad_input_one_line_exit_2(tmp_path):
    image = sample("shell_clean")
    for bad in ("0", "nan"):
        one_line_error(run(image, "--sigma", bad), 2, "--sigma")
    one_line_error(run(image, "--sigma", SIGMA, "--gamma", "-1"), 2, "--gamma")
    one_line_error(run(image, "--sigma", SIGMA, "--thickness", "1e-6", "--model", "membrane"), 2, "--thickness")
    one_line_error(run(image, image, "--sigma", 0.1, "--sigma", 0.2, "--sigma", 0.3), 2, "--sigma")
    one_line_error(run(image, "--sigma", SIGMA, "--resume"), 2, "--resume needs --hdf5")
    manifest = tmp_path / "m.csv"
    manifest.write_text(f"image,sigma\n{image},0.05\n{image},abc\n")
    # row 3 is the file's line 3 (the header counts as row 1)
    one_line_error(run("--manifest", manifest), 2, "row 3: sigma 'abc' is not a number")
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "notes.dat").write_text("x")
    one_line_error(run(empty, "--sigma", SIGMA), 2, "holds no images")
    one_line_error(run(empty / "*.png", "--sigma", SIGMA), 2, "no file matches")
    one_line_error(run(image, "--sigma", SIGMA, "--jobs", "0"), 2, "--jobs")


# ------------------------------------------------------------------------------ 9. not converged


def test_not_converged_reports_no_numbers(tmp_path, monkeypatch):
    monkeypatch.setattr(shape_fit, "EVALUATIONS_PER_PARAMETER", 0.2)
    out = tmp_path / "nc.json"
    result = run(sample("shell_clean"), "--sigma", SIGMA, "--gamma", GAMMA, "--jobs", 1, "--json", out, "-q")
    one_line_error(result, 1, "did not converge")
    record = json.loads(out.read_text())
    assert result.stderr.splitlines() == [not_converged(str(sample("shell_clean")), record["message"])]
    assert record["converged"] is False
    for key in ("young_modulus", "reduced_bending", "bending_modulus", "surface_tension"):
        assert record[key]["value"] is None and record[key]["stderr"] is None, record[key]
    for key in ("rest_radius", "height", "contact_radius", "edge_curvature", "residual_rms_px"):
        assert record[key] is None, key
    # in a batch: the same line for each image, then the count
    result = run(sample("shell_clean"), sample("membrane_clean"), "--sigma", SIGMA, "--gamma", GAMMA, "--json", out,
                 "-q")
    records = json.loads(out.read_text())
    assert result.exit_code == 1
    assert result.stderr.splitlines()[:2] == [not_converged(r["source"], r["message"]) for r in records]
    assert result.stderr.splitlines()[2].startswith("Error: 2 of 2 fits failed or did not converge")


def test_summary_of_a_fit_without_residual_rms_prints_a_dash(monkeypatch):
    # a rank-deficient Jacobian leaves the residual RMS and the condition number undefined (null)
    full_record = report.fit_record

    def rank_deficient(fit, context, image=0):
        record = full_record(fit, context, image)
        record["residual_rms_px"] = record["fit"]["condition_number"] = None
        return record

    monkeypatch.setattr(report, "fit_record", rank_deficient)
    result = run(sample("shell_clean"), "--sigma", SIGMA, "--gamma", GAMMA, "--jobs", 1)
    assert result.exit_code == 0, result.output
    (line,) = [line for line in result.stdout.splitlines() if line.lstrip().startswith("residual RMS")]
    assert line.split()[2] == "-" and line.endswith("condition number -)"), line


# ------------------------------------------------------------------------------ 10. a folder as input


def test_folder_input(tmp_path):
    folder = tmp_path / "frames"
    folder.mkdir()
    for name in ("b.png", "a.png"):
        shutil.copyfile(sample("shell_clean"), folder / name)
    out = tmp_path / "folder.json"
    store = tmp_path / "frames.h5"
    result = run(folder, "--sigma", SIGMA, "--gamma", GAMMA, "--json", out, "--hdf5", store, "-q")
    assert result.exit_code == 0, result.output
    records = json.loads(out.read_text())
    assert [r["source"] for r in records] == [str(folder / "a.png"), str(folder / "b.png")]  # sorted
    assert all(r["converged"] is True for r in records)
    # identical bytes, identical options: identical fits apart from the source
    assert {**records[0], "source": None} == {**records[1], "source": None}
    # identical frames of a video keep one store entry each (the resume key includes the path)
    entries = read_fit_store(store)["entries"]
    assert sorted(entry["name"] for entry in entries) == [str(folder / "a.png"), str(folder / "b.png")]
    resumed = run(folder, "--sigma", SIGMA, "--gamma", GAMMA, "--json", out, "--hdf5", store, "--resume", "-q")
    assert resumed.exit_code == 0, resumed.output
    assert [r["source"] for r in json.loads(out.read_text())] == [str(folder / "a.png"), str(folder / "b.png")]


def test_one_plot_per_image_even_when_stems_repeat(tmp_path):
    # two frames called f.png in different folders must not overwrite each other's plot
    for folder in ("a", "b"):
        (tmp_path / folder).mkdir()
        shutil.copyfile(sample("shell_clean"), tmp_path / folder / "f.png")
    result = run(tmp_path / "a" / "f.png", tmp_path / "b" / "f.png", "--stage", "contour",
                 "--plot", tmp_path / "fit.png", "-q")
    assert result.exit_code == 0, result.output
    written = sorted(p.name for p in tmp_path.glob("fit_*.png"))
    assert written == ["fit_0000_f.png", "fit_0001_f.png"]
    assert all((tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for name in written)
