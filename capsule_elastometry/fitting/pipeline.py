"""One image through the whole elastometry pipeline: load, extract, estimate, fit, record.

`FitTask` says what to do with one image; `run_task` does it and returns a
`TaskResult` of plain data (a record for JSON, arrays for HDF5, the status), so
that it can run in another process and travel back by pickling. Bad input and
images without a usable contour become a 'failed' result with the reason, a
fit that does not converge a 'not_converged' one; `run_task` raises only on
programming errors.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from dataclasses import asdict, dataclass, field
from functools import lru_cache


__all__ = ["FitTask", "TaskResult", "run_task", "task_key", "CONTOUR_SUFFIXES"]

CONTOUR_SUFFIXES = (".csv", ".txt")
MODELS = ("shell", "membrane", "auto")
#: the `FitTask.law` that fits every law and compares them
COMPARE = "compare"
STAGES = ("contour", "estimate", "full")


#: options that help the extractor (`contour.extract_contour`), off by default
EXTRACTION_HINTS = ("interface_y", "interface_tilt", "invert")
#: the options of a fit with gravity, off by default
GRAVITY_OPTIONS = ("gravity", "density_lower", "density_upper", "density_inside", "sigma_free")


@dataclass(frozen=True)
class FitTask:
    """One image and the options of its fit.

    Attributes
    ----------
    path : str
        Image (PNG/TIFF/JPEG) or contour file (CSV).
    sigma : float
        Interface tension, N/m.
    gamma : float or None
        Capsule-liquid tension, N/m; None: fitted.
    model : {'shell', 'membrane', 'auto'}
        'auto': shell, or membrane when the rim is not resolved.
    stage : {'contour', 'estimate', 'full'}
    thickness : float or None
        Shell thickness (m with a pixel size, else px): fixes E_B / (Y_2D R0^2).
    poisson : float
    pixel_size : float or None
        m per px.
    roi : tuple (x, y, width, height) or None
    plot : str or None
        PNG to write the fit overlay to.
    frame : int or None
        Frame index when ``path`` is a video (read alone, in the worker).
    law : str
        Stretching law of the model shapes (`shape.laws.LAWS`), or 'compare' to
        fit under every law and report which the residuals prefer.
    mooney_rivlin_psi : float
        The Mooney-Rivlin fraction psi (law 'mooney-rivlin').
    interface_y, interface_tilt, invert
        Hints for the extractor (`contour.extract_contour`): the interface's y
        (px) at the middle column and its tilt (rad), a bright capsule on a
        dark background.
    debug_plot : str or None
        PNG to draw the extractor's stages to (`contour.debug_plot`), also when it fails.
    gravity, density_lower, density_upper, density_inside : float or None
        Fit with gravity (docs/gravity.md section 14): g (m s^-2) and the densities of
        the lower and the upper liquid and of the capsule's content (kg m^-3); needs
        ``pixel_size``. At ``stage`` 'contour' the contour and sigma from its meniscus;
        at 'estimate' the weightless closed forms, warned of, with sigma from the
        meniscus and the Bond numbers.
    sigma_free : bool
        Under gravity: fit sigma too, with the meniscus (``sigma`` is then ignored); at
        ``stage`` 'estimate' sigma from the meniscus alone is the estimates' sigma.
    """

    path: str
    sigma: float
    gamma: float | None = None
    model: str = "auto"
    stage: str = "full"
    thickness: float | None = None
    poisson: float = 0.5
    pixel_size: float | None = None
    roi: tuple | None = None
    plot: str | None = None
    frame: int | None = None
    law: str = "hooke"
    mooney_rivlin_psi: float = 1.0
    interface_y: float | None = None
    interface_tilt: float | None = None
    invert: bool = False
    debug_plot: str | None = None
    gravity: float | None = None
    density_lower: float | None = None
    density_upper: float | None = None
    density_inside: float | None = None
    sigma_free: bool = False

    def settings(self) -> dict:
        """The options that change the result (the resume key hashes these with the file).

        The extraction hints and the gravity options are left out while unset, so
        that the keys of stores written before they existed stay the same.
        """
        options = asdict(self)
        for output in ("path", "plot", "debug_plot"):
            options.pop(output)
        for hint in EXTRACTION_HINTS:
            if options[hint] in (None, False):
                options.pop(hint)
        for name in GRAVITY_OPTIONS:
            if options[name] is None or options[name] is False:
                options.pop(name)
        return options


@dataclass(frozen=True)
class TaskResult:
    """What `run_task` returns: status 'ok', 'not_converged' or 'failed', record and arrays."""

    path: str
    status: str
    message: str
    record: dict
    arrays: dict = field(default_factory=dict)
    key: str = ""
    contour: object = None  # the ContourResult, for a joint fit afterwards
    failure: str = ""  # for status 'failed': 'input' (bad file or option), 'image' (no usable contour), 'internal'


class TaskError(ValueError):
    """Bad input of one task: the image fails with this message."""


def _input_digest(task) -> str:
    """SHA-256 of the task's input: the file's bytes, or a video frame's decoded pixels.

    A frame is hashed by its pixels, not by the whole video, which would be read
    again for every frame of a long sequence.
    """
    if task.frame is None:
        return _file_digest(task.path)
    try:
        return hashlib.sha256(_video_frame(task.path, task.frame)[0].tobytes()).hexdigest()
    except TaskError:
        return "unreadable"


def _file_digest(path) -> str:
    from .fit_store import file_hash

    try:
        return file_hash(path)
    except OSError:
        return "unreadable"


def task_key(task: FitTask, digest: str | None = None) -> str:
    """Resume key: SHA-256 of the path as given, the input (`_input_digest`) and the options that change the result.

    The path counts so that identical frames of a video keep one entry each.
    ``digest`` is the file's SHA-256 if already known (the file is not read again).
    """
    options = json.dumps(task.settings(), sort_keys=True)
    digest = _input_digest(task) if digest is None else digest
    return hashlib.sha256(f"{task.path}\n{digest}\n{options}".encode()).hexdigest()


def run_task(task: FitTask) -> TaskResult:
    """Run one image through extraction, stage-1 estimates and (``stage='full'``) the shape fit.

    Parameters
    ----------
    task : FitTask

    Returns
    -------
    TaskResult
        Never raises: bad input, a bad image and even an internal error are 'failed'
        results with the reason.
    """
    from capsule_elastometry.shape.solver import single_threaded_blas

    digest = _input_digest(task)
    key = task_key(task, digest)
    try:
        with single_threaded_blas():
            result = _run(task, key)
    except TaskError as error:
        result = _failed(task, key, str(error), failure="input")
    except Exception as error:  # a bug must fail this image, not a batch of a thousand frames
        result = _failed(task, key, f"internal error, please report it: {type(error).__name__}: {error}",
                         failure="internal")
    result.record.update(input_sha256=digest, settings=task.settings())
    if task.frame is not None and result.failure != "input":
        result.record.update(frame_fields(task))
    return result


def _failed(task, key, message, contour=None, failure="image"):
    record = {"kind": "image", "source": task.path, "stage": task.stage, "converged": False, "status": "failed",
              "message": message, "warnings": []}
    return TaskResult(task.path, "failed", message, record, key=key, contour=contour, failure=failure)


def _validate(task):
    if not (isinstance(task.sigma, (int, float)) and math.isfinite(task.sigma) and task.sigma > 0) \
            and task.stage != "contour" and not task.sigma_free:
        raise TaskError(f"sigma must be a positive finite number of N/m, got {task.sigma!r}")
    if task.gamma is not None and not (math.isfinite(task.gamma) and task.gamma >= 0):
        raise TaskError(f"gamma must be a finite number >= 0 of N/m, got {task.gamma!r}")
    if task.model not in MODELS or task.stage not in STAGES:
        raise TaskError(f"model must be one of {MODELS} and stage one of {STAGES}")
    if task.thickness is not None:
        if not (math.isfinite(task.thickness) and task.thickness > 0):
            raise TaskError(f"thickness must be a positive number, got {task.thickness!r}")
        if task.model == "membrane":
            raise TaskError("a thickness applies to shells, not to the membrane model")
    if task.pixel_size is not None and not (math.isfinite(task.pixel_size) and task.pixel_size > 0):
        raise TaskError(f"pixel size must be a positive number of m, got {task.pixel_size!r}")
    _validate_law(task)
    if any(getattr(task, name) is not None and getattr(task, name) is not False for name in GRAVITY_OPTIONS):
        gravity_inputs(task)


def gravity_inputs(task):
    """The task's `Gravity`, or None without gravity (TaskError for incomplete or bad gravity options)."""
    from .gravity import Gravity

    densities = {"density_lower": task.density_lower, "density_upper": task.density_upper,
                 "density_inside": task.density_inside}
    if task.gravity is None:
        given = [name for name, value in densities.items() if value is not None] + ["sigma_free"] * task.sigma_free
        if given:
            raise TaskError(f"{_option(given[0])} acts only under gravity: give --gravity")
        return None
    missing = [name for name, value in densities.items() if value is None]
    if missing:
        raise TaskError(f"--gravity needs all three densities: missing {', '.join(map(_option, missing))}")
    if task.pixel_size is None:
        raise TaskError("--gravity needs --pixel-size: with gravity the capsule's size in m matters")
    if task.sigma_free and task.stage == "contour":
        raise TaskError("--sigma free applies to --stage full or estimate (at --stage contour sigma from the "
                        "meniscus is reported anyway)")
    try:
        return Gravity(task.gravity, *densities.values(), task.pixel_size)
    except ValueError as error:
        text = str(error)
        for name in ("gravity", *densities):
            text = text.replace(f"`{name}`", _option(name))
        raise TaskError(text.replace("`pixel_size`", "--pixel-size")) from None


