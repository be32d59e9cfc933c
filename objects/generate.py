#!/usr/bin/env python
"""Regenerate the object library: meshes (binary PLY, metres) and their object.yaml annotations.

Every object is modelled procedurally at its real size with trimesh and manifold3d, resting on the
plane z = 0 of its own (mesh) frame. Run from the repository root:

    .venv/bin/python objects/generate.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh
import yaml
from shapely.geometry import Polygon
from trimesh.creation import box, cylinder, extrude_polygon, icosphere, revolve, torus

HERE = Path(__file__).resolve().parent


def at(mesh: trimesh.Trimesh, x=0.0, y=0.0, z=0.0, R=None) -> trimesh.Trimesh:
    m = mesh.copy()
    if R is not None:
        T = np.eye(4)
        T[:3, :3] = R
        m.apply_transform(T)
    m.apply_translation([x, y, z])
    return m


def union(*meshes: trimesh.Trimesh) -> trimesh.Trimesh:
    return trimesh.boolean.union(list(meshes), engine="manifold")


def difference(a: trimesh.Trimesh, *b: trimesh.Trimesh) -> trimesh.Trimesh:
    return trimesh.boolean.difference([a, *b], engine="manifold")


def rounded_box(size, r: float) -> trimesh.Trimesh:
    """Convex hull of corner spheres: a box of full ``size`` with edges rounded by ``r``."""
    h = np.asarray(size) / 2 - r
    ball = icosphere(subdivisions=2, radius=r).vertices
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h
    return trimesh.convex.convex_hull(np.vstack([ball + c for c in corners]))


ROT_Y90 = np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]], float)  # maps z onto x
ROT_X90 = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], float)  # maps y onto z ... z onto -y


def rod_x(radius: float, x0: float, x1: float, z: float, sections: int = 48) -> trimesh.Trimesh:
    """A cylinder along x from x0 to x1 at height z."""
    return at(cylinder(radius=radius, height=x1 - x0, sections=sections), (x0 + x1) / 2, 0, z, ROT_Y90)


def opening_parts(diameter, zc, height) -> list[dict]:
    """A round cavity as one functional part of four bars turned 0/45/90/135° about z: a finger
    anywhere inside the cavity meets a bar, and the bars' ends (with the 2 mm part margin) stay
    inside a wall 4 mm further out."""
    return [part("opening", "functional", [0, 0, zc], [diameter, 0.017, height], rpy=(0, 0, a))
            for a in (0.0, np.pi / 4, np.pi / 2, 3 * np.pi / 4)]


def part(name, role, center, size, rpy=(0, 0, 0)) -> dict:
    d = {"name": name, "role": role, "center": [round(float(c), 6) for c in center],
         "size": [round(float(s), 6) for s in size]}
    if any(rpy):
        d["rpy"] = [round(float(a), 6) for a in rpy]
    return d


# --- the objects -------------------------------------------------------------------------------

def hammer():
    r = 0.015
    handle = rod_x(r, -0.17, 0.08, r)
    head = rounded_box([0.032, 0.12, 0.03], 0.004)
    claw = at(box([0.026, 0.04, 0.018]), 0, -0.075, 0.0)
    mesh = union(handle, at(head, 0.095, 0.0, r), at(claw, 0.095, 0, r))
    ann = dict(mass=0.6, axes={"up": [0, 1, 0], "front": [1, 0, 0]},
               etiquette={"keep_upright": False, "face_receiver": None},
               parts=[part("handle", "receiver", [-0.05, 0, r], [0.22, 0.034, 0.034]),
                      part("head", "robot", [0.095, 0.0, r], [0.036, 0.12, 0.034]),
                      part("claw", "hazard", [0.095, -0.078, r], [0.032, 0.05, 0.03])])
    return mesh, ann


def mug():
    h, ro, ri, bottom = 0.095, 0.041, 0.037, 0.006
    body = revolve([[0, 0], [ro, 0], [ro, h], [ri, h], [ri, bottom], [0, bottom]], sections=96)
    ring = at(torus(major_radius=0.027, minor_radius=0.0065, major_sections=48, minor_sections=16),
              R=ROT_X90)
    ring = at(ring, ro + 0.006, 0, 0.05)
    inside = cylinder(radius=ri, height=h, sections=96)
    mesh = difference(union(body, ring), at(inside, 0, 0, bottom + h / 2))
    ann = dict(mass=0.35, axes={"up": [0, 0, 1], "front": [-1, 0, 0]},
               etiquette={"keep_upright": True, "face_receiver": None},
               parts=[part("handle", "receiver", [0.066, 0, 0.05], [0.036, 0.016, 0.068]),
                      *opening_parts(0.074, 0.0555, 0.099)])
    return mesh, ann


def kitchen_knife():
    zc = 0.009
    handle = at(rounded_box([0.115, 0.024, 0.018], 0.006), -0.0875, 0, zc)
    bolster = at(box([0.012, 0.03, 0.012]), -0.024, 0, zc)
    outline = Polygon([(-0.02, -0.02), (0.13, -0.014), (0.175, 0.006), (0.175, 0.012), (-0.02, 0.02)])
    blade = at(extrude_polygon(outline, 0.0025), 0, 0, zc - 0.00125)
    mesh = union(handle, bolster, blade)
    ann = dict(mass=0.16, axes={"up": [0, 1, 0], "front": [0, 0, 1]},
               etiquette={"keep_upright": False, "face_receiver": None},
               parts=[part("handle", "receiver", [-0.09, 0, zc], [0.125, 0.03, 0.024]),
                      part("blade", "hazard", [0.075, 0, zc], [0.19, 0.042, 0.006]),
                      part("tip", "hazard", [0.16, 0.006, zc], [0.035, 0.03, 0.006])])
    return mesh, ann


def scissors():
    zc = 0.005
    blade = extrude_polygon(Polygon([(0.0, -0.011), (0.115, -0.002), (0.118, 0.0), (0.115, 0.002),
                                     (0.0, 0.011)]), 0.004)
    blade = at(blade, 0, 0, zc - 0.002)
    rings = [at(torus(major_radius=0.0135, minor_radius=0.005, major_sections=40, minor_sections=12),
                -0.032, s * 0.017, zc) for s in (-1, 1)]
    bridge = at(box([0.034, 0.024, 0.009]), -0.008, 0, zc)
    pivot = at(cylinder(radius=0.006, height=0.009, sections=24), 0.0, 0, zc)
    mesh = union(blade, bridge, pivot, *rings)
    ann = dict(mass=0.08, axes={"up": [0, 0, 1], "front": [1, 0, 0]},
               etiquette={"keep_upright": False, "face_receiver": None},
               parts=[part("handles", "receiver", [-0.032, 0, zc], [0.04, 0.075, 0.012]),
                      part("blades", "hazard", [0.065, 0, zc], [0.11, 0.026, 0.008]),
                      part("tip", "hazard", [0.108, 0, zc], [0.024, 0.012, 0.008])])
    return mesh, ann


def book():
    # standing on its bottom edge as on a shelf: cover faces -y, spine at -x, text top is +z
    w, t, h = 0.155, 0.028, 0.23
    pages = at(box([w - 0.004, t - 0.003, h - 0.006]), 0.001, 0, h / 2)
    cover = at(box([w, 0.0016, h]), 0, -t / 2 + 0.0008, h / 2)
    back = at(box([w, 0.0016, h]), 0, t / 2 - 0.0008, h / 2)
    spine = at(box([0.002, t, h]), -w / 2 + 0.001, 0, h / 2)
    mesh = union(pages, cover, back, spine)
    ann = dict(mass=0.5, axes={"up": [0, 0, 1], "front": [0, -1, 0]},
               etiquette={"keep_upright": False, "face_receiver": "front"},
               parts=[part("spine", "robot", [-w / 2 + 0.015, 0, h / 2], [0.03, t + 0.004, h])])
    return mesh, ann


def tv_remote():
    L, W, H = 0.17, 0.046, 0.02
    body = at(rounded_box([L, W, H], 0.006), 0, 0, H / 2)
    buttons = [at(cylinder(radius=0.0045, height=0.004, sections=20), x, y, H + 0.001)
               for x in (-0.02, 0.0, 0.02, 0.04) for y in (-0.011, 0.011)]
    power = at(cylinder(radius=0.005, height=0.004, sections=20), 0.065, 0, H + 0.001)
    mesh = union(body, power, *buttons)
    ann = dict(mass=0.12, axes={"up": [1, 0, 0], "front": [0, 0, 1]},
               etiquette={"keep_upright": False, "face_receiver": "front"},
               parts=[part("buttons", "functional", [0.022, 0, H + 0.001], [0.11, 0.036, 0.008])])
    return mesh, ann


def soda_can():
    r, h = 0.033, 0.122
    profile = [[0, 0], [0.026, 0], [r, 0.008], [r, h - 0.012], [0.027, h - 0.002], [0.027, h],
               [0.025, h], [0.025, h - 0.004], [0, h - 0.004]]
    mesh = revolve(profile, sections=96)
    ann = dict(mass=0.37, axes={"up": [0, 0, 1], "front": [1, 0, 0]},
               etiquette={"keep_upright": True, "face_receiver": None},
               parts=[part("opening", "functional", [0, 0, h - 0.004], [0.05, 0.05, 0.012])])
    return mesh, ann


def bottle():
    r = 0.034
    profile = [[0, 0], [r - 0.003, 0], [r, 0.004], [r, 0.15], [0.016, 0.19], [0.013, 0.2],
               [0.013, 0.207], [0.0155, 0.207], [0.0155, 0.225], [0, 0.225]]
    mesh = revolve(profile, sections=96)
    ann = dict(mass=0.55, axes={"up": [0, 0, 1], "front": [1, 0, 0]},
               etiquette={"keep_upright": True, "face_receiver": None},
               parts=[part("cap", "functional", [0, 0, 0.2155], [0.034, 0.034, 0.021])])
    return mesh, ann


def screwdriver():
    r = 0.016
    handle = rod_x(r, -0.105, -0.005, r, sections=12)  # a fluted-looking 12-sided grip
    ferrule = rod_x(0.008, -0.008, 0.004, r)
    shaft = rod_x(0.003, 0.0, 0.1, r, sections=24)
    tip = at(box([0.012, 0.006, 0.0012]), 0.104, 0, r)
    mesh = union(handle, ferrule, shaft, tip)
    ann = dict(mass=0.1, axes={"up": [0, 0, 1], "front": [1, 0, 0]},
               etiquette={"keep_upright": False, "face_receiver": None},
               parts=[part("handle", "receiver", [-0.055, 0, r], [0.104, 0.036, 0.036]),
                      part("tip", "hazard", [0.095, 0, r], [0.03, 0.012, 0.012])])
    return mesh, ann


def cup():
    h, rb, rt, wall, bottom = 0.1, 0.028, 0.04, 0.0025, 0.004
    slope = (rt - rb) / h
    profile = [[0, 0], [rb, 0], [rt, h], [rt - wall, h], [rb + slope * bottom - wall, bottom], [0, bottom]]
    mesh = revolve(profile, sections=96)
    ann = dict(mass=0.25, axes={"up": [0, 0, 1], "front": [1, 0, 0]},
               etiquette={"keep_upright": True, "face_receiver": None},
               parts=[b for z0 in (0.004, 0.029, 0.054, 0.079)  # the cavity tapers: one band per 25 mm
                      for b in opening_parts(2 * (rb + slope * z0 - wall), z0 + 0.0125 + (0.003 if z0 > 0.07 else 0),
                                             0.025 + (0.006 if z0 > 0.07 else 0))])
    return mesh, ann


def spatula():
    zc = 0.008
    handle = at(rounded_box([0.14, 0.026, 0.016], 0.006), -0.09, 0, zc)
    neck = at(box([0.04, 0.014, 0.004]), 0.0, 0, zc)
    head = at(rounded_box([0.1, 0.075, 0.003], 0.0012), 0.07, 0, zc)
    mesh = union(handle, neck, head)
    ann = dict(mass=0.09, axes={"up": [0, 0, 1], "front": [1, 0, 0]},
               etiquette={"keep_upright": False, "face_receiver": None},
               parts=[part("handle", "receiver", [-0.09, 0, zc], [0.15, 0.032, 0.022]),
                      part("head", "functional", [0.07, 0, zc], [0.104, 0.08, 0.008])])
    return mesh, ann


def wrench():
    t = 0.01
    shaft = at(rounded_box([0.15, 0.02, t], 0.002), 0, 0, t / 2)
    ring = at(cylinder(radius=0.017, height=t, sections=48), -0.085, 0, t / 2)
    ring = difference(ring, at(cylinder(radius=0.009, height=0.02, sections=12), -0.085, 0, t / 2))
    jaw = at(box([0.03, 0.045, t]), 0.088, 0, t / 2)
    slot = at(box([0.022, 0.016, 0.02]), 0.097, 0, t / 2)
    mesh = union(shaft, ring, difference(jaw, slot))
    ann = dict(mass=0.15, axes={"up": [0, 0, 1], "front": [1, 0, 0]},
               etiquette={"keep_upright": False, "face_receiver": None},
               parts=[part("grip", "receiver", [-0.02, 0, t / 2], [0.09, 0.026, 0.014]),
                      part("jaw", "robot", [0.088, 0, t / 2], [0.032, 0.048, 0.014])])
    return mesh, ann


OBJECTS = {f.__name__: f for f in (hammer, mug, kitchen_knife, scissors, book, tv_remote, soda_can,
                                    bottle, screwdriver, cup, spatula, wrench)}


def main() -> None:
    for name, make in OBJECTS.items():
        mesh, ann = make()
        mesh.apply_translation([0, 0, -mesh.bounds[0, 2]])  # rest on z = 0
        folder = HERE / name
        folder.mkdir(exist_ok=True)
        mesh.export(folder / f"{name}.ply", encoding="binary")
        doc = {"name": name, "mesh": f"{name}.ply", "units": "m", **ann}
        (folder / "object.yaml").write_text(
            f"# {name}: generated by objects/generate.py (real size, metres; rests on z = 0)\n"
            + yaml.safe_dump(doc, sort_keys=False, default_flow_style=None))
        print(f"{name:14s} {len(mesh.faces):6d} faces  watertight={mesh.is_watertight}  "
              f"extents={np.round(mesh.extents, 3)}")


if __name__ == "__main__":
    main()
