"""`capsule-fit`: elastic moduli from a side-view image of a capsule at a liquid interface.

``--stage contour`` extracts the subpixel outline, the interface line, the
symmetry axis and the geometry (issue 4); ``--stage estimate`` adds the
closed-form and solver-table estimates of the moduli (issue 5, stage 1); the
full least-squares fit (``--stage full``) is refused until it exists.

Exit codes: 0 success, 1 no usable contour in the image (no line, no capsule,
several candidates, capsule cut by the border), 2 bad input (missing or
unreadable file, not an image, empty or constant image, bad options, an
output that cannot be written), 3 a stage that is not implemented yet.
"""

from __future__ import annotations

import math
import os

import sys

import click

from cli.common import InputError, OneLineErrors, OutputPath, write_output

EXIT_NO_CONTOUR = 1
EXIT_NOT_IMPLEMENTED = 3
STAGES = ("contour", "estimate", "full")
CONTOUR_SUFFIXES = (".csv", ".txt")


class NoContour(click.ClickException):
    """The image holds no usable capsule contour: one line, exit code 1."""

    exit_code = EXIT_NO_CONTOUR


class NotImplementedStage(click.ClickException):
    exit_code = EXIT_NOT_IMPLEMENTED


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


@click.command(cls=OneLineErrors, context_settings={"help_option_names": ["-h", "--help"]})
@click.argument("image", type=click.Path(dir_okay=True))
@click.option("--stage", type=click.Choice(STAGES), default="full", show_default=True,
              help="Stop after this stage: 'contour' (geometry), 'estimate' (closed-form moduli); 'full' is not "
                   "implemented yet.")
@click.option("--sigma", type=float, help="Interface tension, N/m (needed by --stage estimate).")
@click.option("--gamma", type=float, help="Capsule-liquid surface tension, N/m, if known.")
@click.option("--thickness", type=float, help="Shell thickness H (m with --pixel-size, else px).")
@click.option("--poisson", type=float, default=0.5, show_default=True, help="2D Poisson ratio.")
@click.option("--pixel-size", type=float, help="Pixel size in m: report lengths in m instead of px.")
@click.option("--roi", type=Region(), help="Region of interest x,y,width,height in px.")
@click.option("--json", "json_path", type=OutputPath(allow_dash=True), help="Write the geometry as JSON ('-': stdout).")
@click.option("--plot", "plot_path", type=OutputPath(suffixes=(".png",)),
              help="Overlay of outline, interface line and axis on the image (PNG).")
@click.option("--quiet", "-q", is_flag=True, help="No summary.")
def main(image, stage, sigma, gamma, thickness, poisson, pixel_size, roi, json_path, plot_path, quiet):
    """Extract a capsule's contour and geometry from IMAGE (PNG/TIFF/JPEG, or a CSV contour x,y or r,z).

    Example: capsule-fit capsule.png --stage contour --pixel-size 1e-7 --json out.json
    """
    if stage == "full":
        raise NotImplementedStage(f"--stage {stage}: not implemented yet (issue 5); use --stage contour or estimate")
    if stage == "estimate" and sigma is None:
        raise InputError("--stage estimate needs --sigma (the interface tension, N/m)")
    if pixel_size is not None and not (math.isfinite(pixel_size) and pixel_size > 0):
        raise InputError(f"--pixel-size must be a positive number of m, got {pixel_size!r}")
    result = _extract(image, roi)
    if not result.success:
        raise NoContour(f"{image}: {result.message}")
    record = result.record(pixel_size)
    report = sys.stderr if json_path == "-" else sys.stdout
    if stage == "estimate":
        record = _estimate(result, sigma, gamma, thickness, poisson, pixel_size)
        if not quiet:
            click.echo(_estimate_summary(record), file=report)
    elif not quiet:
        click.echo(_summary(record), file=report)
    _write_outputs(result, record, image, json_path, plot_path, report, quiet)