def _option(name):
    """The command-line spelling of a `FitTask` field."""
    return "--sigma free" if name == "sigma_free" else "--" + name.replace("_", "-")


def _validate_law(task):
    from capsule_elastometry.shape.laws import LAWS

    if task.law != COMPARE and task.law not in LAWS:
        raise TaskError(f"law must be one of {', '.join(LAWS)} or {COMPARE}, got {task.law!r}")
    if task.law != COMPARE:
        try:
            LAWS[task.law].check(task.poisson, task.mooney_rivlin_psi)
        except ValueError as error:
            raise TaskError(str(error).replace("`", "")) from None


@lru_cache(maxsize=2)
def _video_frame(path, index):
    """(frame, time stamp) of a video, decoded once per task (extraction, hash and plot share it)."""
    from capsule_elastometry.contour import ImageError
    from capsule_elastometry.contour.video import read_frame

    try:
        return read_frame(path, index)
    except ImageError as error:
        raise TaskError(str(error)) from None


def image_source(task: FitTask):
    """What `load_image` reads for the task: its file, or its frame of a video (TaskError if unreadable)."""
    return task.path if task.frame is None else _video_frame(task.path, task.frame)[0]


def frame_fields(task: FitTask) -> dict:
    """The frame index and time stamp (s, from the file's frame rate) of a video task; {} otherwise."""
    if task.frame is None:
        return {}
    return {"frame": task.frame, "time_s": _video_frame(task.path, task.frame)[1]}


