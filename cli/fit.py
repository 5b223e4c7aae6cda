"""`capsule-fit`: elastic moduli from side-view images of capsules at a liquid interface.

Stages: ``contour`` (outline and geometry), ``estimate`` (closed-form and
solver-table moduli) and ``full`` (least-squares shape fit, the default). Many
images at once (files, folders, glob patterns, or a CSV manifest of image and
sigma) run as a batch over ``--jobs`` processes; with one ``--sigma`` per image
(or ``--joint``) the images are also fitted jointly with shared moduli.

Exit codes: 0 success; 1 an image without a usable contour or a fit that did
not converge (in a batch: any image that failed), and bad gravity options
(issue 13 asks exit 1 for these); 2 other bad input (missing or unreadable
file, not an image, bad options, an output that cannot be written).
"""

from __future__ import annotations

import contextlib
import csv
import glob
import math
import os
import sys
import time

import click

from capsule_elastometry.fitting.pipeline import COMPARE
from capsule_elastometry.shape.laws import LAWS

from .common import (EXIT_NOT_CONVERGED, InputError, OutputPath, announce_compilation, check_law, command,
                     command_line, hdf5_option, jobs_option, json_option, not_converged, plot_option, quiet_option,
                     write_output)

STAGES = ("contour", "estimate", "full")
MODELS = ("auto", "shell", "membrane")
IMAGE_SUFFIXES = (".png", ".tif", ".tiff", ".jpg", ".jpeg", ".bmp", ".csv", ".txt")
#: the --sigma that asks for sigma from the meniscus
FREE = "free"


class Failed(click.ClickException):
    """An image without a usable contour, a fit that did not converge, or a batch with failures: exit 1."""

    exit_code = EXIT_NOT_CONVERGED


class GravityInputError(click.ClickException):
    """Incomplete or bad gravity options (`pipeline.gravity_inputs`): one line, exit 1 as issue 13 asks."""

    exit_code = EXIT_NOT_CONVERGED


class Sigma(click.ParamType):
    """An interface tension in N/m, or 'free' (under gravity: measured by the meniscus)."""

    name = "FLOAT|free"

    def convert(self, value, param, ctx):
        if isinstance(value, str) and value.strip().lower() == FREE:
            return FREE
        return click.FLOAT.convert(value, param, ctx)


class FrameRange(click.ParamType):
    """``START:STOP:STEP`` of frame indices, as a Python slice (any part may be left out)."""

    name = "START:STOP:STEP"

    def convert(self, value, param, ctx):
        if isinstance(value, slice):
            return value
        parts = str(value).split(":")
        try:
            if not 1 <= len(parts) <= 3 or (len(parts) == 1 and not parts[0].strip()):
                raise ValueError
            numbers = [int(part) if part.strip() else None for part in parts]
        except ValueError:
            self.fail(f"expected START:STOP:STEP of whole numbers, got {value!r}", param, ctx)
        if len(numbers) == 1:  # one frame
            numbers = [numbers[0], numbers[0] + 1 if numbers[0] != -1 else None]
        if len(numbers) == 3 and numbers[2] is not None and numbers[2] <= 0:
            self.fail(f"STEP must be a positive number of frames, got {numbers[2]}", param, ctx)
        return slice(*numbers)


class Region(click.ParamType):
    """``x,y,width,height`` in px."""

    name = "X,Y,W,H"

    def convert(self, value, param, ctx):
        if isinstance(value, tuple):
            return value
        try:
            numbers = tuple(int(part) for part in str(value).split(","))
        except ValueError:
            self.fail(f"must be four integers x,y,width,height, got {value!r}", param, ctx)
        if len(numbers) != 4 or numbers[2] < 1 or numbers[3] < 1 or min(numbers[:2]) < 0:
            self.fail(f"must be four integers x,y,width,height (width, height >= 1), got {value!r}", param, ctx)
        return numbers


