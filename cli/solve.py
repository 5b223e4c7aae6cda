"""`capsule-solve`: the forward shape of a capsule at a liquid-liquid interface.

A thin layer over `capsule_elastometry`: it parses options, calls the solver
and the writers, and turns bad input into one line on stderr. Heavy modules
(the numba-compiled solver, h5py, matplotlib) are imported inside `main` so
that ``capsule-solve --help`` answers at once.

Exit codes: 0 solved, 1 a solve did not converge (outputs still written),
2 bad input or an output that cannot be written.
"""

from __future__ import annotations

import math
import re
import sys

import click

from capsule_elastometry.shape.laws import LAWS

from .common import (EXIT_NOT_CONVERGED, InputError, OutputPath, announce_compilation, command, command_line,
                     hdf5_option, json_option, not_converged, option_names, plot_option, quiet_option, write_output)

PLOT_SUFFIXES = (".png", ".pdf", ".svg")


class SigmaValues(click.ParamType):
    """One number, a list ``a,b,c`` or an inclusive range ``start:stop:count``.

    Converts to a float for one number and to a tuple of floats for a list or
    a range (a sweep, even of one value).
    """

    name = "SIGMA"

    def convert(self, value, param, ctx):
        if isinstance(value, (float, tuple)):
            return value
        text = str(value).strip()
        if ":" in text:
            return self._range(text, param, ctx)
        if "," in text:
            return tuple(self._number(item, param, ctx) for item in text.split(",") if item.strip())
        return self._number(text, param, ctx)

    def _range(self, text, param, ctx):
        parts = text.split(":")
        if len(parts) != 3:
            self.fail(f"a range is start:stop:count, got {text!r}", param, ctx)
        start, stop = (self._number(part, param, ctx) for part in parts[:2])
        try:
            count = int(parts[2])
        except ValueError:
            self.fail(f"the count of a range start:stop:count must be an integer, got {parts[2]!r}", param, ctx)
        if count < 2:
            self.fail(f"the count of a range start:stop:count must be at least 2, got {count}", param, ctx)
        import numpy
        return tuple(float(value) for value in numpy.linspace(start, stop, count))

    def _number(self, text, param, ctx):
        try:
            number = float(text)
        except ValueError:
            self.fail(f"not a number: {text.strip()!r}", param, ctx)
        if not math.isfinite(number):
            self.fail(f"must be finite, got {text.strip()!r}", param, ctx)
        return number


@command("capsule-solve")
@click.option("--model", required=True, type=click.Choice(["liquid", "membrane", "shell"]),
              help="liquid (Laplace-Young), membrane (Hookean, no bending) or shell (Hookean with bending).")
@click.option("--sigma", required=True, type=SigmaValues(),
              help="Interface tension (load), N/m: a value, a list 0.1,0.2,0.5 or a range start:stop:count "
                   "(inclusive, e.g. 0:1:21) solved by continuation.")
@click.option("--gamma", type=float, default=None,
              help="Capsule-liquid surface tension, N/m, the same with both liquids (default 0).")
@click.option("--gamma-a", type=float, default=None, help="Capsule tension with the lower liquid A, N/m.")
@click.option("--gamma-b", type=float, default=None,
              help="Capsule tension with the upper liquid B, N/m (asymmetric interface).")
@click.option("--young", type=float, default=0.0, help="2D Young's modulus Y_2D, N/m (membrane, shell).")
@click.option("--bending", type=float, default=0.0, help="Bending modulus E_B, N m (shell).")
@click.option("--poisson", type=float, default=0.5, show_default=True, help="2D Poisson ratio, in (-1, 1).")
@click.option("--law", type=click.Choice(list(LAWS)), default="hooke", show_default=True,
              help="Stretching law (membrane, shell); --young is its small-strain modulus. neo-hookean and "
                   "mooney-rivlin need --poisson 0.5, skalak 0 < nu < 1.")
@click.option("--mooney-rivlin-psi", type=float, default=1.0, show_default=True,
              help="Mooney-Rivlin fraction psi of the neo-Hookean term, in [0, 1] (1: neo-Hookean).")
@click.option("--radius", type=float, default=1.0, show_default=True,
              help="Rest radius R0, m (it matters under gravity).")
@click.option("--gravity", type=float, default=None,
              help="Gravitational acceleration g, m/s^2 (e.g. 9.81): hydrostatic pressures, the meniscus and the "
                   "force balance; needs the three densities.")
