"""Zip archives (robot and scene bundles, 3MF meshes) inflated with their real sizes counted.

A zip's headers say how large each member is, but nothing makes them true: Python's ``zipfile``
inflates a member in one call of up to 2 GiB before it cuts the result to the header's size. Here
every member is inflated in chunks of ``CHUNK`` bytes, the bytes that really come out are counted,
and the inflation stops at the first chunk past a limit (per member, in all, and as a ratio to the
archive's size), whatever the headers say; a member whose real size or checksum differs from its
header is refused too. Member paths are checked before anything is inflated: relative, no ``..``,
no backslash, drive or control character, no link, bounded in length, depth and count, and no file
that is also another member's folder.
"""

from __future__ import annotations

import io
import stat
import zipfile
from pathlib import PurePosixPath

from .errors import PathEscapeError, StudioError

CHUNK = 1 << 16  # [bytes] inflated per read: the most a member can overshoot a limit by
MAX_INFLATED_BYTES = 200_000_000  # [bytes] all members together, inflated
MAX_INFLATE_RATIO = 200  # [1] inflated bytes per byte of the archive
MAX_MEMBERS = 5000  # [count] files in one archive
MAX_PATH_CHARS = 400  # [characters] of a member's path
MAX_PATH_DEPTH = 16  # [levels] of folders in a member's path
MAX_NAME_BYTES = 255  # [bytes] of one path component (the file system's limit)
METHODS = {zipfile.ZIP_STORED: "stored", zipfile.ZIP_DEFLATED: "deflate"}


def open_zip(data: bytes, source: str, error: type[StudioError] = StudioError) -> zipfile.ZipFile:
    try:
        return zipfile.ZipFile(io.BytesIO(data))
    except (zipfile.BadZipFile, zipfile.LargeZipFile, ValueError, EOFError) as e:
        raise error(f"{source}: not a valid zip archive ({e})") from None


def check_member_path(name: str, source: str) -> None:
    """Refuse (PathEscapeError, or StudioError for a merely unusable one) a member path that
    leaves the archive or that the file system could not hold (see the module docstring)."""
    shown = repr(name[:120])
    parts = PurePosixPath(name).parts
    if "\\" in name or name.startswith("/") or ".." in parts or (parts and ":" in parts[0]):
        raise PathEscapeError(f"{source}: member {shown} points outside the archive; "
                              "members must be relative paths without '..'")
    if any(ord(c) < 32 or ord(c) == 127 for c in name):
        raise StudioError(f"{source}: member {shown} has a control character in its path; use printable names")
    if len(name) > MAX_PATH_CHARS or len(parts) > MAX_PATH_DEPTH + 1:
        raise StudioError(f"{source}: member {shown}… is {len(name)} characters, {len(parts) - 1} folders deep; "
                          f"at most {MAX_PATH_CHARS} characters and {MAX_PATH_DEPTH} folders")
    long = next((p for p in parts if len(p.encode("utf-8")) > MAX_NAME_BYTES), None)
    if long is not None:
        raise StudioError(f"{source}: member {shown}: a file or folder name of {len(long.encode('utf-8'))} bytes; "
                          f"at most {MAX_NAME_BYTES}")


def members(z: zipfile.ZipFile, source: str, max_members: int = MAX_MEMBERS) -> list[zipfile.ZipInfo]:
    """The archive's files (not folders), their paths checked; refused when there are too many, one
    is a link, encrypted or compressed other than stored or deflate, or one's path is another's folder."""
    infos = [i for i in z.infolist() if not i.is_dir()]
    if len(infos) > max_members:
        raise StudioError(f"{source}: {len(infos)} files in the archive; at most {max_members}")
    for info in infos:
        check_member_path(info.filename, source)
        name = repr(info.filename[:120])
        if stat.S_ISLNK(info.external_attr >> 16):
            raise PathEscapeError(f"{source}: member {name} is a symbolic link; links are not unpacked")
        if info.flag_bits & 0x1:
            raise StudioError(f"{source}: member {name} is encrypted; upload an archive without a password")
        if info.compress_type not in METHODS:
            raise StudioError(f"{source}: member {name} is compressed with method {info.compress_type}; "
                              f"valid: {', '.join(METHODS.values())} (what zip tools write by default)")
    files = {i.filename for i in infos}
    for info in infos:
        for parent in PurePosixPath(info.filename).parents:
            if str(parent) in files:
                raise StudioError(f"{source}: {str(parent)[:120]!r} is a file and also the folder of "
                                  f"{info.filename[:120]!r}; an archive holds one or the other")
    return infos


def inflate(data: bytes, source: str, *, max_member: int = MAX_INFLATED_BYTES, max_total: int = MAX_INFLATED_BYTES,
            max_ratio: float = MAX_INFLATE_RATIO, keep: bool = True, error: type[StudioError] = StudioError
            ) -> dict[str, bytes]:
    """{path: bytes} of every file of the zip ``data`` (``keep=False``: each inflated, counted and
    dropped — a check that the headers tell the truth). ``error`` (a StudioError class) is raised
    for an invalid archive, a member over ``max_member`` bytes, all of them over ``max_total`` or
    ``max_ratio`` times ``len(data)``, and a member whose size or checksum is not its header's."""
    cap = min(max_total, int(max_ratio * max(len(data), 1)))
    out: dict[str, bytes] = {}
    total = 0
    with open_zip(data, source, error) as z:
        for info in members(z, source):
            name = repr(info.filename[:120])
            chunks, n = [], 0
            try:
                with z.open(info) as f:
                    while chunk := f.read(CHUNK):
                        n += len(chunk)
                        total += len(chunk)
                        if n > max_member:
                            raise error(f"{source}: member {name} inflates to more than {max_member} bytes (its header "
                                        f"says {info.file_size}); the limit per file is {max_member}; stopped there")
                        if total > cap:
                            raise error(f"{source}: the archive inflates to more than {cap} bytes from {len(data)} "
                                        f"(limits: {max_total} bytes, {max_ratio:g}x its size); stopped there")
                        if keep:
                            chunks.append(chunk)
            except (zipfile.BadZipFile, EOFError, OSError, ValueError, RuntimeError) as e:
                if isinstance(e, StudioError):
                    raise
                raise error(f"{source}: member {name} cannot be inflated ({e}); the archive is corrupt or forged") from None
            if n != info.file_size:
                raise error(f"{source}: member {name} inflates to {n} bytes but its header says {info.file_size}; "
                            "the archive is corrupt or forged")
            if keep:
                out[info.filename] = b"".join(chunks)
    return out
