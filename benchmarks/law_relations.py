"""The paper's elastometry relations re-measured under each stretching law; prints a table, not a test.

    python benchmarks/law_relations.py

For shells in the elastic regime of the paper's calibration (gamma = 0,
E_B/(Y_2D R0^2) = 1e-3, nu = 1/2 so that every law applies) at sigma/Y_2D =
0.1, 0.5 and 1, it prints per law:
- the height relation: the reduced height h/R0 the load produces;
- the edge-curvature prefactor of eq. EBkappa1 at that point,
  C_E = E_B kappa_s^2 / (Y_2D^(-1/3) sigma^(4/3)) (Hooke's fitted value over the
  calibration grid is 1.79; the paper's 40.9);
and their change from the Hookean value. Y_2D is each law's small-strain modulus.
A law whose continuation finds no shape at a load prints "no solution": the
neo-Hookean shell stalls at sigma/Y_2D = 0.673 whatever the target, which
looks like a maximum load of that law (docs/solver_vs_paper.md).
"""

from capsule_elastometry.shape import ShapeParameters, solve_sweep

SIGMAS = (0.1, 0.5, 1.0)
BENDING = 1e-3
LAWS = (("hooke", 1.0), ("neo-hookean", 1.0), ("mooney-rivlin", 0.5), ("skalak", 1.0))


def relations(law, psi):
    """(h/R0, C_E) at each of SIGMAS."""
    base = ShapeParameters("shell", 0.0, surface_tension=0.0, young_modulus=1.0, bending_modulus=BENDING,
                           poisson=0.5, law=law, mooney_rivlin_psi=psi)
    rows = []
    for sigma, solution in zip(SIGMAS, solve_sweep(base, SIGMAS)):
        if not solution.success:
            rows.append((float("nan"), float("nan")))
            continue
        rows.append((solution.height, BENDING * solution.edge_curvature**2 / sigma ** (4.0 / 3.0)))
    return rows


def main():
    table = {law: relations(law, psi) for law, psi in LAWS}
    label = {law: law + (f" (psi = {psi:g})" if law == "mooney-rivlin" else "") for law, psi in LAWS}
    print(f"shells, gamma = 0, E_B/(Y_2D R0^2) = {BENDING:g}, nu = 1/2")
    print(f"{'law':<26s}" + "".join(f"{'sigma/Y = ' + format(s, 'g'):>28s}" for s in SIGMAS))
    print(f"{'':<26s}" + "".join(f"{'h/R0 (change)':>16s}{'C_E (change)':>12s}" for _ in SIGMAS))
    for law, _ in LAWS:
        cells = []
        for (h, c), (h0, c0) in zip(table[law], table["hooke"]):
            cells.append("no solution (see docs)" if h != h else
                         f"{h:>8.4f} ({(h - h0) / h0:+6.1%}){c:>6.2f} ({(c - c0) / c0:+6.0%})")
        print(f"{label[law]:<26s}" + "".join(f"{cell:>28s}" for cell in cells))


if __name__ == "__main__":
    main()
