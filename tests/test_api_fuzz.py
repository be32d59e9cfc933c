"""Malformed and mutated mesh uploads (generated here, >= 100 across STL/OBJ/PLY/GLB and friends) all
get a 4xx with a reason and never crash the server; path-escape payloads open no outside file
(checked with an audit hook on every open)."""

from __future__ import annotations

import io
import json
import struct
import sys
import zipfile

import numpy as np
import pytest
import trimesh
from fastapi.testclient import TestClient

from studio.api import Settings, create_app

pytestmark = pytest.mark.slow  # (a corpus of hundreds of malformed requests: make test-fast leaves them out)

API = "/api/v1"
MAX_FACES = 1000


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    app = create_app(Settings(data_dir=tmp_path_factory.mktemp("fuzz"), workers=1, max_faces=MAX_FACES))
    with TestClient(app) as c:
        yield c


def _cube():
    return trimesh.creation.box(extents=(0.05, 0.05, 0.05))


def _stl_binary(v, f, count=None) -> bytes:
    tri = v[f].astype("<f4")
    out = io.BytesIO()
    out.write(b"\0" * 80 + struct.pack("<I", len(f) if count is None else count))
    for t in tri:
        out.write(struct.pack("<3f", 0, 0, 0) + t.tobytes() + b"\0\0")
    return out.getvalue()


def _obj(v, f, one_based=True) -> bytes:
    lines = [f"v {a!r} {b!r} {c!r}".replace("nan", "nan") for a, b, c in v]
    lines += ["f " + " ".join(str(int(i) + (1 if one_based else 0)) for i in row) for row in f]
    return ("\n".join(lines) + "\n").encode()


def _ply_ascii(v, f, n_faces=None) -> bytes:
    head = (f"ply\nformat ascii 1.0\nelement vertex {len(v)}\nproperty float x\nproperty float y\nproperty float z\n"
            f"element face {len(f) if n_faces is None else n_faces}\nproperty list uchar int vertex_indices\nend_header\n")
    body = "".join(f"{a} {b} {c}\n" for a, b, c in v) + "".join("3 " + " ".join(map(str, r)) + "\n" for r in f)
    return (head + body).encode()


def _glb(json_doc: dict, binary: bytes) -> bytes:
    j = json.dumps(json_doc).encode()
    j += b" " * (-len(j) % 4)
    binary += b"\0" * (-len(binary) % 4)
    chunks = struct.pack("<I4s", len(j), b"JSON") + j + struct.pack("<I4s", len(binary), b"BIN\0") + binary
    return struct.pack("<4sII", b"glTF", 2, 12 + len(chunks)) + chunks


def _gltf_doc(n_vertices, n_indices, byte_length, uri=None, index_max=None):
    buf = {"byteLength": byte_length}
    if uri:
        buf["uri"] = uri
    return {"asset": {"version": "2.0"}, "scenes": [{"nodes": [0]}], "scene": 0, "nodes": [{"mesh": 0}],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
            "buffers": [buf],
            "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": n_vertices * 12},
                            {"buffer": 0, "byteOffset": n_vertices * 12, "byteLength": n_indices * 4}],
            "accessors": [{"bufferView": 0, "componentType": 5126, "count": n_vertices, "type": "VEC3",
                           "min": [-1, -1, -1], "max": [1, 1, 1]},
                          {"bufferView": 1, "componentType": 5125, "count": n_indices, "type": "SCALAR",
                           **({"max": [index_max], "min": [0]} if index_max is not None else {})}]}