@click.option("--density-lower", type=float, default=None, help="Density rho_A of the lower liquid A, kg/m^3.")
@click.option("--density-upper", type=float, default=None, help="Density rho_B of the upper liquid B, kg/m^3.")
@click.option("--density-inside", type=float, default=None, help="Density rho_C of the capsule's content, kg/m^3.")
@json_option()
@hdf5_option("the contours and scalars")
@plot_option(PLOT_SUFFIXES, "the profiles")
@click.option("--render", "render_path", type=OutputPath(suffixes=(".png", ".tif", ".tiff")),
              help="Render the shape as a synthetic side-view image (PNG or TIFF; single --sigma only).")
@click.option("--render-radius", type=float, default=150.0, show_default=True, help="Rendered R0, px.")
@click.option("--render-size", default="640x400", show_default=True, help="Rendered image size WIDTHxHEIGHT, px.")
@click.option("--render-appearance", type=click.Choice(["dark", "rim"]), default="dark", show_default=True,
              help="Dark silhouette, or bright interior inside a dark rim.")
@click.option("--render-rim-width", type=float, default=4.0, show_default=True, help="Rim width, px.")
@click.option("--render-blur", type=float, default=1.5, show_default=True, help="Gaussian blur sd, px.")
@click.option("--render-noise", type=float, default=0.02, show_default=True,
              help="Noise sd as a fraction of the background-capsule contrast.")
@click.option("--render-tilt", type=float, default=0.0, show_default=True, help="Interface tilt, rad (clockwise).")
@click.option("--render-line-width", type=float, default=2.0, show_default=True, help="Interface line width, px.")
@click.option("--render-illumination", type=float, default=0.0, show_default=True,
              help="Relative illumination gradient across the image.")
@click.option("--render-specks", type=int, default=0, show_default=True, help="Number of dust specks.")
@click.option("--render-bit-depth", type=click.Choice(["8", "16"]), default="8", show_default=True)
@click.option("--render-seed", type=int, default=0, show_default=True, help="Seed of noise and specks.")
@quiet_option()
@click.pass_context
def main(ctx, model, sigma, gamma, gamma_a, gamma_b, young, bending, poisson, law, mooney_rivlin_psi, radius, gravity,
         density_lower, density_upper, density_inside, json_path, hdf5_path, plot_path, render_path,
         render_radius, render_size, render_appearance, render_rim_width, render_blur, render_noise, render_tilt,
         render_line_width, render_illumination, render_specks, render_bit_depth, render_seed, quiet):
    """Solve the shape of a capsule adsorbed at a liquid-liquid interface.

    Any consistent units (SI by convention); with --radius 1 --young 1 all is
    dimensionless. Example:

        capsule-solve --model shell --sigma 0.5 --gamma 0.1 --young 1 --bending 1e-3

    Asymmetric interface (the contact line sits at the free-energy minimum):

        capsule-solve --model shell --sigma 1 --gamma-a 0.5 --gamma-b 0.1 --young 1 --bending 1e-3

    Under gravity, SI units (a 1 mm capsule, water below, oil above):

    \b
        capsule-solve --model shell --sigma 0.03 --gamma 0.005 --young 0.05
          --bending 5e-11 --radius 1e-3 --gravity 9.81 --density-lower 1000
          --density-upper 800 --density-inside 1100
    """
    from capsule_elastometry.shape_output import records as export
    from capsule_elastometry.shape.parameters import ShapeParameters

    sweep = isinstance(sigma, tuple)
    sigmas = sigma if sweep else (sigma,)
    if gamma is not None and (gamma_a is not None or gamma_b is not None):
        raise InputError("--gamma is the symmetric shorthand: give either --gamma or --gamma-a/--gamma-b")
    lower = gamma if gamma is not None else (gamma_a if gamma_a is not None else 0.0)
    weight = _gravity_parameters(gravity, density_lower, density_upper, density_inside)
    try:
        points = [ShapeParameters(model, value, surface_tension=lower, young_modulus=young, bending_modulus=bending,
                                  poisson=poisson, radius=radius, surface_tension_b=gamma_b, law=law,
                                  mooney_rivlin_psi=mooney_rivlin_psi, **weight) for value in sigmas]
    except ValueError as error:
        raise InputError(option_names(str(error))) from None
    if not points:
        raise InputError("--sigma: no values given")
    render_settings = None
    if render_path:
        if sweep:
            raise InputError("--render needs a single --sigma value, not a sweep")
        render_settings = _render_settings(render_radius, render_size, render_appearance, render_rim_width,
                                           render_blur, render_noise, render_tilt, render_line_width,
                                           render_illumination, render_specks, render_bit_depth, render_seed)

    from capsule_elastometry.shape.solver import SolverSettings, solve_shape, solve_sweep

    announce_compilation(quiet)

    settings = SolverSettings()
    report = sys.stderr if json_path == "-" else sys.stdout
    if sweep:
        solutions = _sweep(points[0], sigmas, settings, solve_sweep, quiet)
    else:
        solutions = [solve_shape(points[0], settings)]
    if not quiet:
        click.echo(export.format_table(solutions) if sweep else export.format_summary(solutions[0]), file=report)

    _write_outputs(solutions, sweep, settings, command_line(ctx), json_path, hdf5_path, plot_path, report, quiet)
    if render_path and solutions[0].success:
        _render(solutions[0], render_settings, render_path, report, quiet)
    elif render_path:
        click.echo(f"not rendered: {render_path}: no converged shape", err=True)
    failed = [solution for solution in solutions if not solution.success]
    for solution in failed:
        click.echo(not_converged(f"sigma = {solution.parameters.sigma:g}", solution.message), err=True)
    if failed:
        ctx.exit(EXIT_NOT_CONVERGED)


