"""Impactors and their contact with the discrete elements (and later the FE surface)."""