@command("capsule-fit")
@click.argument("inputs", nargs=-1, type=click.Path())
@click.option("--sigma", multiple=True, type=Sigma(),
              help="Interface tension, N/m: once for all images, or once per image (then also a joint fit); "
                   "'free' under --gravity: sigma fitted too, measured by the meniscus.")
@click.option("--manifest", type=click.Path(dir_okay=False), help="CSV of image,sigma rows (paths relative to it).")
@click.option("--gamma", type=float, help="Capsule-liquid surface tension, N/m, if known (else fitted).")
@click.option("--thickness", type=float, help="Shell thickness H (m with --pixel-size, else px): fixes E_B.")
@click.option("--poisson", type=float, default=0.5, show_default=True, help="2D Poisson ratio.")
@click.option("--model", type=click.Choice(MODELS), default="auto", show_default=True,
              help="auto: shell, or membrane when the rim is not resolved.")
@click.option("--law", type=click.Choice([*LAWS, COMPARE]), default="hooke", show_default=True,
              help="Stretching law of the model shapes (Y_2D is its small-strain modulus); 'compare' fits every "
                   "law and says which the residuals prefer and whether the image can tell them apart.")
@click.option("--mooney-rivlin-psi", type=float, default=1.0, show_default=True,
              help="Mooney-Rivlin fraction psi, in [0, 1] (law mooney-rivlin; 1 is neo-Hookean).")
@click.option("--stage", type=click.Choice(STAGES), default="full", show_default=True,
              help="Stop after 'contour' (geometry) or 'estimate' (closed-form moduli); 'full' fits the shape.")
@click.option("--pixel-size", type=float, help="Pixel size in m: lengths in m and E_B in N m instead of px.")
@click.option("--roi", type=Region(), help="Region of interest x,y,width,height in px.")
@click.option("--interface-y", type=float, metavar="Y",
              help="Hint: y (px) of the interface line at the middle column of the image (or --roi); the line is "
                   "looked for within a few px of it.")
@click.option("--interface-tilt", type=float, metavar="DEG",
              help="Hint: the interface's tilt in degrees (positive clockwise on screen); default 0 with "
                   "--interface-y, else searched.")
@click.option("--invert", is_flag=True, help="A bright capsule on a dark background: invert the image first.")
@click.option("--debug-plot", "debug_plot_path", type=OutputPath(suffixes=(".png",)),
              help="PNG of the extractor's stages: interface line, background, capsule region, outline (several "
                   "images: one file each, named after the image); drawn also when the extraction fails.")
@click.option("--frames", type=FrameRange(), help="Frames of video inputs to fit, START:STOP:STEP (default: all).")
@click.option("--joint", is_flag=True, help="Also fit all images jointly with shared moduli (same capsule).")
@click.option("--gravity", type=float, metavar="G",
              help="Fit with gravity, g in m/s^2 (millimetre capsules; needs --pixel-size and the three densities).")
@click.option("--density-lower", type=float, metavar="RHO_A", help="Density of the lower liquid, kg/m^3.")
@click.option("--density-upper", type=float, metavar="RHO_B", help="Density of the upper liquid, kg/m^3.")
@click.option("--density-inside", type=float, metavar="RHO_C", help="Density of the capsule's content, kg/m^3.")
@json_option()
@hdf5_option("the results, appended as each image finishes (see --resume)")
@click.option("--resume", is_flag=True, help="Skip images the --hdf5 store already holds (same file and options).")
@plot_option((".png",), "the fit (several images: one file each, named after the image)")
@jobs_option()
@click.option("--dask", "dask_address", metavar="ADDRESS",
              help="Run the batch on a dask.distributed scheduler at ADDRESS, or 'local' for a cluster of --jobs "
                   "worker processes on this machine (pip install 'capsule-elastometry[dask]').")
