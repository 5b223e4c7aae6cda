"""`capsule-fit --stage contour|estimate`: JSON keys, units, plot, and one-line errors with exit codes."""

import json
import shlex
import sys

import numpy as np
import pytest
from click.testing import CliRunner

from capsule_elastometry.shape.parameters import ShapeParameters
from capsule_elastometry.imaging.rendering import Appearance, ImageGeometry, render_profile, render_shape, write_image
from capsule_elastometry.shape.solver import solve_shape
from capsule_elastometry.fitting.fit_store import read_fit_store
from capsule_elastometry.cli.fit import main

KEYS = {"rest_radius", "height_upper", "height_lower", "contact_radius", "edge_curvature", "interface_tilt",
        "axis_x", "interface_y", "asymmetry", "units", "warnings"}
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


@pytest.fixture(scope="module")
def capsule_png(tmp_path_factory):
    solution = solve_shape(ShapeParameters(model="shell", sigma=0.5, surface_tension=0.1, young_modulus=1.0,
                                           bending_modulus=1e-3))
    rendered = render_shape(solution, ImageGeometry(rest_radius=100.0, width=400, height=240), Appearance())
    path = tmp_path_factory.mktemp("images") / "capsule.png"
    write_image(path, rendered.image)
    return path, rendered


def test_json_keys_in_px_and_in_m(capsule_png, tmp_path):
    path, rendered = capsule_png
    out = tmp_path / "px.json"
    result = run(path, "--stage", "contour", "--json", out, "-q")
    assert result.exit_code == 0, result.output
    record = json.loads(out.read_text())
    assert KEYS <= set(record) and record["units"] == "px"
    assert record["rest_radius"] == pytest.approx(rendered.rest_radius, rel=2e-3)
    out_m = tmp_path / "m.json"
    assert run(path, "--stage", "contour", "--pixel-size", "2e-7", "--json", out_m, "-q").exit_code == 0
    metric = json.loads(out_m.read_text())
    assert metric["units"] == "m"
    assert metric["rest_radius"] == pytest.approx(record["rest_radius"] * 2e-7)
    assert metric["edge_curvature"] == pytest.approx(record["edge_curvature"] / 2e-7)
    assert metric["interface_tilt"] == pytest.approx(record["interface_tilt"])


def test_summary_json_to_stdout_and_plot(capsule_png, tmp_path):
    path, _ = capsule_png
    plot = tmp_path / "overlay.png"
    result = run(path, "--stage", "contour", "--json", "-", "--plot", plot)
    assert result.exit_code == 0, result.output
    assert plot.read_bytes()[:8] == PNG_MAGIC
    assert "rest_radius" in result.stdout


def test_contour_file_input(capsule_png, tmp_path):
    _, rendered = capsule_png
    csv = tmp_path / "outline.csv"
    csv.write_text(f"# interface_y_at_x0 = {rendered.interface_y}\nx,y\n"
                   + "\n".join(f"{x},{y}" for x, y in zip(rendered.outline_x, rendered.outline_y)))
    out = tmp_path / "c.json"
    result = run(csv, "--stage", "contour", "--json", out, "-q")
    assert result.exit_code == 0, result.output
    assert json.loads(out.read_text())["rest_radius"] == pytest.approx(100.0, rel=1e-4)


def one_line_error(result, code, text):
    assert result.exit_code == code, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and text in lines[0], result.output
    assert "Traceback" not in result.output


def image_file(tmp_path, name, image):
    path = tmp_path / name
    write_image(path, image)
    return path


def sphere(**options):
    s = np.linspace(0, np.pi, 300)
    geometry = options.pop("geometry", ImageGeometry(rest_radius=50.0, width=260, height=180))
    return render_profile(s, np.sin(s), -0.7 * np.cos(s), geometry, Appearance(**options)).image


def test_bad_inputs_get_one_line_errors(tmp_path):
    one_line_error(run(tmp_path / "missing.png", "--stage", "contour"), 2, "no such file")
    text = tmp_path / "text.png"
    text.write_text("hello")
    one_line_error(run(text, "--stage", "contour"), 2, "not an image")
    empty = tmp_path / "empty.png"
    empty.write_bytes(b"")
    one_line_error(run(empty, "--stage", "contour"), 2, "empty")
    flat = image_file(tmp_path, "flat.png", np.full((40, 50), 90, np.uint8))
    one_line_error(run(flat, "--stage", "contour"), 2, "constant")
    one_line_error(run(image_file(tmp_path, "noline.png", sphere(line_width=0.0, background_lower=0.80)), "--stage", "contour"), 1,
                   "no interface line")
    line_only = np.full((120, 200), 200, np.uint8)
    line_only[60:62] = 90
    one_line_error(run(image_file(tmp_path, "lineonly.png", line_only), "--stage", "contour"), 1, "no capsule")
    cut = sphere(geometry=ImageGeometry(rest_radius=50.0, width=260, height=180, axis_x=20.0))
    one_line_error(run(image_file(tmp_path, "cut.png", cut), "--stage", "contour"), 1, "border")
    two = np.hstack([sphere(), sphere()])
    one_line_error(run(image_file(tmp_path, "two.png", two), "--stage", "contour"), 1, "several candidate")


