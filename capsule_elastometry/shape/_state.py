"""Layout of the state vector and of the closure quantities of the shape equations.

Plain Python (no numba), so that the model table and the parameter checks can
use the indices without compiling anything.
"""

#: state entries: r, z, psi, tau_s, m_s, q, then running integrals of the enclosed
#: volume, the stretching energy, the bending energy and the deformed area
R, Z, PSI, TAU, MOMENT, SHEAR, VOLUME, STRETCHING, BENDING, AREA = range(10)
N_STATE = 10
#: entries that are running integrals, summed over shooting segments
INTEGRALS = (Z, VOLUME, STRETCHING, BENDING, AREA)

#: entries of the right-hand-side parameter array ``par``: p0, gamma, E_B, nu, then the
#: stretching law's code and its Mooney-Rivlin fraction psi (see `_constitutive`)
P0, GAMMA, EB, NU, LAW, PSI_MR = range(6)

#: closure quantities returned by `_equations.closure`
N_CLOSURE = 8
LAMBDA_S, LAMBDA_PHI, TAU_PHI, KAPPA_S, KAPPA_PHI, M_PHI, K_S, K_PHI = range(N_CLOSURE)