@quiet_option()
@click.pass_context
def main(ctx, inputs, sigma, manifest, gamma, thickness, poisson, model, law, mooney_rivlin_psi, stage, pixel_size,
         roi, interface_y, interface_tilt, invert, debug_plot_path, frames, joint, gravity, density_lower,
         density_upper, density_inside, json_path, hdf5_path, resume, plot_path, jobs, dask_address, quiet):
    """Measure Y_2D, E_B and gamma of capsules from INPUTS (images PNG/TIFF/JPEG, CSV contours, folders, globs).

    Examples: capsule-fit capsule.png --sigma 0.05 --pixel-size 1e-7 --json out.json;
    capsule-fit a.png b.png --sigma 0.05 --sigma 0.03 (joint fit); capsule-fit 'frames/*.png' --sigma 0.05 --jobs 2;
    capsule-fit mm.png --sigma 0.03 --gravity 9.81 --density-lower 1000 --density-upper 800 --density-inside 1100
    --pixel-size 5e-6 (with gravity)
    """
    weight = _gravity_options(gravity, density_lower, density_upper, density_inside, sigma)
    given = tuple(value for value in sigma if value != FREE)
    _check_numbers(sigma, gamma, thickness, poisson, pixel_size, stage, model, manifest)
    if law != COMPARE:
        check_law(law, poisson, mooney_rivlin_psi)
    paths, sigmas = _inputs(inputs, manifest, given, stage)
    if resume and not hdf5_path:
        raise InputError("--resume needs --hdf5 (the store to resume)")
    hints = _extraction_hints(interface_y, interface_tilt, invert)
    tasks = _tasks(paths, sigmas, gamma, thickness, poisson, model, stage, pixel_size, roi,
                   (plot_path, debug_plot_path), dict(law=law, mooney_rivlin_psi=mooney_rivlin_psi, **hints,
                                                      **weight), frames)
    _check_gravity(tasks)
    joint_wanted = stage == "full" and len(tasks) > 1 and (joint or len(set(sigmas)) > 1)
    if joint_wanted and law == COMPARE:
        raise InputError("--law compare compares the laws image by image; for a joint fit give one --law")
    report = sys.stderr if json_path == "-" else sys.stdout
    if stage == "full":
        announce_compilation(quiet)
    store = _store(hdf5_path, command_line(ctx), tasks)
    with _writing(store, hdf5_path):
        results = _run(tasks, jobs, dask_address, store, resume, quiet)
        joint_result = _joint(tasks, results, gamma, model, thickness, poisson, pixel_size,
                              store) if joint_wanted else None
    if not quiet:
        _summary(results, joint_result, stage, report)
    if hdf5_path and not quiet:
        click.echo(f"wrote HDF5: {hdf5_path}", file=report)
    _write_json(json_path, results, joint_result, report, quiet)
    _finish(ctx, results, joint_result)


# ------------------------------------------------------------------------------ input


def _check_numbers(sigma, gamma, thickness, poisson, pixel_size, stage, model, manifest):
    if stage != "contour" and not sigma and not manifest:
        raise InputError(f"--stage {stage} needs --sigma (the interface tension, N/m)")
    for value in sigma:
        if value != FREE and not (math.isfinite(value) and value > 0):
            raise InputError(f"--sigma must be a positive finite number of N/m, got {value!r}")
    if gamma is not None and not (math.isfinite(gamma) and gamma >= 0):
        raise InputError(f"--gamma must be a finite number >= 0 of N/m, got {gamma!r}")
    if thickness is not None and not (math.isfinite(thickness) and thickness > 0):
        raise InputError(f"--thickness must be a positive number, got {thickness!r}")
    if thickness is not None and model == "membrane":
        raise InputError("--thickness applies to shells, not to --model membrane")
    if not (math.isfinite(poisson) and -1 < poisson < 1):
        raise InputError(f"--poisson must lie in (-1, 1), got {poisson!r}")
    if pixel_size is not None and not (math.isfinite(pixel_size) and pixel_size > 0):
        raise InputError(f"--pixel-size must be a positive number of m, got {pixel_size!r}")


