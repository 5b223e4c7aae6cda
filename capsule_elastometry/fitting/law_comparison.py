"""`capsule-fit --law compare`: the shape fit under every stretching law, side by side.

Each applicable law (its Poisson ratio must admit the user's nu) is fitted to
the same outline. The residuals prefer the law with the smallest residual RMS;
whether the image can tell the laws apart at all is judged by how far the
laws' fitted outlines lie from each other, in px, against the residual RMS:
outlines closer together than the scatter of the edge points are not told
apart by this image, whatever the RMS values say.
"""

from __future__ import annotations

from .report import _finite


def compare_laws(fit_under, poisson, psi) -> dict:
    """Fit under every law the Poisson ratio admits.

    Parameters
    ----------
    fit_under : callable
        ``law name -> ShapeFit``.
    poisson, psi : float
        The 2D Poisson ratio and the Mooney-Rivlin fraction of the task.

    Returns
    -------
    dict
        Law name -> ShapeFit, or -> str (why the law was not fitted: a Poisson
        ratio it does not admit, or Mooney-Rivlin at psi = 1, which is the
        neo-Hookean law).
    """
    from capsule_elastometry.shape.laws import LAWS

    fits = {}
    for name, law in LAWS.items():
        try:
            law.check(poisson, psi)
        except ValueError as error:
            fits[name] = str(error).replace("`", "")
            continue
        if name == "mooney-rivlin" and psi == 1.0:
            fits[name] = "psi = 1 is the neo-hookean law (give --mooney-rivlin-psi to compare another)"
            continue
        fits[name] = fit_under(name)
    return fits


def preferred_law(fits) -> str:
    """The converged law with the smallest residual RMS (the first law if none converged)."""
    converged = {name: fit.residual_rms_px for name, fit in fits.items()
                 if not isinstance(fit, str) and fit.success}
    if not converged:
        return next(name for name, fit in fits.items() if not isinstance(fit, str))
    return min(converged, key=converged.get)


def comparison_record(fits, context) -> dict:
    """The JSON record of a law comparison.

    Returns
    -------
    dict
        ``preferred`` (the law the residuals prefer), ``laws`` (per law:
        converged, residual_rms_px, young_modulus, reduced_bending,
        surface_tension as {value, stderr}, and the fitted outline's distance
        from the preferred law's, ``outline_difference_px`` {max, rms}; or
        ``not_fitted`` with the reason), ``largest_outline_difference_px``,
        ``distinguishable`` (the outlines differ by more than the residual RMS)
        and a one-line ``verdict``.
    """
    preferred = preferred_law(fits)
    reference = fits[preferred]
    laws = {name: ({"not_fitted": fit} if isinstance(fit, str) else _law_entry(fit, reference))
            for name, fit in fits.items()}
    differences = [entry["outline_difference_px"]["max"] for entry in laws.values()
                   if entry.get("outline_difference_px") and entry["outline_difference_px"]["max"] is not None]
    largest = max(differences, default=None)
    rms = reference.residual_rms_px if reference.success else None
    distinguishable = bool(largest is not None and rms is not None and largest > rms)
    return {"preferred": preferred, "laws": laws, "largest_outline_difference_px": largest,
            "distinguishable": distinguishable, "verdict": _verdict(preferred, largest, rms, distinguishable)}


def _law_entry(fit, reference) -> dict:
    def quantity(name):
        value, error = fit.value(name), fit.error(name)
        return {"value": _finite(value), "stderr": _finite(error)}

    entry = {"converged": bool(fit.success), "message": fit.message, "residual_rms_px": _finite(fit.residual_rms_px)}
    if fit.success:
        entry.update(young_modulus=quantity("young_modulus"), reduced_bending=quantity("reduced_bending"),
                     surface_tension=quantity("surface_tension"),
                     outline_difference_px=_outline_difference(fit, reference))
    return entry


def _outline_difference(fit, reference) -> dict:
    """Distances (px) of this fit's outline from the reference fit's: largest and RMS."""
    import numpy as np

    from .outline_model import signed_distances

    if not reference.success:
        return {"max": None, "rms": None}
    x, y = fit.model_outlines[0]
    distances = np.abs(signed_distances(x, y, *reference.model_outlines[0])[0])
    return {"max": float(distances.max()), "rms": float(np.sqrt(np.mean(distances**2)))}


def _verdict(preferred, largest, rms, distinguishable) -> str:
    if largest is None or rms is None:
        return "no law converged: no comparison"
    if not distinguishable:
        return (f"the laws' outlines differ by at most {largest:.3g} px, less than the residual RMS {rms:.3g} px: "
                "this image cannot tell the laws apart")
    return (f"the residuals prefer {preferred}; the laws' outlines differ by up to {largest:.3g} px, "
            f"{largest / rms:.1f} times the residual RMS ({rms:.3g} px)")
