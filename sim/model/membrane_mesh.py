"""Flat membrane meshes and their spring-mass parameters (paper Sec. 3.2, Table 3, Fig. 1b, eqs. 5-6).

Annular hexagon, laid out as the wrapping fold of Guest & Pellegrino (1992) that the spiral fold of Fig. 1
follows: the hub is a hexagon of inradius r_in (Table 3: 65 mm) and the six "diagonals" are the extensions of
its sides beyond its vertices V_k, so they run along the booms, which leave the hub tangentially. Ray k (from V_k)
and ray k+1 bound sector k; its rings are straight segments between the two rays at equal distance d from their
vertices: ring 0 is the hub side V_k V_k+1, the last ring the cut periphery C_k C_k+1 (corners at the outer
radius, Table 3: 844 mm). Rays and rings are the fold lines and are mesh edges: the diagonals are
rolled up with the booms, the rings are the pleat lines parallel to the cut periphery. The strip between two
rings is triangulated by walking both rows at once, so every triangle joins two neighbouring rows.

Ring distances are chosen so that the rings through the tie points lie exactly at boom particles (the ties of
the stowed state coincide with their boom particles); the rest are spread evenly between them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Mesh:
    """A triangulated flat membrane. points (n, 2) m; triangles (nt, 3) CCW; edges (ne, 2) with i < j."""

    points: np.ndarray
    triangles: np.ndarray
    edges: np.ndarray
    sector: np.ndarray  # (n,) sector of each point (-1 for meshes without sectors)
    ray_distance: np.ndarray  # (n,) distance d of the point's ring from its root along the rays, m
    across: np.ndarray  # (n,) position across the sector, 0 on ray k, 1 on ray k+1
    ring: np.ndarray  # (n,) ring index
    fold: np.ndarray  # (ne,) 1 on a ray (diagonal), 2 on a ring, 0 elsewhere

    @property
    def counts(self) -> tuple[int, int, int]:
        """(particles, springs, triangles)."""
        return len(self.points), len(self.edges), len(self.triangles)

    @property
    def area(self) -> float:
        return float(triangle_areas(self.points, self.triangles).sum())


def triangle_areas(points: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Signed areas (m^2) of triangles given by point indices (positive when CCW)."""
    a, b, c = (points[triangles[:, k]] for k in range(3))
    return 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))


def strip_triangles(lower: np.ndarray, upper: np.ndarray, t_lower: np.ndarray, t_upper: np.ndarray) -> list:
    """Triangulate the strip between two rows of point indices ordered along the strip, t in [0, 1] their
    positions: advance on the row whose next point comes first (the shorter new diagonal)."""
    tris = []
    i = j = 0
    while i < len(lower) - 1 or j < len(upper) - 1:
        adv_lower = j == len(upper) - 1 or (i < len(lower) - 1 and t_lower[i + 1] <= t_upper[j + 1])
        if adv_lower:
            tris.append((lower[i], lower[i + 1], upper[j]))
            i += 1
        else:
            tris.append((lower[i], upper[j + 1], upper[j]))
            j += 1
    return tris


def _edges_of(triangles: np.ndarray) -> np.ndarray:
    e = np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]])
    e.sort(axis=1)
    return np.unique(e, axis=0)


def _orient(points: np.ndarray, tris: np.ndarray) -> np.ndarray:
    tris = np.asarray(tris, dtype=np.int64)
    flip = triangle_areas(points, tris) < 0.0
    tris[flip] = tris[flip][:, [0, 2, 1]]
    return tris


def sector_frame(n_sectors: int, inner_radius: float, outer_radius: float):
    """Hub polygon vertices V_k (n, 2), ray directions t_k (n, 2), the hub side s and the ray length D (m).

    The hub polygon has inradius ``inner_radius``; its side k touches the hub circle at P_k (polar angle
    2 pi k / n, the root of boom k) and runs along the CCW tangent t_k; V_k = P_k + (s/2) t_k ends it. Ray k
    continues side k beyond V_k to the corner C_k = V_k + D t_k at ``outer_radius``."""
    phase = 2.0 * np.pi * np.arange(n_sectors) / n_sectors
    roots = inner_radius * np.stack([np.cos(phase), np.sin(phase)], axis=1)
    tangents = np.stack([-np.sin(phase), np.cos(phase)], axis=1)
    side = 2.0 * inner_radius * math.tan(math.pi / n_sectors)
    ray = math.sqrt(outer_radius**2 - inner_radius**2) - 0.5 * side
    return roots + 0.5 * side * tangents, tangents, side, ray