def _gravity_options(gravity, density_lower, density_upper, density_inside, sigma):
    """The gravity options as `FitTask` fields ({} without any); 'free' sigma is given alone."""
    if FREE in sigma and len(sigma) > 1:
        raise GravityInputError("--sigma free is given alone (once for all images: each image's meniscus measures "
                                "its sigma)")
    options = {"gravity": gravity, "density_lower": density_lower, "density_upper": density_upper,
               "density_inside": density_inside, "sigma_free": FREE in sigma}
    return {name: value for name, value in options.items() if value is not None and value is not False}


def _check_gravity(tasks):
    """Refuse incomplete or bad gravity options before anything runs (one line, exit 1)."""
    from capsule_elastometry.fitting.pipeline import TaskError, gravity_inputs

    if not tasks:
        return
    try:
        gravity_inputs(tasks[0])
    except TaskError as error:
        raise GravityInputError(str(error)) from None


def _extraction_hints(interface_y, interface_tilt, invert):
    """The extractor's hints as `FitTask` fields (the tilt in rad)."""
    for name, value in (("--interface-y", interface_y), ("--interface-tilt", interface_tilt)):
        if value is not None and not math.isfinite(value):
            raise InputError(f"{name} must be a finite number, got {value!r}")
    from capsule_elastometry.contour.interface import MAX_SLOPE

    limit = math.degrees(math.atan(MAX_SLOPE))
    if interface_tilt is not None and abs(interface_tilt) > limit:
        raise InputError(f"--interface-tilt must lie within +-{limit:.1f} degrees (the line search's range), "
                         f"got {interface_tilt!r}")
    tilt = None if interface_tilt is None else math.radians(interface_tilt)
    return {"interface_y": interface_y, "interface_tilt": tilt, "invert": bool(invert)}


def _expand(item):
    """Files of one INPUT: itself, the images in a folder (sorted), or the matches of a glob pattern (sorted)."""
    if os.path.isdir(item):
        found = sorted(os.path.join(item, name) for name in os.listdir(item)
                       if os.path.splitext(name)[1].lower() in IMAGE_SUFFIXES)
        if not found:
            raise InputError(f"{item}: the folder holds no images or contour files")
        return found
    if not os.path.exists(item) and glob.has_magic(item):
        found = sorted(glob.glob(item))
        if not found:
            raise InputError(f"{item}: no file matches the pattern")
        return found
    return [item]


def _read_manifest(manifest):
    """(paths, sigmas) from a CSV of image,sigma rows; a header row is allowed; paths relative to the CSV."""
    base = os.path.dirname(os.path.abspath(manifest))
    paths, sigmas = [], []
    try:
        with open(manifest, newline="", encoding="utf-8") as file:
            rows = [row for row in csv.reader(file) if row and not row[0].lstrip().startswith("#")]
    except (OSError, UnicodeDecodeError) as error:
        raise InputError(f"--manifest {manifest}: cannot read it ({getattr(error, 'strerror', None) or error})") from None
    for number, row in enumerate(rows, start=1):
        if number == 1 and row[0].strip().lower() in ("image", "path", "file"):
            continue
        if len(row) < 2:
            raise InputError(f"--manifest {manifest}, row {number}: expected image,sigma, got {','.join(row)!r}")
        try:
            value = float(row[1])
        except ValueError:
            raise InputError(f"--manifest {manifest}, row {number}: sigma {row[1]!r} is not a number") from None
        if not (math.isfinite(value) and value > 0):
            raise InputError(f"--manifest {manifest}, row {number}: sigma must be positive, got {row[1]!r}")
        path = row[0].strip()
        paths.append(path if os.path.isabs(path) else os.path.join(base, path))
        sigmas.append(value)
    if not paths:
        raise InputError(f"--manifest {manifest}: no image,sigma rows")
    return paths, sigmas