def extract(task: FitTask, contact_rounding=0.0):
    """The ContourResult of the task's image, video frame or contour file (TaskError on bad input), the contact
    curves rounded with ``contact_rounding`` px (`contour.extract_contour`)."""
    from capsule_elastometry.contour import ImageError, extract_contour, read_contour_file

    if not os.path.isfile(task.path):
        raise TaskError(f"{task.path}: no such file")
    try:
        if os.path.splitext(task.path)[1].lower() in CONTOUR_SUFFIXES:
            if task.roi is not None or any(getattr(task, hint) not in (None, False) for hint in EXTRACTION_HINTS):
                raise TaskError("--roi, --interface-y, --interface-tilt and --invert apply to images, "
                                "not to contour files")
            return read_contour_file(task.path)
        stages = {}
        result = extract_contour(image_source(task), roi=task.roi, interface_y=task.interface_y,
                                 interface_tilt=task.interface_tilt, invert=task.invert, stages=stages,
                                 contact_rounding=contact_rounding)
        return _debug_plot(task, stages, result) if task.debug_plot else result
    except ImageError as error:
        raise TaskError(str(error)) from None
    except ValueError as error:
        raise TaskError(str(error).replace("`roi`", "the region of interest (--roi)")) from None


def _debug_plot(task, stages, result):
    """Draw the extractor's stages; a plot that cannot be written becomes a warning of the result."""
    from dataclasses import replace

    from capsule_elastometry.contour.debug_plot import plot_stages

    try:
        plot_stages(stages, result, task.debug_plot)
    except OSError as error:
        return replace(result, warnings=tuple(result.warnings) + (f"cannot write the debug plot: "
                                                                  f"{error.strerror or error}",))
    return result


