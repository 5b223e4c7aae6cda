"""The three capsule models as data: what the solver needs to know of each.

A model is one `CapsuleModel` entry of `MODELS`: which state entries the
shooting carries across its nodes, its unknowns at the apex, its end
conditions at the equator of a symmetric capsule and its extra matching
conditions at the contact line of an asymmetric one, the sphere it starts
from, and how many shooting segments it needs. The shooting, continuation and
packaging code read these fields instead of asking which model they solve.

The compiled kernels (`_equations`, `_segments`) select the equations of a
model by its ``code``: numba's on-disk cache keys on argument types, and a
function passed as an argument gets a new type in every process (measured:
such kernels recompile on every run), so the equations cannot be passed in
as functions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ._state import MOMENT, PSI, R, SHEAR, TAU
from .laws import LAWS

HALF_ARC = 0.5 * math.pi
#: cap on the automatic segment count (E_B / tau down to ~1e-6)
MAX_SEGMENTS = 128
#: shooting segments of a membrane with gamma < 0.1 Y_2D
MEMBRANE_SEGMENTS = 4
#: a membrane's equations are singular at tau_s = 0, so its sphere needs gamma > 0
MEMBRANE_START_GAMMA = 0.05


@dataclass(frozen=True)
class CapsuleModel:
    """One capsule model of the forward problem.

    Attributes
    ----------
    name : str
        'liquid', 'membrane' or 'shell'.
    code : int
        Selects the model's equations in the compiled kernels.
    elastic : bool
        Has a rest shape and a stretching law; its tension scale is Y_2D. The
        liquid (False) has neither: its tension scale is gamma, and the arc
        length of its contact line is an unknown of the shooting.
    bends : bool
        Has bending rigidity: moment and shear equations and a smooth rim
        with an edge curvature. Without it the rim is kinked (a contact angle).
    coupled : tuple of int
        State entries the shooting continues across its inner nodes.
    apex_unknowns : tuple of str
        The unknowns at the apex, in order ('pressure' is p0).
    end_conditions : callable
        ``(last, params) -> list`` of residual columns at the equator s0 = pi/2
        of a symmetric capsule (``last``: end states, shape (B, N_STATE)); the
        volume condition is added by the shooting.
    tension_like_ends : tuple of bool
        Which end conditions are tensions (scaled by the largest tension in play).
    contact_conditions : callable
        ``(lower, upper) -> list`` of the asymmetric matching conditions beyond
        the continuity of r and the radial force balance.
    sphere_apex : callable
        ``gamma -> list``: the apex unknowns of the undeformed sphere at sigma = 0.
    start_gamma : float
        Smallest gamma/T the continuation starts from.
    segments : callable
        ``DimensionlessParameters -> int``: shooting segments per half contour.
    """

    name: str
    code: int
    elastic: bool
    bends: bool
    coupled: tuple
    apex_unknowns: tuple
    end_conditions: Callable
    tension_like_ends: tuple
    contact_conditions: Callable
    sphere_apex: Callable
    start_gamma: float
    segments: Callable

    @property
    def n_apex(self) -> int:
        """Number of apex unknowns."""
        return len(self.apex_unknowns)

    @property
    def pressure_index(self) -> int:
        """Position of p0 among the unknowns."""
        return self.apex_unknowns.index("pressure")

    @property
    def tension_scale_name(self) -> str:
        """Which input is the tension unit T of the dimensionless problem."""
        return "young_modulus" if self.elastic else "surface_tension"


def _shell_segments(params) -> int:
    """Segments of length ~5 xi for the bending boundary layer xi = sqrt(E_B / tau).

    The shape equations carry modes growing like exp(s / xi); segments of
    length ~5 xi keep the growth per segment near e^5 ~ 150, which Newton's
    method handles comfortably. The tension tau is the larger of the loads'
    and that of the capsule inflated to its volume (an inflated sphere's
    isotropic tension, which an elastic capsule at V = V0 does not have).
    """
    tension = max(params.gamma + abs(params.sigma), _inflation_tension(params), 0.05)
    xi = min(math.sqrt(params.reduced_bending / tension), params.reduced_bending**0.25)
    return int(min(MAX_SEGMENTS, max(1, math.ceil(HALF_ARC / (5.0 * xi)))))


def _inflation_tension(params) -> float:
    """Isotropic tension of the capsule's rest sphere blown up to its volume (gamma at V = V0)."""
    if params.volume_ratio == 1.0:
        return params.gamma
    law = LAWS[params.law]
    return law.isotropic_tension(params.volume_ratio ** (1.0 / 3.0), params.gamma, params.poisson,
                                 params.mooney_rivlin_psi)


def _membrane_segments(params) -> int:
    """Four segments below gamma = 0.1 Y_2D, one above.

    A membrane at small gamma is sensitive to its apex values (shooting
    Jacobian entries ~1e4 at gamma = 0, sigma = 0.05): four segments made every
    load from sigma = 0.01 to 2 converge where one failed, while for
    gamma >= 0.1 a single segment converges from the sphere in one step.
    """
    return MEMBRANE_SEGMENTS if params.gamma < 0.1 else 1


def _no_conditions(lower, upper) -> list:
    return []


LIQUID = CapsuleModel(
    name="liquid", code=0, elastic=False, bends=False,
    coupled=(R, PSI),
    apex_unknowns=("pressure", "contact_arc"),
    end_conditions=lambda last, p: [2.0 * p.gamma * np.cos(last[:, PSI]) - p.sigma],
    tension_like_ends=(True,),
    contact_conditions=_no_conditions,
    sphere_apex=lambda gamma: [2.0 * gamma, HALF_ARC],
    start_gamma=0.0,
    segments=lambda params: 1,
)
MEMBRANE = CapsuleModel(
    name="membrane", code=1, elastic=True, bends=False,
    coupled=(R, PSI, TAU),
    apex_unknowns=("stretch", "pressure"),
    end_conditions=lambda last, p: [2.0 * last[:, TAU] * np.cos(last[:, PSI]) - p.sigma],
    tension_like_ends=(True,),
    contact_conditions=_no_conditions,
    sphere_apex=lambda gamma: [1.0, 2.0 * gamma],
    start_gamma=MEMBRANE_START_GAMMA,
    segments=_membrane_segments,
)
SHELL = CapsuleModel(
    name="shell", code=2, elastic=True, bends=True,
    coupled=(R, PSI, TAU, MOMENT, SHEAR),
    apex_unknowns=("stretch", "curvature", "pressure"),
    end_conditions=lambda last, p: [last[:, PSI] - HALF_ARC, last[:, SHEAR] + 0.5 * p.sigma],
    tension_like_ends=(False, False),
    contact_conditions=lambda lower, upper: [lower[:, PSI] + upper[:, PSI] - math.pi,
                                             lower[:, MOMENT] - upper[:, MOMENT]],
    sphere_apex=lambda gamma: [1.0, 1.0, 2.0 * gamma],
    start_gamma=0.0,
    segments=_shell_segments,
)

#: model name -> model, in the order the command line lists them
MODELS = {model.name: model for model in (LIQUID, MEMBRANE, SHELL)}
