"""Scan-like variants of clean meshes, for tests and benchmarks.

Real scans have 16k–20k small, noisy triangles, holes and no watertightness; ``scan_like`` turns a
procedural mesh into one: subdivided to about ``faces`` triangles, vertices jittered along their
normals, and a few holes punched out.
"""

from __future__ import annotations

import numpy as np
import trimesh


def scan_like(mesh: trimesh.Trimesh, faces: int = 20_000, noise: float = 0.0004, holes: int = 3,
              hole_radius: float = 0.004, seed: int = 0) -> trimesh.Trimesh:
    """A noisy (σ = ``noise`` [m]), holed copy of ``mesh`` with about ``faces`` triangles."""
    rng = np.random.default_rng(seed)
    m = mesh.copy()
    edge = np.sqrt(4 * m.area / (np.sqrt(3) * faces))
    for _ in range(6):  # long thin triangles split into many: widen the edge until near the target
        v, f = trimesh.remesh.subdivide_to_size(m.vertices, m.faces, max_edge=edge, max_iter=12)
        if len(f) <= 3 * faces:
            break
        edge *= np.sqrt(len(f) / (1.5 * faces))
    if len(f) > faces:
        import fast_simplification

        v, f = fast_simplification.simplify(np.asarray(v, np.float32), np.asarray(f, np.int32),
                                            target_reduction=1 - faces / len(f))
    m = trimesh.Trimesh(np.asarray(v, float), f, process=True)
    m.vertices += m.vertex_normals * rng.normal(0, noise, (len(m.vertices), 1))
    if holes:
        centres = m.sample(holes, seed=int(rng.integers(1 << 31)))
        d = np.min(np.linalg.norm(m.triangles_center[:, None] - centres[None], axis=2), axis=1)
        m.update_faces(d > hole_radius)
        m.remove_unreferenced_vertices()
    return m