def corpus() -> list[tuple[str, str, bytes]]:
    """(case id, filename, bytes): every one malformed, deterministic."""
    rng = np.random.default_rng(20261214)
    m = _cube()
    v, f = np.asarray(m.vertices, float), np.asarray(m.faces)
    vn = v.copy()
    vn[3] = np.nan
    vi = v.copy()
    vi[5, 1] = np.inf
    bad_f = f.copy()
    bad_f[4, 2] = 99
    big = trimesh.creation.icosphere(subdivisions=4, radius=0.04)  # 5120 faces > MAX_FACES
    good_stl = _stl_binary(v, f)
    good_glb = m.export(file_type="glb")
    out = []
    # empty and header-only files in every format
    for ext in ("stl", "obj", "ply", "glb", "off", "gltf", "3mf"):
        out.append((f"empty-{ext}", f"e.{ext}", b""))
    # STL: NaN/inf vertices, zero faces, face count beyond the data, truncations, all-degenerate
    out += [("stl-nan", "a.stl", _stl_binary(vn, f)), ("stl-inf", "a.stl", _stl_binary(vi, f)),
            ("stl-zero-faces", "a.stl", _stl_binary(v, f[:0])),
            ("stl-count-1e9", "a.stl", _stl_binary(v, f, count=10**9)),
            ("stl-degenerate", "a.stl", _stl_binary(np.zeros((3, 3)), np.array([[0, 1, 2]] * 4))),
            ("stl-big", "a.stl", _stl_binary(np.asarray(big.vertices), np.asarray(big.faces))),
            ("stl-ascii-nan", "a.stl", b"solid x\nfacet normal 0 0 1\nouter loop\nvertex nan 0 0\nvertex 1 0 0\n"
                                       b"vertex 0 1 0\nendloop\nendfacet\nendsolid x\n"),
            ("stl-ascii-words", "a.stl", b"solid x\nfacet normal a b c\nouter loop\nvertex x y z\nendloop\nendsolid\n")]
    for k, cut in enumerate((1, 40, 83, 84, 90, 100)):
        out.append((f"stl-trunc-{k}", "a.stl", good_stl[:cut]))
    # OBJ: bad indices, NaN, no faces, garbage, oversized
    out += [("obj-index-99", "a.obj", _obj(v, bad_f)), ("obj-index-0", "a.obj", _obj(v, f, one_based=False)),
            ("obj-neg-index", "a.obj", _obj(v, f) + b"f -50 1 2\n"), ("obj-nan", "a.obj", _obj(vn, f)),
            ("obj-inf", "a.obj", _obj(vi, f)), ("obj-no-faces", "a.obj", _obj(v, f[:0])),
            ("obj-words", "a.obj", b"v a b c\nv 1 2 3\nf x y z\n"),
            ("obj-big", "a.obj", _obj(np.asarray(big.vertices), np.asarray(big.faces))),
            ("obj-binary-junk", "a.obj", bytes(rng.integers(0, 256, 4096, dtype=np.uint8)))]
    # PLY: face count beyond the data, index out of range, NaN, header only, truncated binary
    out += [("ply-count", "a.ply", _ply_ascii(v, f, n_faces=10**6)), ("ply-index", "a.ply", _ply_ascii(v, bad_f)),
            ("ply-nan", "a.ply", _ply_ascii(vn, f)), ("ply-header-only", "a.ply", _ply_ascii(v[:0], f[:0])),
            ("ply-no-end-header", "a.ply", b"ply\nformat ascii 1.0\nelement vertex 3\n"),
            ("ply-big", "a.ply", _ply_ascii(np.asarray(big.vertices), np.asarray(big.faces)))]
    good_ply = m.export(file_type="ply")
    for k, cut in enumerate((10, 120, 200, 260, len(good_ply) // 2)):
        out.append((f"ply-trunc-{k}", "a.ply", good_ply[:cut]))
    # GLB: bad magic/version, truncations, bad JSON chunk, accessors past the buffer, bad indices, NaN
    out += [("glb-magic", "a.glb", b"gLTX" + good_glb[4:]), ("glb-version", "a.glb", good_glb[:4] + struct.pack("<I", 7) + good_glb[8:]),
            ("glb-json", "a.glb", _glb({"asset": 5}, b"")),
            ("glb-not-json", "a.glb", struct.pack("<4sII", b"glTF", 2, 28) + struct.pack("<I4s", 8, b"JSON") + b"{{{{{{{{"),
            ("glb-past-buffer", "a.glb", _glb(_gltf_doc(8, 36, 16), b"\0" * 16))]
    for k, cut in enumerate((12, 20, 40, len(good_glb) // 2, len(good_glb) - 4)):
        out.append((f"glb-trunc-{k}", "a.glb", good_glb[:cut]))
    verts = v.astype("<f4").tobytes()
    idx = f.astype("<u4").copy()
    idx[0, 0] = 1000
    out.append(("glb-index", "a.glb", _glb(_gltf_doc(8, 36, len(verts) + 144), verts + idx.tobytes())))
    vnan = vn.astype("<f4").tobytes()
    out.append(("glb-nan", "a.glb", _glb(_gltf_doc(8, 36, len(vnan) + 144), vnan + f.astype("<u4").tobytes())))
    # archive bomb: a 3MF (zip) whose one entry inflates 1000x
    bomb = io.BytesIO()
    with zipfile.ZipFile(bomb, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("3D/3dmodel.model", b"\0" * 60_000_000)
    out.append(("3mf-bomb", "a.3mf", bomb.getvalue()))
    out.append(("3mf-not-zip", "a.3mf", b"PK\x03\x04" + b"\x00" * 100))
    # unsupported suffixes
    for ext in ("exe", "zip", "png", "", "stl.exe"):
        out.append((f"suffix-{ext or 'none'}", f"a.{ext}" if ext else "a", good_stl))
    # seeded mutations of valid files: random bytes under each suffix, and byte flips of headers
    for ext in ("stl", "obj", "ply", "glb", "off"):
        for k in range(6):
            out.append((f"random-{ext}-{k}", f"r.{ext}", bytes(rng.integers(0, 256, int(rng.integers(1, 3000)), dtype=np.uint8))))
    for k in range(8):
        b = bytearray(good_glb)
        pos = rng.integers(0, 20, 3)
        for p in pos:
            b[p] ^= 0xFF
        out.append((f"glb-flip-{k}", "a.glb", bytes(b)))
    for k in range(6):  # STL face count field corrupted upwards
        out.append((f"stl-count-{k}", "a.stl", good_stl[:80] + struct.pack("<I", 12 + int(rng.integers(1, 10**6))) + good_stl[84:]))
    return out


CORPUS = corpus()


def test_corpus_is_large_and_varied():
    assert len(CORPUS) >= 100
    exts = {name.rsplit(".", 1)[-1] for _, name, _ in CORPUS}
    assert {"stl", "obj", "ply", "glb"} <= exts


def test_every_malformed_upload_gets_a_4xx_with_a_reason(client):
    bad = []
    for k, (case, name, data) in enumerate(CORPUS):
        r = client.post(f"{API}/objects", files={"mesh": (name, data, "application/octet-stream")},
                        data={"name": f"fuzz{k}"})
        ok = r.status_code in (413, 415, 422) and r.headers["content-type"].startswith("application/problem+json") \
            and r.json().get("detail") and "Traceback" not in r.text
        if not ok:
            bad.append((case, r.status_code, r.text[:200]))
    assert not bad, bad
    assert client.get(f"{API}/health").status_code == 200
    names = [o["name"] for o in client.get(f"{API}/objects").json()]
    assert not [n for n in names if n.startswith("fuzz")]  # nothing was stored


_OPENED: list[str] = []
_AUDIT = {"on": False}


def _hook(event, args):
    if _AUDIT["on"] and event == "open" and args and isinstance(args[0], (str, bytes)):
        _OPENED.append(args[0] if isinstance(args[0], str) else args[0].decode(errors="replace"))


sys.addaudithook(_hook)


def test_path_escapes_open_no_outside_file(client, tmp_path):
    secret = tmp_path / "secret"
    secret.mkdir()
    for n in ("secret.mtl", "secret.bin", "secret.png"):
        (secret / n).write_bytes(b"newmtl x\nmap_Kd secret.png\n" if n.endswith("mtl") else b"\0" * 400)
    m = _cube()
    obj = m.export(file_type="obj").encode() if isinstance(m.export(file_type="obj"), str) else m.export(file_type="obj")
    verts = np.asarray(m.vertices, "<f4").tobytes()
    faces = np.asarray(m.faces, "<u4").tobytes()
    payloads = [
        ("obj-mtllib-rel", "a.obj", b"mtllib ../../../../" + str(secret / "secret.mtl").lstrip("/").encode() + b"\nusemtl x\n" + obj),
        ("obj-mtllib-abs", "a.obj", b"mtllib " + str(secret / "secret.mtl").encode() + b"\nusemtl x\n" + obj),
        ("obj-mtllib-dotdot", "a.obj", b"mtllib ../secret/secret.mtl\n" + obj),
    ]
    for label, uri in (("abs", str(secret / "secret.bin")), ("file-url", (secret / "secret.bin").as_uri()),
                       ("dotdot", "../../../../" + str(secret / "secret.bin").lstrip("/"))):
        doc = _gltf_doc(8, 36, len(verts) + len(faces), uri=uri)
        payloads.append((f"gltf-uri-{label}", "a.gltf", json.dumps(doc).encode()))
        img = _gltf_doc(8, 36, len(verts) + len(faces))
        img["images"] = [{"uri": uri.replace("secret.bin", "secret.png")}]
        img["textures"] = [{"source": 0}]
        img["materials"] = [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]
        img["meshes"][0]["primitives"][0]["material"] = 0
        payloads.append((f"glb-image-{label}", "a.glb", _glb(img, verts + faces)))
    results = {}
    _OPENED.clear()
    _AUDIT["on"] = True
    try:
        for k, (label, name, data) in enumerate(payloads):
            r = client.post(f"{API}/objects", files={"mesh": (name, data, "application/octet-stream")},
                            data={"name": f"esc{k}"})
            results[label] = r.status_code
            assert r.status_code in (201, 422), (label, r.status_code, r.text[:300])
            if r.status_code == 201:  # stored: loading it again (from disk, folder-confined) opens nothing outside
                assert client.get(f"{API}/objects/esc{k}").status_code == 200
                assert client.post(f"{API}/grasps", json={"object": f"esc{k}", "top": 1}).status_code == 200
    finally:
        _AUDIT["on"] = False
    leaked = [p for p in _OPENED if "secret" in p]
    assert not leaked, leaked
    assert results["obj-mtllib-abs"] == 201  # geometry is fine; the material reference is ignored


def test_no_request_opens_a_server_file_by_a_name_it_gives(client, tmp_path):
    """Robots, scenes, objects and grippers named by a request or an imported plan resolve by name in
    the library and the workspace only: a path to a real file (a canary with a secret key) is
    never opened, and no answer shows its content, the server's folders or an existence oracle
    (the same 404/422 for a path that exists and one that does not)."""
    from pathlib import Path
    from urllib.parse import quote

    from studio.planner import plan_handover
    from studio.planner.plan_json import plan_json

    canary = tmp_path / "robot.yaml"
    canary.write_text("SECRET_CANARY_KEY: 1\nname: humanoid\n")
    missing = tmp_path / "nothing.yaml"
    doc = json.loads(plan_json(plan_handover("mug", mode="direct", seed=0), include_timing=False))
    repo = str(Path(__file__).resolve().parents[1])
    data = str(Path(client.app.state.settings.data_dir).resolve())

    def requests(path: str):
        yield "import robot", lambda: client.post(f"{API}/plans/import", json={**doc, "robot": {**doc["robot"], "name": path}})
        yield "import scene", lambda: client.post(f"{API}/plans/import", json={**doc, "scene": {**doc["scene"], "name": path}})
        yield "import object", lambda: client.post(f"{API}/plans/import", json={**doc, "object": {**doc["object"], "name": path}})
        yield "plan robot", lambda: client.post(f"{API}/plans", json={"object": "mug", "robot": path[-64:]})
        yield "plan scene", lambda: client.post(f"{API}/plans", json={"object": "mug", "scene": path[-64:]})
        yield "plan object", lambda: client.post(f"{API}/plans", json={"object": path[-64:]})
        yield "grasps gripper", lambda: client.post(f"{API}/grasps", json={"object": "mug", "gripper": path[-64:]})
        yield "get robot", lambda: client.get(f"{API}/robots/{quote(path, safe='')}")
        yield "get scene", lambda: client.get(f"{API}/scenes/{quote(path, safe='')}")
        yield "get object", lambda: client.get(f"{API}/objects/{quote(path, safe='')}")

    answers = {}
    _OPENED.clear()
    _AUDIT["on"] = True
    try:
        for path in (str(canary), str(missing)):
            for label, send in requests(path):
                r = send()
                answers[(label, path)] = r.status_code
                assert 400 <= r.status_code < 500, (label, r.status_code, r.text[:300])
                assert "SECRET_CANARY_KEY" not in r.text, (label, r.text)
                for folder in (data, repo):  # (the name sent may be echoed, whole or cut short)
                    assert folder not in r.text, (label, r.text[:300])
    finally:
        _AUDIT["on"] = False
    assert not [p for p in _OPENED if str(tmp_path) in p], _OPENED
    for label, _ in requests(str(canary)):  # no oracle: a file that exists answers as one that does not
        assert answers[(label, str(canary))] == answers[(label, str(missing))], label
