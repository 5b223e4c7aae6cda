"""Regenerate `sample_contours/`: rendered side-view images of solved capsules, their true
outlines and profiles as CSV, and a JSON of the true parameters of each.

Usage: python scripts/make_samples.py [OUTPUT_DIRECTORY]   (default: sample_contours/)

Deterministic: fixed seeds, so a rerun reproduces the files bit for bit (given
the same library versions).
"""

from __future__ import annotations

import math
import os


from capsule_elastometry.io.atomic import write_text_atomically
from capsule_elastometry.io.json_format import write_json
from capsule_elastometry.shape.parameters import ShapeParameters
from capsule_elastometry.imaging.rendering import Appearance, ImageGeometry, render_shape, write_image
from capsule_elastometry.shape.solver import solve_shape

#: the physical set all samples share: tensions in units of Y_2D, lengths of R0
YOUNG_2D = 0.1          # N/m
REST_RADIUS = 20e-6     # m
REST_RADIUS_PX = 150.0  # px

DIMENSIONLESS = {
    "membrane": dict(model="membrane", sigma=0.5, gamma=0.1, young=1.0, poisson=0.5),
    "shell": dict(model="shell", sigma=0.5, gamma=0.1, young=1.0, bending=1e-3, poisson=0.5),
}
CLEAN = dict(noise=0.005, blur=1.2)
HARD = dict(noise=0.03, blur=2.0, illumination=0.3, vignetting=0.15, specks=8, bit_depth=16,
            background_lower=0.70, line_width=3.0, line_darkness=0.4)
SAMPLES = {
    "membrane_clean": ("membrane", dict(kind="dark", **CLEAN), dict(tilt=0.0)),
    "membrane_hard": ("membrane", dict(kind="rim", rim_width=3.0, **HARD), dict(tilt=0.02)),
    "shell_clean": ("shell", dict(kind="dark", **CLEAN), dict(tilt=0.0)),
    "shell_hard": ("shell", dict(kind="rim", rim_width=4.0, **HARD), dict(tilt=-0.03)),
}


def physical(parameters: dict) -> dict:
    """SI values of a dimensionless set (tensions in Y_2D, E_B in Y_2D R0^2)."""
    return {
        "sigma_N_per_m": parameters["sigma"] * YOUNG_2D,
        "gamma_N_per_m": parameters["gamma"] * YOUNG_2D,
        "young_2d_N_per_m": YOUNG_2D,
        "bending_modulus_N_m": parameters.get("bending", 0.0) * YOUNG_2D * REST_RADIUS**2,
        "poisson": parameters["poisson"],
        "rest_radius_m": REST_RADIUS,
        "pixel_size_m": REST_RADIUS / REST_RADIUS_PX,
    }


def make(name, model, appearance_options, geometry_options, directory, seed):
    parameters = DIMENSIONLESS[model]
    solution = solve_shape(ShapeParameters(radius=1.0, **parameters))
    if not solution.success:
        raise RuntimeError(f"{name}: {solution.message}")
    geometry = ImageGeometry(rest_radius=REST_RADIUS_PX, width=640, height=400, **geometry_options)
    appearance = Appearance(seed=seed, **appearance_options)
    rendered = render_shape(solution, geometry, appearance)
    write_image(os.path.join(directory, f"{name}.png"), rendered.image)
    _write_outline(os.path.join(directory, f"{name}_outline.csv"), rendered)
    _write_profile(os.path.join(directory, f"{name}_profile.csv"), solution)
    truth = {
        "model": model,
        "dimensionless": {**parameters, "note": "tensions in units of Y_2D, bending in Y_2D R0^2, lengths in R0"},
        "physical": physical(parameters),
        "image": {"rest_radius_px": REST_RADIUS_PX, "axis_x_px": rendered.axis_x,
                  "interface_y_px": rendered.interface_y, "interface_tilt_rad": rendered.tilt,
                  "width_px": geometry.width, "height_px": geometry.height,
                  "appearance": {key: getattr(appearance, key) for key in (
                      "kind", "rim_width", "blur", "noise", "illumination", "vignetting", "specks", "bit_depth",
                      "line_width", "line_darkness", "background_upper", "background_lower", "capsule_level",
                      "interior_level", "seed")}},
        "geometry_px": {"rest_radius": REST_RADIUS_PX, "height_upper": rendered.height_upper,
                        "height_lower": rendered.height_lower, "contact_radius": rendered.contact_radius,
                        "edge_curvature": None if solution.edge_curvature is None
                        else solution.edge_curvature / REST_RADIUS_PX},
        "solver": {"height": solution.height, "contact_radius": solution.contact_radius,
                   "edge_curvature": solution.edge_curvature, "volume": solution.volume},
    }
    write_json(os.path.join(directory, f"{name}.json"), truth)


def _write_outline(path, rendered):
    intercept = rendered.interface_y - math.tan(rendered.tilt) * rendered.axis_x
    rows = "\n".join(f"{x:.5f},{y:.5f}" for x, y in zip(rendered.outline_x, rendered.outline_y))
    text = (f"# true outline of the capsule in image px (x right, y down, pixel centres at integers)\n"
            f"# interface_y_at_x0 = {intercept:.6f}\n# interface_tilt = {rendered.tilt:.6f}\nx,y\n{rows}\n")
    write_text_atomically(path, text)


def _write_profile(path, solution):
    contour = solution.contour
    rows = "\n".join(f"{r * REST_RADIUS_PX:.6f},{z * REST_RADIUS_PX:.6f}" for r, z in zip(contour.r, contour.z))
    text = f"# true half profile in px (r >= 0, z up, z = 0 at the interface), R0 = {REST_RADIUS_PX} px\nr,z\n{rows}\n"
    write_text_atomically(path, text)


def main(directory):
    os.makedirs(directory, exist_ok=True)
    for seed, (name, (model, appearance, geometry)) in enumerate(SAMPLES.items(), 1):
        make(name, model, appearance, geometry, directory, seed)
        print(f"wrote {name}")


if __name__ == "__main__":
    import argparse

    parser = argparse.ArgumentParser(description="Regenerate the sample images, contours and truths.")
    parser.add_argument("directory", nargs="?", default=os.path.join(os.path.dirname(__file__), "..", "sample_contours"),
                        help="output folder (default: the repository's sample_contours/)")
    main(parser.parse_args().directory)