def ring_distances(ray_length: float, rings: int, pinned: tuple[float, ...] = ()) -> np.ndarray:
    """Distances (m) of rings 0..rings from the roots: every pinned distance is a ring, the others spread
    evenly (intervals shared out by largest remainder, each piece at least one)."""
    breaks = np.unique(np.concatenate([[0.0], np.asarray(pinned, float), [ray_length]]))
    pieces = np.diff(breaks)
    if rings < len(pieces):
        raise ValueError(f"rings = {rings} < {len(pieces)} pieces between the tie rings")
    counts = np.ones(len(pieces), dtype=int)
    share = (rings - len(pieces)) * pieces / pieces.sum()
    counts += np.floor(share).astype(int)
    rest = rings - counts.sum()
    counts[np.argsort(-(share - np.floor(share)), kind="stable")[:rest]] += 1
    parts = [np.linspace(a, a + p, c, endpoint=False) for a, p, c in zip(breaks[:-1], pieces, counts, strict=True)]
    return np.concatenate([*parts, [ray_length]])


def annular_polygon(n_sectors: int, inner_radius: float, outer_radius: float, rings: int,
                    pinned: tuple[float, ...] = (), inner_segments: int = 2) -> Mesh:
    """The annular n-gon of the modified spiral fold (module docstring). Ring j of each sector has
    about ring length / mean ring spacing segments (at least ``inner_segments`` on the inner edge), which keeps
    the triangles close to equilateral; sectors share their rays, so particles - springs + triangles = 0."""
    roots, tangents, side, ray_len = sector_frame(n_sectors, inner_radius, outer_radius)
    d = ring_distances(ray_len, rings, pinned)
    spacing = ray_len / rings
    nxt = np.roll(np.arange(n_sectors), -1)
    ring_len = np.linalg.norm(roots[0] + d[:, None] * tangents[0] - roots[nxt[0]] - d[:, None] * tangents[nxt[0]],
                              axis=1)
    segs = np.maximum(np.rint(ring_len / spacing).astype(int), inner_segments)
    segs[0] = inner_segments
    pts, sec, dist, acr, rng = [], [], [], [], []
    index = {}  # (sector, ring, slot) -> point, slot 0 is the ray of the sector
    for k in range(n_sectors):
        for j, dj in enumerate(d):
            a = roots[k] + dj * tangents[k]
            for s in range(segs[j]):
                v = s / segs[j]
                b = roots[(k + 1) % n_sectors] + dj * tangents[(k + 1) % n_sectors]
                index[k, j, s] = len(pts)
                pts.append((1.0 - v) * a + v * b)
                sec.append(k)
                dist.append(dj)
                acr.append(v)
                rng.append(j)
    points = np.array(pts)

    def row(k: int, j: int) -> tuple[np.ndarray, np.ndarray]:
        ids = [index[k, j, s] for s in range(segs[j])] + [index[(k + 1) % n_sectors, j, 0]]
        return np.array(ids), np.arange(segs[j] + 1) / segs[j]

    tris = []
    for k in range(n_sectors):
        for j in range(len(d) - 1):
            lo, tl = row(k, j)
            up, tu = row(k, j + 1)
            tris += strip_triangles(lo, up, tl, tu)
    triangles = _orient(points, tris)
    edges = _edges_of(triangles)
    ring = np.array(rng)
    across = np.array(acr)
    on_ray = across == 0.0
    same_ring = ring[edges[:, 0]] == ring[edges[:, 1]]
    ray_edge = on_ray[edges[:, 0]] & on_ray[edges[:, 1]] & ~same_ring
    fold = np.where(ray_edge, 1, np.where(same_ring, 2, 0))
    return Mesh(points, triangles, edges, np.array(sec), np.array(dist), across, ring, fold)