def test_bad_options(capsule_png, tmp_path):
    path, _ = capsule_png
    one_line_error(run(path), 2, "--sigma")
    one_line_error(run(path, "--stage", "estimate"), 2, "--sigma")
    for bad in ("0", "-1", "nan", "inf"):
        one_line_error(run(path, "--stage", "estimate", "--sigma", bad), 2, "--sigma")
    one_line_error(run(path, "--stage", "estimate", "--sigma", "0.5", "--gamma", "-1"), 2, "--gamma")
    one_line_error(run(path, "--stage", "estimate", "--sigma", "0.5", "--thickness", "0"), 2, "--thickness")
    one_line_error(run(path, "--stage", "contour", "--pixel-size", "-1"), 2, "--pixel-size")
    one_line_error(run(path, "--stage", "contour", "--roi", "1,2,3"), 2, "--roi")
    one_line_error(run(path, "--stage", "contour", "--roi", "0,0,5000,10"), 2, "--roi")
    one_line_error(run(path, "--stage", "contour", "--plot", tmp_path / "x.jpg"), 2, "--plot")
    one_line_error(run(path, "--stage", "contour", "--json", tmp_path / "no" / "x.json"), 2, "does not exist")
    one_line_error(run(path, "--stage", "nonsense"), 2, "--stage")


def test_help_answers():
    result = run("--help")
    assert result.exit_code == 0 and "--stage" in result.output


def test_store_records_the_command_line_click_parsed(capsule_png, tmp_path, monkeypatch):
    # sys.argv is the caller's (here pytest's): the store must record this command, not it
    monkeypatch.setattr(sys, "argv", ["pytest", "-k", "nothing"])
    args = [str(capsule_png[0]), "--stage", "contour", "--hdf5", str(tmp_path / "my store.h5"), "-q"]
    assert run(*args).exit_code == 0
    assert read_fit_store(tmp_path / "my store.h5")["attrs"]["command_line"] == shlex.join(["capsule-fit", *args])


ESTIMATE_KEYS = {"young_modulus", "reduced_bending", "bending_modulus", "surface_tension", "rest_radius", "height",
                 "contact_radius", "edge_curvature", "stage", "warnings"}


def test_estimate_stage_json_and_table(capsule_png, tmp_path):
    path, _ = capsule_png
    out = tmp_path / "estimate.json"
    result = run(path, "--stage", "estimate", "--sigma", "0.5", "--gamma", "0.1", "--json", out)
    assert result.exit_code == 0, result.output
    assert "Y_2D" in result.output and "cap theory" in result.output
    record = json.loads(out.read_text())
    assert ESTIMATE_KEYS <= set(record) and record["stage"] == "estimate"
    for key in ("young_modulus", "reduced_bending", "surface_tension"):
        assert {"value", "stderr", "unit", "fitted", "method"} <= set(record[key])
        assert record[key]["stderr"] is None and record[key]["fitted"] is False
    assert record["young_modulus"]["value"] == pytest.approx(1.0, rel=0.05)
    assert record["reduced_bending"]["unit"] == "E_B/(Y_2D R0^2)"
    assert record["bending_modulus"] is None  # E_B in N m needs --pixel-size
    metric = tmp_path / "m.json"
    assert run(path, "--stage", "estimate", "--sigma", "0.5", "--gamma", "0.1", "--pixel-size", "1e-7",
               "--thickness", "1e-6", "--json", metric, "-q").exit_code == 0
    record = json.loads(metric.read_text())
    assert record["bending_modulus"]["unit"] == "N m" and "EBkappa" in record["young_modulus"]["method"]


def test_extraction_hints_reach_the_extractor(capsule_png, tmp_path):
    path, rendered = capsule_png
    out = tmp_path / "hinted.json"
    result = run(path, "--stage", "contour", "--interface-y", rendered.interface_y + 2, "--interface-tilt", "0",
                 "--json", out, "-q")
    assert result.exit_code == 0, result.output
    assert json.loads(out.read_text())["rest_radius"] == pytest.approx(100.0, rel=1e-3)
    # inverted, the dark capsule is a bright one: the capsule stage says so and what to try
    one_line_error(run(path, "--stage", "contour", "--invert"), 1, "capsule region: ")
    one_line_error(run(path, "--stage", "contour", "--interface-tilt", "20"), 2, "--interface-tilt")
    csv = tmp_path / "outline.csv"
    csv.write_text("x,y\n0,0\n1,0\n1,1\n")
    one_line_error(run(csv, "--stage", "contour", "--invert"), 2, "apply to images")


def test_debug_plot_draws_the_stages_also_when_extraction_fails(capsule_png, tmp_path):
    path, _ = capsule_png
    good, failed = tmp_path / "good.png", tmp_path / "failed.png"
    result = run(path, "--stage", "contour", "--debug-plot", good, "-q")
    assert result.exit_code == 0, result.output
    assert good.read_bytes().startswith(b"\x89PNG\r\n\x1a\n")
    # inverted, no capsule is found: exit 1 as without the option, and the picture shows the stages reached
    one_line_error(run(path, "--stage", "contour", "--invert", "--debug-plot", failed), 1, "capsule region: ")
    assert failed.read_bytes().startswith(b"\x89PNG\r\n\x1a\n")
    one_line_error(run(path, "--stage", "contour", "--debug-plot", tmp_path / "x.jpg"), 2, "--debug-plot")
