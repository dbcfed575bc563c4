"""Scenes: procedural generation, mesh import, face semantics, navigability and pose sampling."""
