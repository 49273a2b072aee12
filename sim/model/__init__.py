"""From a Scene to arrays: boom geometry, imperfection draws, the membrane's mesh and fold, and the assembly of
the model (arrays, active terms, step bound)."""

from .assemble import Model, build_model

__all__ = ["Model", "build_model"]
