"""Zips inflated with their real sizes counted (``studio.archives``): a zip whose headers lie about
its members' sizes is refused at the limit, its memory bounded, through the real API as a robot
bundle and as a 3MF; member paths are bounded (length, depth, names, count, a file that is also a
folder); and a 3MF is read in the unit it states."""

from __future__ import annotations

import io
import struct
import tracemalloc
import zipfile
from pathlib import Path

import httpx
import numpy as np
import pytest
import trimesh

from studio.archives import CHUNK, MAX_MEMBERS, MAX_PATH_DEPTH, inflate
from studio.errors import MeshError, PathEscapeError, StudioError
from studio.objects.meshio import mesh_from_bytes
from studio.objects.model import load_object
from tests.loopback import API, api_server
from tests.test_bundles import zip_of

REAL = 300_000_000  # [bytes] what the lying member really inflates to (~0.3 MB deflated)
CLAIMED = 1000  # [bytes] what its headers say


def lying_zip(members: dict[str, bytes], liar: str, real: int = REAL, claimed: int = CLAIMED) -> bytes:
    """A zip of ``members`` plus ``liar``: ``real`` zero bytes, deflated, whose local and central
    headers both say it holds ``claimed`` bytes (written with zipfile, then patched)."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in members.items():
            z.writestr(name, data)
        with z.open(liar, "w", force_zip64=False) as f:
            block = b"\0" * (1 << 20)
            for _ in range(real // len(block)):
                f.write(block)
        info = z.getinfo(liar)
    data = bytearray(buf.getvalue())
    assert not info.flag_bits & 0x08  # (a seekable file: the sizes are in the headers, no data descriptor)
    local = info.header_offset  # the local header: uncompressed size at +22
    assert data[local:local + 4] == b"PK\x03\x04"
    struct.pack_into("<I", data, local + 22, claimed)
    eocd = data.rfind(b"PK\x05\x06")  # the end record: entry count at +10, the directory's offset at +16
    at = struct.unpack_from("<I", data, eocd + 16)[0]
    for _ in range(struct.unpack_from("<H", data, eocd + 10)[0]):
        n, m, k = struct.unpack_from("<HHH", data, at + 28)
        if data[at + 46:at + 46 + n] == liar.encode():
            struct.pack_into("<I", data, at + 24, claimed)  # the central directory's: at +24
        at += 46 + n + m + k
    return bytes(data)


def test_the_lying_zip_really_says_so():
    z = zipfile.ZipFile(io.BytesIO(lying_zip({"robot.yaml": b"name: x\n"}, "big.stl")))
    big = z.getinfo("big.stl")
    assert big.file_size == CLAIMED and big.compress_size < REAL / 500  # 0.3 GB in well under 1 MB


def test_a_zip_whose_headers_lie_is_refused_while_inflating_with_bounded_memory():
    data = lying_zip({"robot.yaml": b"name: x\n"}, "meshes/big.stl")
    tracemalloc.start()
    try:
        with pytest.raises(StudioError) as info:
            inflate(data, "lie.zip")
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert "meshes/big.stl" in str(info.value) and "corrupt or forged" in str(info.value), info.value
    assert peak < 20 * CHUNK + 4 * len(data), peak  # never the 300 MB it holds (one zipfile read inflated it all)


def test_inflation_stops_at_the_limit_whatever_the_size_it_reaches():
    honest = zip_of({"a.bin": b"\0" * 5_000_000, "b.bin": b"\0" * 5_000_000})
    tracemalloc.start()
    try:
        with pytest.raises(StudioError, match="inflates to more than 1000000 bytes .* stopped there"):
            inflate(honest, "big.zip", max_member=1_000_000)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 1_000_000 + 20 * CHUNK
    with pytest.raises(StudioError, match="inflates to more than 8000000 bytes"):
        inflate(honest, "big.zip", max_total=8_000_000, max_ratio=1e6)
    with pytest.raises(StudioError, match="200x its size"):
        inflate(honest, "big.zip")  # 10 MB from ~20 KB: over the ratio
    assert inflate(honest, "big.zip", max_ratio=1e6) == {"a.bin": b"\0" * 5_000_000, "b.bin": b"\0" * 5_000_000}


# ---- member paths ----------------------------------------------------------------------------


@pytest.mark.parametrize("name, words", [
    ("a/" * (MAX_PATH_DEPTH + 1) + "x.stl", f"at most 400 characters and {MAX_PATH_DEPTH} folders"),
    (("x" * 200 + "/") * 2 + "y" * 100 + ".stl", "is 506 characters, 2 folders deep; at most 400 characters"),
    ("m/" + "n" * 300 + ".stl", "a file or folder name of 304 bytes; at most 255"),
    ("meshes/a\x01b.stl", "control character"),
])
def test_member_paths_are_bounded(name, words):
    with pytest.raises(StudioError, match=words.replace("(", r"\(")):
        inflate(zip_of({"robot.yaml": "name: x", name: b"solid x\nendsolid x\n"}), "z.zip")


def test_a_member_that_is_also_a_folder_or_compressed_otherwise_or_too_many_is_refused():
    with pytest.raises(StudioError, match="'meshes' is a file and also the folder of 'meshes/a.stl'"):
        inflate(zip_of({"meshes": b"x", "meshes/a.stl": b"y"}), "z.zip")
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_BZIP2) as z:
        z.writestr("robot.yaml", "name: x")
    with pytest.raises(StudioError, match="compressed with method 12; valid: stored, deflate"):
        inflate(buf.getvalue(), "z.zip")
    with pytest.raises(StudioError, match=f"{MAX_MEMBERS + 1} files in the archive; at most {MAX_MEMBERS}"):
        inflate(zip_of({f"f{k}.txt": b"" for k in range(MAX_MEMBERS + 1)}), "z.zip")
    with pytest.raises(PathEscapeError):
        inflate(zip_of({"../x": b""}), "z.zip")


# ---- through the real API ----------------------------------------------------------------------


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    data = tmp_path_factory.mktemp("zip-srv")
    with api_server(data, max_body_bytes=10_000_000) as base:
        yield base, data


def _kept(data: Path) -> list[str]:
    return sorted(p.name for sub in ("robots", "scenes", "objects") if (data / sub).is_dir() for p in (data / sub).iterdir())


def test_a_robot_zip_whose_headers_lie_is_a_422_and_nothing_is_kept(server):
    base, data = server
    body = lying_zip({"robot.yaml": b"name: liar\nkind: dh\n"}, "meshes/big.stl")
    r = httpx.post(f"{base}{API}/robots", files={"archive": ("lie.zip", body)}, timeout=60)
    assert r.status_code == 422, r.text
    assert "meshes/big.stl" in r.json()["detail"] and "corrupt or forged" in r.json()["detail"]
    assert _kept(data) == []


def test_a_deep_or_long_member_path_is_a_422_not_a_500(server):
    base, data = server
    for name in ("robot/" + "deep/" * 60 + "robot.yaml", "r/" + "x" * 300 + "/robot.yaml"):
        r = httpx.post(f"{base}{API}/robots", files={"archive": ("deep.zip", zip_of({name: "name: deep\n"}))}, timeout=30)
        assert r.status_code == 422, r.text
        assert "at most" in r.json()["detail"]
    assert _kept(data) == []


def test_a_3mf_whose_headers_lie_is_a_422(server):
    base, data = server
    good = trimesh.creation.box((40, 60, 200)).export(file_type="3mf")
    members = {n: zipfile.ZipFile(io.BytesIO(good)).read(n) for n in zipfile.ZipFile(io.BytesIO(good)).namelist()}
    body = lying_zip({k: v for k, v in members.items() if not k.endswith(".model")}, "3D/3dmodel.model")
    r = httpx.post(f"{base}{API}/objects", files={"mesh": ("lie.3mf", body)}, timeout=60)
    assert r.status_code == 422, r.text
    assert "corrupt or forged" in r.json()["detail"] or "inflate" in r.json()["detail"], r.json()
    assert _kept(data) == []


# ---- 3MF units ---------------------------------------------------------------------------------


def threemf(size_in_unit, unit: str | None) -> bytes:
    """A box of ``size_in_unit`` (numbers in ``unit``) as a 3MF whose <model> states ``unit``
    (None: no unit attribute, which the spec reads as millimetres). Written by trimesh, which
    always says millimeter, then rewritten."""
    src = trimesh.creation.box(size_in_unit).export(file_type="3mf")
    out = io.BytesIO()
    with zipfile.ZipFile(io.BytesIO(src)) as z, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as w:
        for n in z.namelist():
            d = z.read(n)
            if n.endswith(".model"):
                assert b'unit="millimeter"' in d
                d = d.replace(b' unit="millimeter"', b"" if unit is None else f' unit="{unit}"'.encode())
            w.writestr(n, d)
    return out.getvalue()


@pytest.mark.parametrize("numbers, unit", [((40, 60, 200), "millimeter"), ((40, 60, 200), None),
                                           ((0.04, 0.06, 0.2), "meter"), ((4, 6, 20), "centimeter"),
                                           ((40 / 25.4, 60 / 25.4, 200 / 25.4), "inch")])
def test_a_3mf_loads_at_its_size_in_metres_whatever_unit_it_states(tmp_path, numbers, unit):
    mesh = mesh_from_bytes(threemf(numbers, unit), "3mf")
    np.testing.assert_allclose(sorted(mesh.extents), [0.04, 0.06, 0.2], rtol=1e-9)
    (tmp_path / "box.3mf").write_bytes(threemf(numbers, unit))
    obj = load_object(tmp_path / "box.3mf", units="mm")  # (a 3MF's own unit wins over units=)
    np.testing.assert_allclose(sorted(obj.mesh.extents), [0.04, 0.06, 0.2], rtol=1e-9)


def test_a_3mf_of_an_unknown_unit_says_the_valid_ones():
    with pytest.raises(MeshError, match="unit 'furlong' is not a 3MF unit; valid: micron, millimeter"):
        mesh_from_bytes(threemf((40, 60, 200), "furlong"), "3mf")


def test_a_3mf_in_millimetres_uploads_at_its_real_size(server):
    base, _ = server
    r = httpx.post(f"{base}{API}/objects", files={"mesh": ("mm_box.3mf", threemf((40, 60, 200), "millimeter"))},
                   data={"name": "mm-box"}, timeout=60)
    assert r.status_code == 201, r.text
    assert sorted(r.json()["extents"]) == pytest.approx([0.04, 0.06, 0.2])
    assert httpx.delete(f"{base}{API}/objects/mm-box", timeout=30).status_code == 204
