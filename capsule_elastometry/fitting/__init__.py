"""Fits of elastic moduli to extracted capsule geometry (issue 5): closed-form estimates first."""