def _inputs(inputs, manifest, sigma, stage):
    """The image paths and their sigmas (NaN at --stage contour without --sigma)."""
    if manifest:
        if inputs or sigma:
            raise InputError("give either --manifest or INPUTS with --sigma, not both")
        return _read_manifest(manifest)
    if not inputs:
        raise InputError("no input: give one or more images, contour files, folders or glob patterns")
    if len(sigma) > 1:
        if len(sigma) != len(inputs):
            raise InputError(f"give --sigma once, or once per input ({len(inputs)} inputs, {len(sigma)} --sigma)")
        pairs = [(path, value) for item, value in zip(inputs, sigma) for path in _expand(item)]
        return [p for p, _ in pairs], [s for _, s in pairs]
    paths = [path for item in inputs for path in _expand(item)]
    return paths, [sigma[0] if sigma else math.nan] * len(paths)


def _plot_names(plot_path, paths):
    """One PNG per image: the given name, or for several images FILE_<image stem>.png (plus the index
    where two images share a stem)."""
    if not plot_path or len(paths) == 1:
        return [plot_path] * len(paths)
    stem, suffix = os.path.splitext(plot_path)
    stems = [os.path.splitext(os.path.basename(path))[0] for path in paths]
    unique = len(set(stems)) == len(stems)
    return [f"{stem}_{name}{suffix}" if unique else f"{stem}_{index:04d}_{name}{suffix}"
            for index, name in enumerate(stems)]


def _tasks(paths, sigmas, gamma, thickness, poisson, model, stage, pixel_size, roi, plots, options, frames):
    """One FitTask per image or video frame; ``plots`` is (--plot, --debug-plot), each named per image."""
    from capsule_elastometry.fitting.pipeline import FitTask

    inputs = _frames_of(paths, sigmas, frames)
    labels = [path if frame is None else "{0}_frame{2:06d}{1}".format(*os.path.splitext(path), frame)
              for path, frame, _ in inputs]
    fit_plots, debug_plots = (_plot_names(plot, labels) for plot in plots)
    return [FitTask(path=path, sigma=value, gamma=gamma, model=model, stage=stage, thickness=thickness,
                    poisson=poisson, pixel_size=pixel_size, roi=roi, plot=plot, debug_plot=debug, frame=frame,
                    **options)
            for (path, frame, value), plot, debug in zip(inputs, fit_plots, debug_plots)]


def _frames_of(paths, sigmas, frames):
    """(path, frame or None, sigma) per task: every selected frame of a video, each other input once."""
    from capsule_elastometry.contour import ImageError
    from capsule_elastometry.contour.video import frame_count, is_video

    inputs = []
    for path, value in zip(paths, sigmas):
        if not is_video(path):
            inputs.append((path, None, value))
            continue
        try:
            count = frame_count(path)
        except ImageError as error:
            raise InputError(str(error)) from None
        selected = range(count)[frames] if frames is not None else range(count)
        if not selected:
            raise InputError(f"{path}: --frames selects none of its {count} frames")
        inputs.extend((path, index, value) for index in selected)
    if frames is not None and all(frame is None for _, frame, _ in inputs):
        raise InputError("--frames selects frames of video inputs (.avi, .mp4, ...), and none was given")
    return inputs


# ------------------------------------------------------------------------------ running


def _store(hdf5_path, command_line, tasks):
    from capsule_elastometry.fitting.fit_store import FitStore

    if not hdf5_path:
        return None
    try:
        return FitStore(hdf5_path, command_line=command_line, settings=tasks[0].settings() if tasks else None)
    except ValueError as error:
        raise InputError(str(error)) from None


