"""Seeded physical imperfections of one realisation: per-boom EI scale, stowed phase and radius, release delays.

The deployment is chaotic (the measured EI law snaps, the booms hit the hub), so one run is one sample of a
distribution. A realisation is fixed by ``imperfections.seed``: two independent streams are spawned from it, one
for the geometry and stiffness (drawn once, per boom) and one for the release delays (drawn at each release,
per boom), so a schedule with more releases does not change the geometry of the same seed, and every schedule
evaluated on the same seed sees the same booms (common random numbers). Standard normals are always drawn and
then scaled, so switching one magnitude to zero leaves the others' draws unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

CLIP = 3.0  # normal draws are clipped to +-3 sd: a tolerance band, no unphysical tails


@dataclass(frozen=True)
class BoomDraws:
    """One realisation's per-boom values: EI scale (1 = nominal), stowed phase offset (rad, CCW), stowed radius
    offset (m, outward)."""

    ei_scale: np.ndarray
    phase: np.ndarray
    radius: np.ndarray

    @property
    def ideal(self) -> bool:
        return bool(np.all(self.ei_scale == 1.0) and not np.any(self.phase) and not np.any(self.radius))


def _streams(seed: int) -> tuple[np.random.Generator, np.random.Generator]:
    geometry, release = np.random.SeedSequence(seed).spawn(2)
    return np.random.default_rng(geometry), np.random.default_rng(release)


def _normals(rng: np.random.Generator, n: int) -> np.ndarray:
    return np.clip(rng.standard_normal(n), -CLIP, CLIP)


def draw_booms(imp, n_booms: int) -> BoomDraws:
    """Per-boom draws of ``imp`` (an ImperfectionParams) for n_booms booms."""
    rng, _ = _streams(imp.seed)
    z = _normals(rng, 3 * n_booms).reshape(3, n_booms)
    return BoomDraws(1.0 + imp.ei_sd * z[0], imp.phase_sd * z[1], imp.radius_sd * z[2])


class ReleaseDelays:
    """Per-boom delays (s) of successive releases after their command: half-normal with scale
    ``release_jitter`` (a mechanism cannot let go before it is told to)."""

    def __init__(self, imp, n_booms: int):
        _, self._rng = _streams(imp.seed)
        self.scale = imp.release_jitter
        self.n_booms = n_booms

    def next(self) -> np.ndarray:
        """Delays of the next release, shape (n_booms,), s."""
        return self.scale * np.abs(_normals(self._rng, self.n_booms))


def symmetric_ei_scales(sd: float, replicas: int, seed: int = 0) -> np.ndarray:
    """One EI scale 1 + sd z per replica (z standard normal, clipped at 3 sd), the same for every boom: the only
    perturbation a cyclic (one-boom-for-all) stepper can carry, for ensembles of it."""
    return 1.0 + sd * _normals(np.random.default_rng(seed), replicas)


def replica_seed(seed: int, replica: int) -> int:
    """The imperfection seed of replica ``replica`` of an ensemble seeded with ``seed``: a function of the two
    only, so an ensemble is the same whatever the number of workers, and one replica reruns alone with it."""
    return int(np.random.SeedSequence(seed, spawn_key=(replica,)).generate_state(1, np.uint64)[0] >> np.uint64(1))
