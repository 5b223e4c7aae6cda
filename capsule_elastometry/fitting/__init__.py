"""Elastic moduli from extracted capsule outlines: stage-1 estimates, the shape fit, batches and their storage."""
