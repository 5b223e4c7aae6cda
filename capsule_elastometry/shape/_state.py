"""Layout of the state vector and of the closure quantities of the shape equations.

Plain Python (no numba), so that the model table and the parameter checks can
use the indices without compiling anything.
"""

#: state entries: r, z, psi, tau_s, m_s, q, then running integrals of the enclosed
#: volume, the stretching energy, the bending energy, the deformed area and the first
#: moment of the enclosed volume about the branch's apex plane (integral of z dV, for
#: the hydrostatic energy under gravity)
R, Z, PSI, TAU, MOMENT, SHEAR, VOLUME, STRETCHING, BENDING, AREA, VOLUME_MOMENT = range(11)
N_STATE = 11
#: entries under the integrator's step-size control: all but the volume moment, a
#: quadrature of controlled entries (leaving it out kept every result without gravity
#: unchanged when it was added)
N_CONTROLLED = 10
#: entries that are running integrals, summed over shooting segments (z too, unless a
#: hydrostatic pressure needs the height itself: then it is carried across the nodes)
INTEGRALS = (Z, VOLUME, STRETCHING, BENDING, AREA, VOLUME_MOMENT)

#: entries of the right-hand-side parameter array ``par``: p0, gamma, E_B, nu, the
#: stretching law's code and its Mooney-Rivlin fraction psi (see `_constitutive`), and
#: the hydrostatic gradient dp/dz of the branch (0 without gravity): the pressure
#: across the wall is p0 + par[HYDROSTATIC] z, z measured from the branch's apex
P0, GAMMA, EB, NU, LAW, PSI_MR, HYDROSTATIC = range(7)

#: the meniscus (the liquid-liquid interface outside the capsule) reuses the integrator
#: with its own entries: its height z (Z), its slope angle (PSI), and the running
#: integrals of its excess area 2 pi r (sec - 1) (AREA) and of pi r z^2 (VOLUME), over r
MENISCUS_HEIGHT, MENISCUS_ANGLE, MENISCUS_EXCESS_AREA, MENISCUS_POTENTIAL = Z, PSI, AREA, VOLUME

#: closure quantities returned by `_equations.closure`
N_CLOSURE = 8
LAMBDA_S, LAMBDA_PHI, TAU_PHI, KAPPA_S, KAPPA_PHI, M_PHI, K_S, K_PHI = range(N_CLOSURE)
