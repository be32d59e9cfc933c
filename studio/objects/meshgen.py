"""Scan-like variants of clean meshes, for tests and benchmarks.

Real scans (depth fusion, Poisson or marching-cubes reconstruction) have 16k–20k small, roughly
equilateral triangles, bumpy surfaces, holes where the sensor saw nothing, and no watertightness.
``scan_like`` turns a procedural mesh into one:

1. isotropic remeshing to about ``faces`` triangles (gpytoolbox's Botsch–Kobbelt remesher, projected
   back onto the original surface), so there are no long slivers left from the procedural model;
2. surface noise along the vertex normals: a spatially correlated part (σ = ``noise``, correlation
   length a few triangles, like the bumps a fused scan has) plus white noise (σ = ``noise`` / 4)
   per vertex;
3. ``holes`` holes of radius ``hole_radius`` punched out at random surface points.
"""

from __future__ import annotations

import warnings

import numpy as np
import scipy.sparse as sp
import trimesh


def scan_like(mesh: trimesh.Trimesh, faces: int = 20_000, noise: float = 0.0004, holes: int = 3,
              hole_radius: float = 0.004, seed: int = 0, smooth_rings: int = 3) -> trimesh.Trimesh:
    """A noisy, holed copy of ``mesh`` with about ``faces`` near-equilateral triangles.

    ``noise`` [m] is the σ of the correlated bumps (``smooth_rings`` rings of vertex neighbours);
    white noise of σ = noise / 4 is added on top.
    """
    with warnings.catch_warnings():  # gpytoolbox imports deprecated numpy/scipy names
        warnings.simplefilter("ignore", DeprecationWarning)
        import gpytoolbox

    rng = np.random.default_rng(seed)
    edge = float(np.sqrt(4 * mesh.area / (np.sqrt(3) * faces)))
    v, f = np.asarray(mesh.vertices, float), np.asarray(mesh.faces, np.int32)
    for _ in range(3):
        V, F = gpytoolbox.remesh_botsch(v, f, i=10, h=edge, project=True)
        if abs(len(F) - faces) <= 0.1 * faces:
            break
        edge *= np.sqrt(len(F) / faces)
    m = trimesh.Trimesh(np.asarray(V, float), np.asarray(F, np.int64), process=True)
    field = rng.normal(0, 1, len(m.vertices))
    if smooth_rings > 0:
        e = m.edges_unique
        n = len(m.vertices)
        A = sp.csr_matrix((np.ones(2 * len(e)), (np.r_[e[:, 0], e[:, 1]], np.r_[e[:, 1], e[:, 0]])), shape=(n, n))
        A = A + sp.identity(n)
        deg = np.asarray(A.sum(axis=1)).ravel()
        for _ in range(smooth_rings):
            field = (A @ field) / deg
        field /= max(field.std(), 1e-12)
    offset = noise * field + rng.normal(0, noise / 4, len(m.vertices))
    m.vertices += m.vertex_normals * offset[:, None]
    if holes:
        centres = m.sample(holes, seed=int(rng.integers(1 << 31)))
        d = np.min(np.linalg.norm(m.triangles_center[:, None] - centres[None], axis=2), axis=1)
        m.update_faces(d > hole_radius)
        m.remove_unreferenced_vertices()
    return m
