"""Every outcome of `capsule-fit` through the terminal summary, the JSON and the HDF5 store (issue 11, part 6).

Each outcome (a fit that converged, one that did not, one without a unique
answer because its Jacobian is rank deficient, an image without a contour, a
batch where one image fails, a joint fit of images that did not converge) must print its
summary without a traceback, write its records to JSON and HDF5, and exit with
0 only when every fit succeeded, else 1 with one line per problem on stderr.
The failures are provoked in-process (--jobs 1) by monkeypatching the fit's
evaluation budget or its Jacobian's rank, or by an image with no capsule.
"""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from capsule_elastometry.cli.fit import main
from capsule_elastometry.fitting import shape_fit
from capsule_elastometry.fitting.fit_store import read_fit_store
from capsule_elastometry.imaging.rendering import write_image

SAMPLE = Path(__file__).resolve().parent.parent / "sample_contours" / "shell_clean.png"
SIGMA, GAMMA = "0.05", "0.01"
MODULI = ("young_modulus", "reduced_bending", "bending_modulus", "surface_tension")


def _blank(folder):
    """A plain image of the interface line alone, no capsule: valid input, no contour."""
    image = np.random.default_rng(1).normal(200.0, 2.0, (200, 300))
    image[99:102] -= 60.0
    path = folder / "blank.png"
    write_image(path, np.clip(image, 0, 255).astype(np.uint8))
    return path


def _not_converging(monkeypatch):
    monkeypatch.setattr(shape_fit, "EVALUATIONS_PER_PARAMETER", 0.2)


def _rank_deficient(monkeypatch):
    monkeypatch.setattr(shape_fit, "_uncertainty", lambda j, r, p, **_: (np.full((p, p), np.nan), p - 1, np.inf))


def _failing_jacobian(monkeypatch):
    # a solve failing at a stepped modulus (issue 11's grid, points 22 and 27, reported a zero Jacobian as
    # "rank deficient (0 of 5)", as if the data determined nothing there)
    monkeypatch.setattr(shape_fit._JointProblem, "_fill_columns", lambda *args: None)


def _run(tmp_path, *inputs, extra=()):
    json_path, hdf5_path = tmp_path / "out.json", tmp_path / "out.h5"
    result = CliRunner().invoke(main, [*map(str, inputs), "--sigma", SIGMA, "--gamma", GAMMA, "--jobs", "1",
                                       "--json", str(json_path), "--hdf5", str(hdf5_path), *extra])
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    assert "Traceback" not in result.output
    records = json.loads(json_path.read_text())
    records = records if isinstance(records, list) else [records]
    stored = read_fit_store(hdf5_path)["entries"]
    return result, records, stored


def _assert_no_numbers(record):
    for key in MODULI:
        assert record[key]["value"] is None and record[key]["stderr"] is None, (key, record[key])


def test_a_converged_fit_exits_0_with_its_numbers(tmp_path):
    result, (record,), (entry,) = _run(tmp_path, SAMPLE)
    assert result.exit_code == 0, result.output
    assert record["converged"] is True and entry["status"] == "ok"
    assert record["young_modulus"]["value"] > 0 and record["young_modulus"]["stderr"] > 0
    assert "Y_2D" in result.stdout and result.stderr == ""


@pytest.mark.parametrize("provoke, reason", [(_not_converging, "maximum number of function evaluations"),
                                             (_rank_deficient, "no unique fit: the Jacobian is rank deficient"),
                                             (_failing_jacobian, "a solve of the shape equations failed next to")],
                         ids=["not converged", "rank deficient", "solve failed in the Jacobian"])
def test_a_fit_without_an_answer_writes_its_record_and_exits_1(tmp_path, monkeypatch, provoke, reason):
    provoke(monkeypatch)
    result, (record,), (entry,) = _run(tmp_path, SAMPLE)
    assert result.exit_code == 1, result.output
    assert record["converged"] is False and entry["status"] == "not_converged"
    assert reason in record["message"]
    _assert_no_numbers(record)
    _assert_no_numbers(entry["record"])
    (line,) = result.stderr.splitlines()
    assert line.startswith("did not converge: ") and reason in line
    assert "did not converge" in result.stdout  # the terminal summary says so too, with no numbers


def test_an_image_without_a_capsule_is_a_failed_record_and_exit_1(tmp_path):
    result, (record,), (entry,) = _run(tmp_path, _blank(tmp_path))
    assert result.exit_code == 1, result.output
    assert record["status"] == entry["status"] == "failed"
    assert "no usable contour" in record["message"]
    (line,) = result.stderr.splitlines()
    assert "no usable contour" in line


def test_a_batch_with_one_failure_keeps_the_good_fit_and_exits_1(tmp_path):
    good = tmp_path / "good.png"
    shutil.copyfile(SAMPLE, good)
    result, records, stored = _run(tmp_path, good, _blank(tmp_path))
    assert result.exit_code == 1, result.output
    assert [e["status"] for e in stored] == ["ok", "failed"]
    assert records[0]["converged"] is True and records[1]["status"] == "failed"
    assert records[0]["young_modulus"]["value"] > 0
    assert result.stderr.splitlines()[-1].startswith("Error: 1 of 2 fits failed or did not converge")


def test_a_joint_fit_of_images_that_did_not_converge_writes_all_records(tmp_path, monkeypatch):
    _not_converging(monkeypatch)
    first, second = tmp_path / "a.png", tmp_path / "b.png"
    shutil.copyfile(SAMPLE, first)
    shutil.copyfile(SAMPLE, second)
    result, records, stored = _run(tmp_path, first, second, extra=("--joint",))
    assert result.exit_code == 1, result.output
    assert len(records) == len(stored) == 3 and records[-1]["kind"] == "joint"
    assert all(r["converged"] is False for r in records)
    assert [e["status"] for e in stored] == ["not_converged", "not_converged", "failed"]
    assert "needs at least two fitted images, got 0" in records[-1]["message"]
    for record in records[:2]:
        _assert_no_numbers(record)
    assert result.stderr.splitlines()[-1].startswith("Error: 3 of 3 fits failed or did not converge")
