"""A checked reader of ``.npz`` archives (what :func:`numpy.savez_compressed` writes).

Every member's ``.npy`` header is read and checked before its data is: a known format version,
a plain dtype (no Python objects: nothing is unpickled), a shape whose size matches the bytes the
zip says the member holds, within a cap, and an uncompressed size that deflate could have made
from the compressed one. Only then is the array read, and a damaged byte in the compressed data
(zlib), a wrong CRC or a short member is refused as well. Every refusal is one
:class:`~adrcarm.errors.ConfigError` naming the file, the member and what is wrong; nothing is
allocated for a size the file does not hold.
"""

from __future__ import annotations

import math
import zipfile
import zlib
from pathlib import Path

import numpy as np
from numpy.lib import format as npy

from ..errors import ConfigError

__all__ = ["read_npz", "MAX_MEMBER_BYTES", "MAX_TOTAL_BYTES"]

#: the most one member (one array) may hold, uncompressed
MAX_MEMBER_BYTES = 2 ** 32
#: the most all the members together may hold, uncompressed
MAX_TOTAL_BYTES = 2 ** 34
#: deflate's largest compression ratio is 1032:1; a member claiming more was not made by it
_DEFLATE_RATIO = 1032
#: dtype kinds an archive of arrays may hold: bool, integers, floats, complex, unicode text
_KINDS = "biufcU"


def _refuse(path, member, value, expected):
    return ConfigError(path, member, value, expected)


def read_npz(path, what: str = "an .npz archive") -> dict[str, np.ndarray]:
    """Every array of the archive ``path`` by name (the member name without ``.npy``).

    ``what`` names the file in the refusals ("an .npz written by adrcarm's SimResult.save")."""
    path = Path(path)
    try:
        fh = open(path, "rb")
    except OSError as exc:
        raise _refuse(path, "<file>", str(path), f"{what}, readable ({exc.strerror or exc})") from None
    with fh:
        try:
            zf = zipfile.ZipFile(fh)
        except (zipfile.BadZipFile, zipfile.LargeZipFile, OSError, EOFError, ValueError) as exc:
            raise _refuse(path, "<archive>", _short(exc), f"{what}: this is not a zip archive, or a "
                          "damaged or truncated one") from None
        with zf:
            infos = zf.infolist()
            total = 0
            for info in infos:
                _check_entry(path, info, what)
                total += info.file_size
            if total > MAX_TOTAL_BYTES:
                raise _refuse(path, "<archive>", f"{total} bytes uncompressed",
                              f"{what} of at most {MAX_TOTAL_BYTES} bytes uncompressed")
            return {info.filename[:-4]: _read_member(path, zf, info, what) for info in infos}


def _short(exc) -> str:
    s = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    return s[:100]


def _check_entry(path, info: zipfile.ZipInfo, what):
    name = info.filename
    if not name.endswith(".npy") or name.endswith("/"):
        raise _refuse(path, name, "a zip member that is not an array",
                      f"{what}: every member a .npy array")
    if info.compress_type not in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED):
        raise _refuse(path, name, f"compression method {info.compress_type}",
                      f"{what}: members stored or deflated")
    if info.file_size > MAX_MEMBER_BYTES:
        raise _refuse(path, name, f"{info.file_size} bytes uncompressed",
                      f"{what}: arrays of at most {MAX_MEMBER_BYTES} bytes")
    bound = info.compress_size if info.compress_type == zipfile.ZIP_STORED else \
        info.compress_size * _DEFLATE_RATIO + 1024
    if info.file_size > bound:
        raise _refuse(path, name, f"{info.file_size} bytes from {info.compress_size} compressed",
                      f"{what}: sizes the compression can produce (the zip directory is damaged)")


def _read_member(path, zf: zipfile.ZipFile, info: zipfile.ZipInfo, what) -> np.ndarray:
    name = info.filename
    try:
        with zf.open(info) as m:
            version = npy.read_magic(m)
            if version == (1, 0):
                shape, fortran, dtype = npy.read_array_header_1_0(m)
            elif version in ((2, 0), (3, 0)):
                shape, fortran, dtype = npy.read_array_header_2_0(m)
            else:
                raise ValueError(f"format version {version}")
            header = m.tell()
            if dtype.hasobject or dtype.kind not in _KINDS or dtype.fields is not None:
                raise _refuse(path, name, f"dtype {dtype}", f"{what}: arrays of numbers or text "
                              "(no Python objects, no records)")
            if not all(isinstance(s, int) and s >= 0 for s in shape):
                raise _refuse(path, name, f"shape {shape}", f"{what}: a valid array shape")
            nbytes = math.prod(shape) * dtype.itemsize
            if header + nbytes != info.file_size:
                raise _refuse(path, name, f"shape {shape} of {dtype} ({nbytes} bytes)",
                              f"{what}: an array header that matches the member's "
                              f"{info.file_size - header} data bytes (the header is damaged)")
            data = bytearray(nbytes)
            if m.readinto(data) != nbytes or m.read(1):
                raise ValueError("the member's data is shorter or longer than its header says")
    except ConfigError:
        raise
    except (ValueError, OSError, EOFError, zlib.error, zipfile.BadZipFile, RuntimeError,
            SyntaxError, TypeError, MemoryError) as exc:
        raise _refuse(path, name, _short(exc), f"{what}: an undamaged array (the compressed data "
                      "or the array header is damaged)") from None
    arr = np.frombuffer(data, dtype=dtype)
    return arr.reshape(shape[::-1]).transpose() if fortran else arr.reshape(shape)