def rectangle(width: float, height: float, columns: int) -> Mesh:
    """A width x height (m) rectangle meshed as a triangular lattice of near-equilateral triangles: rows
    sqrt(3)/2 a apart, odd rows shifted by a/2 with half elements at the sides (a = width / columns); rows are
    joined with the same strip triangulation as the annular polygon."""
    a = width / columns
    n_rows = max(1, round(height / (0.5 * math.sqrt(3.0) * a)))
    pts, rows = [], []
    for r in range(n_rows + 1):
        y = height * r / n_rows
        xs = a * np.arange(columns + 1) if r % 2 == 0 else np.concatenate([[0.0], a * (np.arange(columns) + 0.5),
                                                                            [width]])
        rows.append((np.arange(len(pts), len(pts) + len(xs)), xs / width))
        pts += [(x, y) for x in xs]
    points = np.array(pts)
    tris = []
    for (lo, tl), (up, tu) in zip(rows[:-1], rows[1:], strict=True):
        tris += strip_triangles(lo, up, tl, tu)
    triangles = _orient(points, tris)
    edges = _edges_of(triangles)
    n = len(points)
    zeros = np.zeros(n)
    ring = np.concatenate([np.full(len(r[0]), i) for i, r in enumerate(rows)])
    return Mesh(points, triangles, edges, np.full(n, -1), zeros, zeros, ring, np.zeros(len(edges), dtype=int))


def lumped_masses(mesh: Mesh, density: float, thickness: float) -> np.ndarray:
    """rho h S / 3 to each corner of every triangle (kg): the element mass rho h S shared equally."""
    m = np.zeros(len(mesh.points))
    share = density * thickness * triangle_areas(mesh.points, mesh.triangles) / 3.0
    for k in range(3):
        np.add.at(m, mesh.triangles[:, k], share)
    return m


def element_springs(lengths: np.ndarray, area: float, youngs_modulus: float, poisson: float,
                    thickness: float) -> np.ndarray:
    """Eq. 5: spring constants k_i (N/m) of one triangle with side lengths L_i and area S, from equal strain
    energy of element and springs in uniaxial stress along each side: k = B^-1 (1, 1, 1),
    B_ij = p_ij^2 L_j^2 / (E h S), p_ij = 1 - 4 (1 + nu) S^2 / (L_i^2 L_j^2) (i != j), p_ii = 1."""
    l2 = lengths**2
    p = 1.0 - 4.0 * (1.0 + poisson) * area**2 / np.outer(l2, l2)
    np.fill_diagonal(p, 1.0)
    b = p**2 * l2[None, :] / (youngs_modulus * thickness * area)
    return np.linalg.solve(b, np.ones(3))


def spring_constants(mesh: Mesh, youngs_modulus: float, poisson: float, thickness: float) -> np.ndarray:
    """Per-edge spring constants (N/m): eq. 5 of every triangle summed over the triangles sharing the edge."""
    lookup = {tuple(e): i for i, e in enumerate(mesh.edges)}
    k = np.zeros(len(mesh.edges))
    areas = triangle_areas(mesh.points, mesh.triangles)
    for tri, s in zip(mesh.triangles, areas, strict=True):
        sides = [(tri[1], tri[2]), (tri[2], tri[0]), (tri[0], tri[1])]  # side i opposite corner i
        lengths = np.array([np.linalg.norm(mesh.points[a] - mesh.points[b]) for a, b in sides])
        ks = element_springs(lengths, s, youngs_modulus, poisson, thickness)
        for (a, b), ki in zip(sides, ks, strict=True):
            k[lookup[(min(a, b), max(a, b))]] += ki
    return k


def buckling_length(natural_length: np.ndarray, thickness: float, alpha: float) -> np.ndarray:
    """Eq. 6: l_cr = L - alpha pi^2 h^2 / (12 L), m. alpha = 1 is Euler's pinned strip: the buckling strain of
    a strip of length L and thickness h is pi^2 h^2 / (12 L^2)."""
    return natural_length - alpha * math.pi**2 * thickness**2 / (12.0 * natural_length)
