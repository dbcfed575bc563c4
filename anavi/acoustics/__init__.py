"""Acoustic simulation: backends, a scene's material table, labels, levels, decay measures and weightings.

The material database it reads is the ground floor's (:mod:`anavi.semantics.materials`).
"""
