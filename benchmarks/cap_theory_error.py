"""Print cap theory's Y_2D error against the solver across regimes (membrane and shell E_B = 1e-3)."""

from capsule_elastometry.studies.cap_theory_accuracy import cap_theory_errors

for model, bending in (("membrane", 0.0), ("shell", 1e-3)):
    print(f"{model} (E_B/(Y R0^2) = {bending:g}), nu = 1/2")
    print(f"  {'gamma/Y':>8} {'sigma/gamma':>11} {'h/R0':>8} {'error in Y':>11}")
    for gamma, ratio, height, error in cap_theory_errors(model=model, bending=bending):
        print(f"  {gamma:8g} {ratio:11g} {height:8.4f} {error:+11.1%}")
