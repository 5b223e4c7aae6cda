"""`capsule-study`: regenerate the paper's parameter studies as PNG figures and HDF5 data.

    capsule-study NAME [NAME ...] --out DIR [--jobs N] [--reduced] [--quiet]
    capsule-study all --out figures --jobs 2

NAME is a study of `capsule_elastometry.studies.STUDIES` or ``all``; each writes
``DIR/NAME.png`` and ``DIR/NAME.h5`` (atomically). ``--jobs N`` runs the
independent sweeps of a study on N processes (a ProcessPoolExecutor; 1: serial,
the same numbers). A separate command rather than a subcommand of
``capsule-solve``, whose options-only interface (``capsule-solve --model ...``)
a click group would break.

Exit codes: 0 every point converged, 1 some points did not converge (outputs
still written, failures listed on stderr and in the HDF5 file), 2 bad input or
an output that cannot be written.
"""

from __future__ import annotations

import dataclasses
import os
import sys
import time

import click

from capsule_elastometry.shape.laws import LAWS

from .common import (EXIT_NOT_CONVERGED, InputError, announce_compilation, check_law, command, command_line,
                     jobs_option, not_converged, quiet_option)

#: the Poisson ratio of every study's config
STUDY_POISSON = 0.5
#: study names, kept here so that --help does not import the studies
STUDY_NAMES = ("shape-evolution", "contact-angle-height", "edge-curvature", "adsorption-energy", "stretch-profiles")


@command("capsule-study")
@click.argument("names", nargs=-1, required=True, type=click.Choice(("all",) + STUDY_NAMES), metavar="NAME...")
@click.option("--out", "output_directory", required=True, type=click.Path(file_okay=False),
              help="Output folder (created if missing) for NAME.png and NAME.h5.")
@jobs_option()
@click.option("--reduced", is_flag=True, help="The small test grids instead of the full ones.")
@click.option("--law", type=click.Choice(list(LAWS)), default="hooke", show_default=True,
              help="Stretching law of the elastic capsules (the studies run at nu = 1/2).")
@click.option("--mooney-rivlin-psi", type=float, default=1.0, show_default=True,
              help="Mooney-Rivlin fraction psi, in [0, 1] (law mooney-rivlin).")
@quiet_option()
@click.pass_context
def main(ctx, names, output_directory, jobs, reduced, law, mooney_rivlin_psi, quiet):
    """Compute the paper's studies and write NAME.png and NAME.h5 into --out.

    Studies: shape-evolution (Fig. num-solA), contact-angle-height (Fig.
    wetting_exponent A, B), edge-curvature (Fig. wetting_exponent C),
    adsorption-energy (Fig. adsorption), stretch-profiles (Fig. lambdas), or all.
    """
    names = STUDY_NAMES if "all" in names else tuple(dict.fromkeys(names))
    check_law(law, STUDY_POISSON, mooney_rivlin_psi)
    material = dict(law=law, mooney_rivlin_psi=mooney_rivlin_psi)
    _prepare(output_directory)

    from capsule_elastometry import studies

    failed = 0
    announce_compilation(quiet)
    with studies.study_executor(jobs) as executor:
        for name in names:
            failed += _run(studies, name, output_directory, reduced, material, executor, command_line(ctx), quiet)
    if failed:
        ctx.exit(EXIT_NOT_CONVERGED)


def _prepare(directory) -> None:
    try:
        os.makedirs(directory, exist_ok=True)
    except OSError as error:
        raise InputError(f"cannot create output folder {directory!r}: {error.strerror or error}") from None
    if not os.access(directory, os.W_OK | os.X_OK):
        raise InputError(f"cannot write into {directory!r}: permission denied")


def _run(studies, name, directory, reduced, material, executor, command_line, quiet) -> int:
    """Run one study with a progress bar; report; return its number of failed points."""
    config = dataclasses.replace(studies.default_config(name, reduced), **material)
    total = studies.load_study(name).total_points(config)
    start = time.perf_counter()
    try:
        if quiet:
            output = studies.run_study(name, directory, executor=executor, command_line=command_line, config=config)
        else:
            with click.progressbar(length=total, label=f"{name} ({total} points)", file=sys.stderr) as bar:
                output = studies.run_study(name, directory, executor=executor, progress=bar.update,
                                           command_line=command_line, config=config)
    except OSError as error:
        raise InputError(f"cannot write the outputs of {name} into {directory!r}: {error.strerror or error}") from None
    result = output.result
    for failure in result.failures:
        click.echo(not_converged(f"{name}: {failure.label}, sigma = {failure.parameters.sigma:g}", failure.message),
                   err=True)
    if not quiet:
        for label, reason in result.skipped:
            click.echo(f"{name}: skipped {label}: {reason}", err=True)
        if name == "edge-curvature":
            click.echo(f"{name}: {studies.load_study(name).prefactor_text(result)}")
        click.echo(f"{name}: {total} points in {time.perf_counter() - start:.1f} s, "
                   f"{len(result.failures)} failed; wrote {output.plot_path}, {output.hdf5_path}")
    return len(result.failures)


if __name__ == "__main__":
    main()