def _extract(image, roi):
    from capsule_elastometry.contour import ImageError, extract_contour, read_contour_file

    try:
        if os.path.splitext(image)[1].lower() in CONTOUR_SUFFIXES:
            if roi is not None:
                raise InputError("--roi applies to images, not to contour files")
            return read_contour_file(image)
        return extract_contour(image, roi=roi)
    except ImageError as error:
        raise InputError(str(error)) from None
    except ValueError as error:
        raise InputError(str(error).replace("`roi`", "--roi")) from None


def _estimate(result, sigma, gamma, thickness, poisson, pixel_size) -> dict:
    from capsule_elastometry.fitting.estimates import estimate_moduli

    try:
        estimate = estimate_moduli(result, sigma, gamma=gamma, thickness=thickness, poisson=poisson,
                                   pixel_size=pixel_size)
    except ValueError as error:
        message = str(error)
        for name in ("sigma", "gamma", "thickness", "poisson", "pixel_size"):
            message = message.replace(f"`{name}`", "--" + name.replace("_", "-"))
        raise InputError(message) from None
    if not estimate.success:
        raise NoContour(f"{result.source}: {estimate.message}")
    return estimate.record()


def _estimate_summary(record) -> str:
    units = record["units"]
    lines = [f"closed-form estimates (stage 1), lengths in {units}"]
    rows = [("Y_2D", "young_modulus"), ("Y_2D (cap theory)", "young_modulus_cap_theory"),
            ("E_B", "bending_modulus"), ("E_B (paper prefactor)", "bending_modulus_paper"),
            ("gamma", "surface_tension"), ("rim tension", "rim_tension"), ("thickness H", "thickness")]
    for label, key in rows:
        quantity = record[key]
        if quantity is None or quantity["value"] is None:
            lines.append(f"  {label:<22s} n/a")
            continue
        bound = " (upper bound)" if quantity.get("bound") == "upper" else ""
        lines.append(f"  {label:<22s} {quantity['value']:.6g} {quantity['unit']}{bound}   [{quantity['method']}]")
    for label, key, unit in (("rest radius R0", "rest_radius", units), ("height h", "height", units),
                             ("h/R0", "reduced_height", ""), ("contact radius", "contact_radius", units),
                             ("edge curvature", "edge_curvature", f"1/{units}")):
        value = record[key]
        lines.append(f"  {label:<22s} {'n/a' if value is None else f'{value:.6g}'} {unit}")
    lines += [f"  warning: {warning}" for warning in record["warnings"]]
    return "\n".join(lines)


def _summary(record) -> str:
    units = record["units"]
    lines = [f"capsule contour ({record['source']}, {record.get('appearance') or 'contour'}), lengths in {units}"]
    rows = [("rest radius R0", "rest_radius", units), ("height above interface", "height_upper", units),
            ("height below interface", "height_lower", units), ("contact radius", "contact_radius", units),
            ("edge curvature", "edge_curvature", f"1/{units}"), ("interface tilt", "interface_tilt", "rad"),
            ("axis x", "axis_x", units), ("interface y at axis", "interface_y", units),
            ("asymmetry (RMS)", "asymmetry", units)]
    for label, key, unit in rows:
        value = record[key]
        lines.append(f"  {label:<24s} {'n/a' if value is None else f'{value:.6g}'} {unit}")
    lines += [f"  warning: {warning}" for warning in record["warnings"]]
    return "\n".join(lines)


def _write_outputs(result, record, image, json_path, plot_path, report, quiet):
    from capsule_elastometry import export

    if json_path == "-":
        click.echo(export.json_text(record), nl=False)
    elif json_path:
        write_output(json_path, "JSON", lambda: export.write_json(json_path, record), report, quiet)
    if plot_path:
        from capsule_elastometry.contour.overlay import plot_overlay
        write_output(plot_path, "plot", lambda: plot_overlay(result, image, plot_path), report, quiet)


if __name__ == "__main__":
    main()