def _estimate(task, contour):
    from .estimates import estimate_moduli

    try:
        return estimate_moduli(contour, task.sigma, gamma=task.gamma, thickness=task.thickness,
                               poisson=task.poisson, pixel_size=task.pixel_size)
    except ValueError as error:
        raise TaskError(str(error).replace("`", "")) from None


def _run(task, key):
    _validate(task)
    contour = extract(task)
    if not contour.success:
        return _failed(task, key, f"no usable contour: {contour.message}", contour)
    arrays = {"contour/x": contour.outline_x, "contour/y": contour.outline_y}
    gravity = gravity_inputs(task)
    if task.stage == "contour":
        record = dict(contour.record(task.pixel_size), kind="image", stage="contour", source=task.path)
        if gravity is not None:
            from .gravity import meniscus_tension

            record.update(sigma_meniscus=meniscus_tension(contour, gravity).record(),
                          gravity_parameters=gravity.record())
        _overlay(task, contour, record)
        return TaskResult(task.path, "ok", contour.message, record, arrays, key, contour)
    if gravity is not None:
        return _gravity_run(task, key, contour, arrays, gravity)
    estimate = _estimate(task, contour)
    if not estimate.success:
        return _failed(task, key, f"no stage-1 estimate: {estimate.message}", contour)
    if task.stage == "estimate":
        return _estimate_result(task, key, contour, estimate, arrays)
    return _full(task, key, contour, estimate, arrays)


def _estimate_result(task, key, contour, estimate, arrays, gravity=None):
    """The result of --stage estimate; ``gravity`` (Gravity, MeniscusTension) adds what gravity brings."""
    record = dict(estimate.record(), kind="image", source=task.path)
    if gravity is not None:
        _add_estimate_gravity(record, task, estimate, *gravity)
    if task.law != "hooke":
        record["warnings"].append(f"the closed-form estimates assume the Hookean law; --law {task.law} "
                                  "applies to the shape fit (--stage full)")
    _overlay(task, contour, record)
    return TaskResult(task.path, "ok", estimate.message, record, arrays, key, contour)


def choose_model(task, contour):
    """(model, notes): 'auto' is a shell unless the rim is not resolved, then a membrane, saying so."""
    resolved = bool(getattr(contour.profile, "edge_resolved", False))
    if task.model != "auto":
        notes = [] if resolved or task.model == "membrane" else [
            "the rim is not resolved (edge radius below ~2 px): E_B is only bounded from above"]
        return task.model, notes
    if resolved:
        return "shell", []
    return "membrane", ["model auto: the rim is not resolved (edge radius below ~2 px), so the capsule is "
                        "fitted as a membrane; E_B is reported as an upper bound from the rim curvature"]


def fixed_bending(task, contour):
    """E_B / (Y_2D R0^2) from the task's thickness, eq. eb: (H / R0)^2 / (12 (1 - nu^2)); else None."""
    if task.thickness is None:
        return None
    thickness_px = task.thickness / (task.pixel_size or 1.0)
    return (thickness_px / contour.profile.rest_radius) ** 2 / (12.0 * (1.0 - task.poisson**2))


def _gravity_run(task, key, contour, arrays, gravity):
    """Stage 1 and the fit under gravity: sigma from the meniscus alone (reported; with sigma free the
    estimates' sigma and the fit's start), the weightless closed forms (at --stage estimate the result, with
    a warning), then the shape fit of the outline and the meniscus together (with sigma free, sigma fitted too)."""
    from dataclasses import replace

    from .gravity import meniscus_tension

    tension = meniscus_tension(contour, gravity)
    if task.sigma_free and not tension.success:
        return _failed(task, key, f"--sigma free needs sigma from the meniscus: {tension.message}", contour)
    fitted = replace(task, sigma=tension.surface_tension) if task.sigma_free else task
    estimate = _estimate(fitted, contour)
    if not estimate.success:
        return _failed(task, key, f"no stage-1 estimate: {estimate.message}", contour)
    if task.stage == "estimate":
        return _estimate_result(fitted, key, contour, estimate, arrays, (gravity, tension))
    return _full(fitted, key, contour, estimate, arrays, (gravity, tension))


