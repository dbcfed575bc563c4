"""Acoustic simulation: backends, the material database, labels and acoustic parameters."""