@contextlib.contextmanager
def _writing(store, hdf5_path):
    """Close the store (if any) however the run ends; an OSError writing it is a one-line error."""
    try:
        with store if store is not None else contextlib.nullcontext():
            yield
    except OSError as error:
        raise InputError(f"cannot write HDF5 file {hdf5_path!r}: {error.strerror or error}") from None


def _run(tasks, jobs, dask_address, store, resume, quiet):
    show = not quiet and len(tasks) > 1
    with click.progressbar(length=len(tasks), label="fitting", file=sys.stderr, show_pos=True, show_eta=True,
                           item_show_func=lambda rate: rate) if show else _NoProgress() as bar:
        rate = _Rate()
        return _batch(tasks, jobs, dask_address, store, resume, lambda _: bar.update(1, rate.tick()))


def _batch(tasks, jobs, dask_address, store, resume, on_result):
    """The batch on the local pool of --jobs, or on the dask cluster of --dask."""
    from capsule_elastometry.fitting.batch import run_batch, run_parallel

    if dask_address is None:
        return run_parallel(tasks, jobs, store, resume, on_result=on_result)
    from capsule_elastometry.fitting.distributed import DaskUnavailable, dask_executor

    try:
        with dask_executor(dask_address, workers=jobs if jobs > 1 else None) as executor:
            return run_batch(tasks, executor, store, resume, on_result)
    except DaskUnavailable as error:
        raise InputError(f"--dask: {error}") from None


class _Rate:
    """Images per second since the batch started, for the progress bar (ETA is click's own)."""

    def __init__(self):
        self.start, self.count = time.perf_counter(), 0

    def tick(self) -> str:
        self.count += 1
        return f"{self.count / max(time.perf_counter() - self.start, 1e-9):.2f} images/s"


class _NoProgress:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def update(self, steps, current_item=None):
        pass


def _joint(tasks, results, gamma, model, thickness, poisson, pixel_size, store):
    from capsule_elastometry.fitting.batch import run_joint, store_entry

    result = run_joint(tasks, results, gamma=gamma, model=model, thickness=thickness, poisson=poisson,
                       pixel_size=pixel_size)
    if store is not None:
        store.append(store_entry(result))
    return result


# ------------------------------------------------------------------------------ output


def _summary(results, joint_result, stage, report):
    """Print the terminal summary of the run (`format_summary`) to ``report``, if there is one."""
    from capsule_elastometry.fitting.report import format_summary

    summary = format_summary(results, joint_result, stage)
    if summary:
        click.echo(summary, file=report)


def _write_json(json_path, results, joint_result, report, quiet):
    from capsule_elastometry.io import json_format

    if not json_path:
        return
    records = [result.record for result in results]
    if joint_result is not None:
        records.append(joint_result.record)
    data = records[0] if len(records) == 1 else records
    if json_path == "-":
        click.echo(json_format.json_text(data), nl=False)
    else:
        write_output(json_path, "JSON", lambda: json_format.write_json(json_path, data), report, quiet)


def _finish(ctx, results, joint_result):
    """Exit 0, or exit 1 after one stderr line per fit that did not converge; a failed image, or a batch
    with failures, raises its one-line error instead."""
    from capsule_elastometry.fitting.report import input_label

    fits = results + ([joint_result] if joint_result is not None else [])
    for result in fits:
        if result.status == "not_converged":
            click.echo(not_converged(input_label(result), result.message), err=True)
    failed = [result for result in fits if result.status != "ok"]
    if len(fits) > 1 and failed:
        raise Failed(f"{len(failed)} of {len(fits)} fits failed or did not converge "
                     f"(first: {failed[0].path}: {failed[0].message})")
    if failed and failed[0].status == "failed":
        result = failed[0]
        error = InputError if result.failure == "input" else Failed
        raise error(result.message if result.message.startswith(result.path) else f"{result.path}: {result.message}")
    if failed:
        ctx.exit(EXIT_NOT_CONVERGED)


if __name__ == "__main__":
    main()