def _full(task, key, contour, estimate, arrays, gravity=None):
    """The shape fit; ``gravity`` (Gravity, MeniscusTension) fits under gravity and reports what it adds."""
    from .contact_rounding import refit_rounded
    from .law_comparison import compare_laws, comparison_record, preferred_law
    from .report import FitContext, fit_record

    model, notes = choose_model(task, contour)
    if task.thickness is not None and model == "membrane":
        raise TaskError("a thickness needs a resolved rim (a shell), but the rim is not resolved")
    weight = None if gravity is None else gravity[0]
    first_law = "hooke" if task.law == COMPARE else task.law
    contour, fit = refit_rounded(contour, _fit(task, contour, estimate, model, first_law, weight),
                                 lambda rounding: extract(task, rounding),
                                 lambda rounded: _fit(task, rounded, estimate, model, first_law, weight))
    arrays.update({"contour/x": contour.outline_x, "contour/y": contour.outline_y})
    context = FitContext(pixel_size=task.pixel_size, poisson=task.poisson,
                         rim_resolved=bool(contour.profile.edge_resolved), bending_bound=_bending_bound(estimate),
                         notes=tuple(contour.warnings) + tuple(notes))
    fits = None
    if task.law == COMPARE:
        # the first law's fit of this contour is the one just made
        fits = compare_laws(lambda law: fit if law == first_law else _fit(task, contour, estimate, model, law, weight),
                            task.poisson, task.mooney_rivlin_psi)
        fit = fits[preferred_law(fits)]
    record = dict(fit_record(fit, context), source=task.path, estimate=estimate.record())
    if "fit" in record:
        record["fit"]["contact_rounding_px"] = contour.contact_rounding
    if gravity is not None:
        _add_gravity(record, task, fit, *gravity)
    if fit.law != "hooke":
        record["warnings"].append(f"the stage-1 estimates are Hookean: under {fit.law} they are starting values only")
    if fits is not None:
        record["law_comparison"] = comparison_record(fits, context)
    if not fit.success:
        return TaskResult(task.path, "not_converged", fit.message, record, arrays, key, contour)
    record["warnings"] += _sanity(estimate, fit, task)
    arrays.update(_fit_arrays(fit))
    if task.plot:
        _write_plot(record, task.plot, lambda: _plot(task, contour, fit, record))
    return TaskResult(task.path, "ok", fit.message, record, arrays, key, contour)


def _fit(task, contour, estimate, model, law, gravity=None):
    """The shape fit of the task's image under one stretching law (under ``gravity``, a `Gravity`, if given)."""
    from .shape_fit import fit_shape

    return fit_shape(contour, task.sigma, task.gamma, model=model, start=_start(estimate, task, model, contour),
                     poisson=task.poisson, reduced_bending=fixed_bending(task, contour), law=law,
                     mooney_rivlin_psi=task.mooney_rivlin_psi, gravity=gravity, sigma_free=task.sigma_free)


def _add_gravity(record, task, fit, gravity, tension):
    """Add to the record what gravity brings: sigma from the meniscus alone, sigma's source, the meniscus' outputs."""
    from .gravity import gravity_outputs, measured_record, outputs_record

    record.update(measured_record(tension, gravity, "fitted" if task.sigma_free else "given"))
    if fit.success:
        record.update(outputs_record(gravity_outputs(fit, fit.sigmas[0], gravity, task.poisson)))


def _add_estimate_gravity(record, task, estimate, gravity, tension):
    """Add to a stage-1 record what gravity brings: the sigma used and its source (given, or the meniscus with
    sigma free), sigma from the meniscus alone, the Bond numbers, and the warning that the closed forms are
    weightless."""
    from .gravity import estimate_bond_numbers, measured_record, outputs_record, weightless_warning

    bond_numbers = estimate_bond_numbers(estimate, task.sigma, gravity)
    record.update(sigma=task.sigma, **measured_record(tension, gravity, "meniscus" if task.sigma_free else "given"),
                  **outputs_record(bond_numbers))
    record["warnings"].append(weightless_warning(bond_numbers))


#: stage 1 (solver table, gamma given) and the shape fit agree to ~2% on rendered images;
#: a larger gap means the outline is not what the model describes
STAGE_ONE_DISAGREEMENT = 0.1


