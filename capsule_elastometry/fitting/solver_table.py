"""A table of the solver's own height and rim curvature, for closed-form-speed inversions.

The symmetric problem (gamma_A = gamma_B) in units of R0 and Y_2D depends on
s = sigma / Y_2D, g = gamma / Y_2D, b = E_B / (Y_2D R0^2) and nu. The table holds
the reduced height h / R0 and the reduced rim curvature kappa_s R0 on a grid:

* g in `GAMMAS` = 0, 0.03, 0.1, 0.3, 0.6, 1, 2, 4, 10 (coordinate log10(g + 0.01));
* s = t s_max(g) with t in [0, 1] (25 nodes, t = 0 the sphere) and
  s_max(g) = hypot(2, 0.8 g), smooth in g: sigma / Y_2D up to 2 at small g, up
  to sigma / gamma ~ 0.8 at large g (beyond ~0.87 the shell continuation stalls
  at g = 10); s_max = 2.04, 2.56, 3.78, 8.25 at g = 0.5, 2, 4, 10;
* b in `BENDINGS` = 0 (membrane), 1e-3, 1e-2 (shells); coordinate sqrt(b), the
  scale of the rim's boundary layer. Between the membrane and b = 1e-3 the height
  is interpolated linearly in sqrt(b) and the curvature extrapolated from b = 1e-3
  with the scaling kappa_s ~ b^(-1/2) (eq. kappas): outside the nodes the table is
  an approximation, and b > 1e-2 is outside it.

Building takes 27 solver sweeps (~3 s on this machine after the numba warm-up);
the table is kept in memory per process and in ``$XDG_CACHE_HOME`` (or
``~/.cache``) ``/capsule_elastometry/solver_table_<version>_nu<nu>.npz``, written
atomically; a cache that cannot be read or written is rebuilt / skipped silently.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

__all__ = ["SolverTable", "solver_table", "build_solver_table", "GAMMAS", "BENDINGS"]

TABLE_VERSION = 1
GAMMAS = (0.0, 0.03, 0.1, 0.3, 0.6, 1.0, 2.0, 4.0, 10.0)
BENDINGS = (0.0, 1e-3, 1e-2)
LOAD_FRACTIONS = tuple(np.linspace(0.0, 1.0, 25))
_GAMMA_OFFSET = 0.01

_MEMORY: dict = {}


def largest_load(gamma):
    """s_max(g) of the table's row at gamma / Y_2D = ``gamma`` (sigma / Y_2D)."""
    return np.hypot(2.0, 0.8 * np.asarray(gamma, float))


@dataclass(frozen=True)
class SolverTable:
    """h / R0 and kappa_s R0 of converged solver shapes on the grid of the module docstring.

    Attributes
    ----------
    poisson : float
    gammas, bendings, fractions : ndarray of shape (G,), (B,), (T,)
    height : ndarray of shape (B, G, T)
        h / R0 (NaN where the solver did not converge).
    curvature : ndarray of shape (B, G, T)
        kappa_s R0 (NaN for the membrane layer b = 0: a kinked rim).
    """

    poisson: float
    gammas: np.ndarray
    bendings: np.ndarray
    fractions: np.ndarray
    height: np.ndarray
    curvature: np.ndarray

    def __post_init__(self):
        from scipy.interpolate import RectBivariateSpline

        u = np.log10(self.gammas + _GAMMA_OFFSET)
        splines = []
        for layer in range(len(self.bendings)):
            pair = []
            for values in (self.height[layer], self.curvature[layer]):
                # unconverged nodes (none in the shipped grid) are filled so the spline exists;
                # `inside` refuses queries next to them
                filled = np.where(np.isfinite(values), values, np.nanmean(values) if np.isfinite(values).any() else 0.0)
                pair.append(RectBivariateSpline(u, self.fractions, filled, kx=3, ky=3))
            splines.append(pair)
        object.__setattr__(self, "_splines", splines)

    def inside(self, load, gamma, bending=0.0) -> bool:
        """True if (s, g, b) lies in the range the table covers with converged nodes."""
        if not (0 <= gamma <= self.gammas[-1] and 0 <= bending <= self.bendings[-1]):
            return False
        t = load / float(largest_load(gamma))
        if not 0 <= t <= 1:
            return False
        i = min(np.searchsorted(self.gammas, gamma), len(self.gammas) - 1)
        j = min(np.searchsorted(self.fractions, t), len(self.fractions) - 1)
        rows = slice(max(i - 1, 0), i + 1)
        cols = slice(max(j - 1, 0), j + 1)
        return bool(np.isfinite(self.height[:, rows, cols]).all())

    def _layer_values(self, load, gamma, which):
        """Each bending layer's spline ``which`` (0: height, 1: curvature) at (s, g): shape (B,) + s's shape."""
        gamma = np.asarray(gamma, float)
        u = np.log10(gamma + _GAMMA_OFFSET)
        t = np.asarray(load, float) / largest_load(gamma)
        return np.array([pair[which](u, t, grid=False) for pair in self._splines])

    def reduced_height(self, load, gamma, bending=0.0):
        """h / R0 at s = ``load``, g = ``gamma``, b = ``bending`` (all per Y_2D, R0).

        ``load`` and ``gamma`` may be arrays of one shape (the same b for all): an array then.
        """
        layers = self._layer_values(load, gamma, 0)
        root, nodes = math.sqrt(bending), np.sqrt(self.bendings)
        if layers.ndim == 1:
            return float(np.interp(root, nodes, layers))
        return np.array([np.interp(root, nodes, column) for column in layers.reshape(len(nodes), -1).T]).reshape(
            layers.shape[1:])

    def reduced_curvature(self, load, gamma, bending) -> float:
        """kappa_s R0 of a shell at s, g and b > 0 (log-log in b between shell nodes)."""
        shells = self.bendings > 0
        logs = np.log(self._layer_values(load, gamma, 1)[shells])
        log_b = np.log(self.bendings[shells])
        x = math.log(bending)
        if x <= log_b[0]:
            return float(np.exp(logs[0] - 0.5 * (x - log_b[0])))
        return float(np.exp(np.interp(x, log_b, logs)))