def _gravity_parameters(gravity, density_lower, density_upper, density_inside) -> dict:
    """The gravity keywords of `ShapeParameters` from the options ({} without --gravity)."""
    densities = dict(density_lower=density_lower, density_upper=density_upper, density_inside=density_inside)
    if gravity is None:
        given = [name for name, value in densities.items() if value is not None]
        if given:
            raise InputError(f"--{given[0].replace('_', '-')} acts only under gravity: add --gravity G")
        return {}
    missing = [name for name, value in densities.items() if value is None]
    if missing:
        raise InputError("--gravity needs --density-lower, --density-upper and --density-inside "
                         f"(missing --{missing[0].replace('_', '-')})")
    return dict(gravity=gravity, **densities)


def _sweep(parameters, sigmas, settings, solve_sweep, quiet):
    if quiet:
        return solve_sweep(parameters, sigmas, settings)
    with click.progressbar(length=len(sigmas), label=f"Solving {len(sigmas)} values of sigma",
                           file=sys.stderr,
                           item_show_func=lambda s: None if s is None else f"sigma = {s.parameters.sigma:.4g}") as bar:
        return solve_sweep(parameters, sigmas, settings, progress=lambda solution: bar.update(1, solution))


def _write_outputs(solutions, sweep, settings, command_line, json_path, hdf5_path, plot_path, report, quiet):
    from capsule_elastometry.io import json_format
    from capsule_elastometry.shape_output import records as export

    records = [export.solution_record(solution) for solution in solutions]
    data = records if sweep else records[0]
    if json_path == "-":
        click.echo(json_format.json_text(data), nl=False)
    elif json_path:
        write_output(json_path, "JSON", lambda: json_format.write_json(json_path, data), report, quiet)
    if hdf5_path:
        from capsule_elastometry.shape_output.hdf5 import write_solutions_hdf5
        write_output(hdf5_path, "HDF5", lambda: write_solutions_hdf5(hdf5_path, solutions, command_line, settings),
               report, quiet)
    if plot_path:
        from capsule_elastometry.shape_output.figures import plot_profiles
        write_output(plot_path, "plot", lambda: plot_profiles(solutions, plot_path), report, quiet)


def _render_settings(radius, size, appearance, rim_width, blur, noise, tilt, line_width, illumination, specks,
                     bit_depth, seed):
    """(ImageGeometry, Appearance) from the --render-* options; bad values are one-line errors."""
    from capsule_elastometry.imaging.rendering import Appearance, ImageGeometry

    match = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", size)
    if not match:
        raise InputError(f"--render-size must be WIDTHxHEIGHT in px, got {size!r}")
    try:
        geometry = ImageGeometry(rest_radius=radius, width=int(match.group(1)), height=int(match.group(2)),
                                 tilt=tilt)
        look = Appearance(kind=appearance, rim_width=rim_width, blur=blur, noise=noise, line_width=line_width,
                          illumination=illumination, specks=specks, bit_depth=int(bit_depth), seed=seed)
    except ValueError as error:
        names = {"rest_radius": "render-radius", "width": "render-size", "height": "render-size",
                 "kind": "render-appearance", "bit_depth": "render-bit-depth"}
        message = re.sub(r"`(\w+)`", lambda m: f"--{names.get(m.group(1), 'render-' + m.group(1).replace('_', '-'))}",
                         str(error))
        raise InputError(message) from None
    return geometry, look


def _render(solution, settings, path, report, quiet):
    from capsule_elastometry.imaging.rendering import render_shape, write_image

    geometry, look = settings
    rendered = render_shape(solution, geometry, look)
    write_output(path, "image", lambda: write_image(path, rendered.image), report, quiet)


if __name__ == "__main__":
    main()