def _sanity(estimate, fit, task):
    """A warning when the stage-1 Y_2D and the fitted one disagree (gamma given, solver table, Hooke).

    The solver table is Hookean: under another law the fitted small-strain Y_2D may
    differ from it by more than the threshold with the outline as it should be.
    """
    young = estimate.young_modulus
    if task.gamma is None or young is None or "solver table" not in young.method or fit.law != "hooke":
        return []
    gap = fit.young_modulus / young.value - 1
    if abs(gap) <= STAGE_ONE_DISAGREEMENT:
        return []
    return [f"the fitted Y_2D differs from the stage-1 estimate from the height ({young.value:.4g} N/m) by "
            f"{gap:+.0%}: check the model, the interface line and the outline in the plot"]


def _bending_bound(estimate):
    """Stage 1's upper bound of E_B (reduced, and in N m or None), or None where it is no bound."""
    reduced, physical = estimate.reduced_bending, estimate.bending_modulus
    if reduced is None or reduced.bound != "upper":
        return None
    return reduced.value, None if physical is None else physical.value


def _start(estimate, task, model, contour):
    """Starting moduli from stage 1 when gamma is given; None lets the fit scan gamma itself.

    With a thickness, stage 1's Y_2D comes from the rim curvature alone (eq. EBkappa), which
    ignores gamma (-78% to +473% at 0 < gamma <= Y_2D, docs/fit_statistics.md section 10); the
    start is then the solver table's Y_2D from the height at the E_B / (Y_2D R0^2) the thickness
    fixes (-5% to +2% there), and None (the fit's own start) where the table does not reach.
    """
    if task.gamma is None:
        return None
    fixed = fixed_bending(task, contour)
    if fixed is not None:
        from .estimates import young_from_height

        young = young_from_height(contour, task.sigma, task.gamma, fixed, task.poisson)
        return (young, fixed) if math.isfinite(young) and young > 0 else None
    young = estimate.young_modulus.value if estimate.young_modulus else math.nan
    if not (math.isfinite(young) and young > 0):
        return None
    bending = math.nan
    if estimate.bending_modulus is not None and estimate.bending_modulus.value:  # N m -> E_B / (Y R0^2)
        bending = estimate.bending_modulus.value / (young * (estimate.rest_radius**2))
    elif estimate.reduced_bending is not None and estimate.reduced_bending.value:
        bending = estimate.reduced_bending.value
    if not (math.isfinite(bending) and bending > 0):
        bending = 1e-3
    return (young, min(bending, 0.1)) if model == "shell" else (young, 1e-3)


def _fit_arrays(fit):
    """The fitted outline, residuals, covariance and the dimensionless fitted shape, for HDF5."""
    model_x, model_y = fit.model_outlines[0]
    contour = fit.solutions[0].contour
    return {"model/x": model_x, "model/y": model_y, "residuals": fit.residuals[0],
            "covariance": fit.covariance, "correlation": fit.correlation, "values": fit.values, "stderr": fit.stderr,
            "systematic": fit.systematic, "systematic_covariance": fit.systematic_covariance,
            "shape/s0": contour.s0, "shape/r": contour.r, "shape/z": contour.z, "shape/psi": contour.psi}


def _plot(task, contour, fit, record):
    from .fit_plot import plot_fit
    from .report import _formatted

    model_x, model_y = fit.model_outlines[0]
    axis_x, interface_y = fit.value("axis_x"), fit.value("interface_y")
    scale = fit.value("rest_radius")
    reach = fit.solutions[0].contact_radius * scale
    tilt = contour.interface_tilt
    rims = [(axis_x + side * reach * math.cos(tilt), interface_y + side * reach * math.sin(tilt)) for side in (-1, 1)]
    image = None if contour.source != "image" else image_source(task)
    title = (f"{os.path.basename(task.path)}: Y_2D = {_formatted(record['young_modulus']['value'], '.4g', 'N/m')}, "
             f"residual RMS {_formatted(record['residual_rms_px'], '.3f', 'px')}")
    plot_fit(task.plot, contour.outline_x, contour.outline_y, model_x, model_y, fit.residuals[0], image=image,
             rim_points=rims, interface=(axis_x, interface_y, tilt), title=title, rest_radius_px=scale)


def _overlay(task, contour, record):
    from capsule_elastometry.contour.overlay import plot_overlay

    if task.plot:
        _write_plot(record, task.plot, lambda: plot_overlay(contour, image_source(task), task.plot))


def _write_plot(record, path, draw):
    """Draw the plot; a plot that cannot be written is a warning, not a lost fit."""
    try:
        draw()
    except OSError as error:
        record["warnings"].append(f"cannot write the plot: {error.strerror or error}")
    else:
        record["plot"] = path