def build_solver_table(poisson=0.5) -> SolverTable:
    """Solve the grid of the module docstring (one continuation sweep per g and b)."""
    from capsule_elastometry.shape.parameters import ShapeParameters
    from capsule_elastometry.shape.solver import solve_sweep

    gammas, bendings, fractions = np.array(GAMMAS), np.array(BENDINGS), np.array(LOAD_FRACTIONS)
    height = np.full((len(bendings), len(gammas), len(fractions)), np.nan)
    curvature = np.full_like(height, np.nan)
    height[:, :, 0] = 1.0
    curvature[1:, :, 0] = 1.0
    for k, bending in enumerate(bendings):
        model = "shell" if bending > 0 else "membrane"
        for i, gamma in enumerate(gammas):
            loads = fractions[1:] * float(largest_load(gamma))
            start = ShapeParameters(model=model, sigma=float(loads[0]), surface_tension=float(gamma), young_modulus=1.0,
                                    bending_modulus=float(bending), poisson=float(poisson))
            for j, solution in enumerate(solve_sweep(start, loads), start=1):
                if solution.success:
                    height[k, i, j] = solution.height
                    if bending > 0 and solution.edge_curvature is not None:
                        curvature[k, i, j] = solution.edge_curvature
    return SolverTable(float(poisson), gammas, bendings, fractions, height, curvature)


def _cache_path(poisson) -> str:
    root = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(root, "capsule_elastometry", f"solver_table_v{TABLE_VERSION}_nu{poisson:.6g}.npz")


def _read(path, poisson):
    try:
        with np.load(path) as data:
            table = SolverTable(poisson, data["gammas"], data["bendings"], data["fractions"],
                                data["height"], data["curvature"])
    except (OSError, KeyError, ValueError):
        return None
    same_grid = (np.array_equal(table.gammas, GAMMAS) and np.array_equal(table.bendings, BENDINGS)
                 and np.allclose(table.fractions, LOAD_FRACTIONS))
    return table if same_grid else None


def _write(path, table):
    from capsule_elastometry.io.atomic import write_atomically

    def write(temporary):
        with open(temporary, "wb") as stream:
            np.savez(stream, gammas=table.gammas, bendings=table.bendings, fractions=table.fractions,
                     height=table.height, curvature=table.curvature)

    try:
        os.makedirs(os.path.dirname(path), exist_ok=True)
        write_atomically(path, write)
    except OSError:
        pass


def solver_table(poisson=0.5, use_file_cache=True) -> SolverTable:
    """The table for ``poisson``: from memory, else the cache file, else built (and cached)."""
    poisson = float(poisson)
    if poisson in _MEMORY:
        return _MEMORY[poisson]
    path = _cache_path(poisson)
    table = _read(path, poisson) if use_file_cache else None
    if table is None:
        table = build_solver_table(poisson)
        if use_file_cache:
            _write(path, table)
    _MEMORY[poisson] = table
    return table
