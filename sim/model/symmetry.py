"""Whether a scene is n-fold cyclically symmetric, so one boom may stand for all (the cyclic steppers)."""

from __future__ import annotations

from ..config.scene import Scene


def cyclic_obstacle(scene: Scene) -> str | None:
    """Why the scene is not n-fold cyclically symmetric (None when it is): every boom must be a rotated copy
    of boom 0 under the same loads and releases."""
    if scene.booms.count < 2:
        return "booms.count = 1 has no symmetry to use"
    if scene.membrane is not None:
        return "the membrane couples neighbouring booms (the reduction simulates one bare boom)"
    if not scene.imperfections.ideal:
        return "imperfections differ from boom to boom (use the ideal scene, or a full stepper)"
    if scene.contact.booms:
        return "contact.booms couples neighbouring booms (the reduction simulates one boom alone)"
    g = scene.loads.gravity
    if g[0] != 0.0 or g[1] != 0.0:
        return f"in-plane gravity loads.gravity = {g} breaks the symmetry"
    return None
