"""Scan-like variants of clean meshes, and the degenerate families (``degenerate_meshes``), for tests and benchmarks.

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


def _obj_text(vertices: np.ndarray, faces: np.ndarray) -> bytes:
    lines = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in vertices]
    return ("\n".join(lines + [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces]) + "\n").encode()


def degenerate_meshes(instances: int = 3000) -> dict[str, tuple[str, bytes]]:
    """The families of meshes that once made grasp work quadratic or endless (issue 26), as upload
    files: name -> (file name, bytes). Each is an object a user could upload (closed or not,
    within the size limits).

    - ``instanced_grid``: a GLB of ``instances`` copies of one 33 mm box in a flat 2 m grid (one
      mesh, many nodes): thousands of coplanar, disjoint facets;
    - ``instanced_stack``: a GLB of ``instances // 10`` copies of one box in one place;
    - ``duplicate_faces``: an OBJ box whose 12 faces are listed 200 times;
    - ``near_duplicates``: an OBJ of 50 copies of a box, each 5 um from the last (not merged as
      vertices: overlapping coplanar facets);
    - ``cone_mixed_winding``: a 198-face cone with half its side faces turned (its centre of mass
      falls outside its hull);
    - ``box_mixed_winding``: a 12-face OBJ box with four faces turned (the same).
    """
    out: dict[str, tuple[str, bytes]] = {}
    k = int(np.ceil(np.sqrt(instances)))
    cell = 2.0 / k
    box = trimesh.creation.box([cell * 0.9, cell * 0.9, 0.01])
    for name, n, spread in (("instanced_grid", instances, True), ("instanced_stack", max(2, instances // 10), False)):
        scene = trimesh.Scene()
        for i in range(n):
            T = np.eye(4)
            if spread:
                T[:2, 3] = ((i % k) * cell, (i // k) * cell)
            scene.add_geometry(box, geom_name="box", node_name=f"n{i}", transform=T)
        out[name] = (f"{name}.glb", scene.export(file_type="glb"))
    b = trimesh.creation.box([0.05, 0.04, 0.03])
    out["duplicate_faces"] = ("duplicate_faces.obj", _obj_text(b.vertices, np.tile(b.faces, (200, 1))))
    copies = [b.vertices + [0.0, 0.0, 5e-6 * i] for i in range(50)]
    faces = np.vstack([b.faces + 8 * i for i in range(50)])
    out["near_duplicates"] = ("near_duplicates.obj", _obj_text(np.vstack(copies), faces))
    cone = trimesh.creation.cone(radius=0.03, height=0.08, sections=99)
    f = cone.faces.copy()
    half = (cone.face_normals[:, 2] > -0.5) & (cone.triangles_center[:, 0] < 0)
    f[half] = f[half][:, ::-1]
    out["cone_mixed_winding"] = ("cone_mixed_winding.obj", _obj_text(cone.vertices, f))
    fb = b.faces.copy()
    fb[:4] = fb[:4, ::-1]
    out["box_mixed_winding"] = ("box_mixed_winding.obj", _obj_text(b.vertices, fb))
    return out
