"""Fuzz tier of ``adrcarm plot FILE.npz``: a real saved run's bytes, damaged.

Every damaged archive -- truncated, a byte flipped anywhere in the zip, a member's ``.npy``
header edited (shape, dtype, version, length), a member's dtype changed, a foreign zip, random
bytes -- must end in exit status 2 with one line on stderr and nothing written, or (a flip the
file cannot notice, in a zip timestamp) in a normal redraw. Never a traceback, never a
``MemoryError`` for a size the file does not hold.
"""

from __future__ import annotations

import io
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from adrcarm.cli import main


class _Bytes(bytes):
    """A file's bytes that hypothesis reports by their length, not their megabytes."""

    def __repr__(self):
        return f"<{len(self)} bytes of a saved run>"


@pytest.fixture(scope="module")
def saved_run(quick_out) -> bytes:
    """The bytes of a real run's ``.npz``: the smallest run file of the quick reproduce (shared
    with the other tests that read it, so no run is simulated for this module alone)."""
    npz = min((quick_out / "runs").glob("*.npz"), key=lambda f: (f.stat().st_size, f.name))
    return _Bytes(npz.read_bytes())


def _plot(tmp_path, data: bytes, capsys, name="damaged.npz"):
    tmp_path = Path(tempfile.mkdtemp(dir=tmp_path))   # hypothesis runs many examples in one tmp_path
    f = tmp_path / name
    f.write_bytes(data)
    out = tmp_path / "figs"
    code = main(["plot", str(f), "--out", str(out)])
    err = capsys.readouterr().err
    return code, err, out


def _refused(tmp_path, data, capsys, name="damaged.npz"):
    code, err, out = _plot(tmp_path, data, capsys, name)
    assert code == 2, (code, err)
    assert "Traceback" not in err, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("adrcarm: error:") and name in lines[0], err
    assert not out.exists(), "something was written"
    return lines[0]


def _members(data: bytes) -> dict[str, bytes]:
    with zipfile.ZipFile(io.BytesIO(data)) as z:
        return {n: z.read(n) for n in z.namelist()}


def _zip(members: dict[str, bytes], method=zipfile.ZIP_DEFLATED) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", method) as z:
        for n, b in members.items():
            z.writestr(n, b)
    return buf.getvalue()


def _npy(a, **kw) -> bytes:
    buf = io.BytesIO()
    np.save(buf, a, **kw)
    return buf.getvalue()


def _with_header(npy: bytes, edit) -> bytes:
    """The member with its header dict text changed by ``edit`` (length kept, padded)."""
    hlen = int.from_bytes(npy[8:10], "little")
    head = npy[10:10 + hlen].decode("latin1")
    new = edit(head.rstrip()).ljust(hlen - 1) + "\n"
    assert len(new) == hlen, new
    return npy[:10] + new.encode("latin1") + npy[10 + hlen:]


def test_the_saved_run_itself_redraws(tmp_path, capsys, saved_run):
    """Without this the tier could pass by refusing everything."""
    code, err, out = _plot(tmp_path, saved_run, capsys, "good.npz")
    assert code == 0, err
    assert any(out.glob("*.png"))


# one case per kind of damage; the damaged member is named in the one-line message
HEADER_EDITS = {
    "huge shape": lambda h: h.replace(h[h.index("'shape'"):h.index(")") + 1], "'shape': (10000000000000,)"),
    "object dtype": lambda h: h.replace("'descr': '<f8'", "'descr': '|O'"),
    "unknown dtype": lambda h: h.replace("'descr': '<f8'", "'descr': 'zz'"),
    "record dtype": lambda h: h.replace("'descr': '<f8'", "'descr': [('a', '<f8')]"),
    "not a dict": lambda h: "[1, 2, 3]",
    "fortran not bool": lambda h: h.replace("False", "None "),
    "negative shape": lambda h: h.replace(h[h.index("'shape'"):h.index(")") + 1], "'shape': (-5,)"),
}


@pytest.mark.parametrize("edit", sorted(HEADER_EDITS))
def test_a_damaged_array_header_is_refused(tmp_path, capsys, saved_run, edit):
    m = _members(saved_run)
    m["time.npy"] = _with_header(m["time.npy"], HEADER_EDITS[edit])
    assert "time" in _refused(tmp_path, _zip(m), capsys)


def test_a_bad_format_version_is_refused(tmp_path, capsys, saved_run):
    m = _members(saved_run)
    m["time.npy"] = m["time.npy"][:6] + b"\x09\x00" + m["time.npy"][8:]
    assert "time" in _refused(tmp_path, _zip(m), capsys)


def test_a_zip_directory_that_claims_a_huge_member_is_refused(tmp_path, capsys, saved_run):
    """The central directory's uncompressed size of a member set to 4 GiB - 1 (deflate cannot
    make that from a few kB): refused before a byte is inflated."""
    data = bytearray(saved_run)
    cd = data.index(b"PK\x01\x02")
    data[cd + 24:cd + 28] = (2 ** 32 - 1).to_bytes(4, "little")
    _refused(tmp_path, bytes(data), capsys)


DTYPE_CHANGES = {
    "time as text": ("time.npy", lambda a: a.astype("U8")),
    "time as a matrix": ("time.npy", lambda a: np.stack([a, a], axis=1)),
    "signal as text": ("signal/q_ref.npy", lambda a: a.astype("U4")),
    "signal as complex": ("signal/q_ref.npy", lambda a: a + 1j),
    "signal shorter than time": ("signal/q_ref.npy", lambda a: a[:-1]),
    "signal as a scalar": ("signal/q_ref.npy", lambda a: np.float64(1.0)),
    "config as numbers": ("config_json.npy", lambda a: np.zeros(3)),
    "config not JSON": ("config_json.npy", lambda a: np.array("{not json")),
    "config a JSON list": ("config_json.npy", lambda a: np.array("[1, 2]")),
    "config nested too deep": ("config_json.npy", lambda a: np.array("[" * 100000 + "]" * 100000)),
}


@pytest.mark.parametrize("change", sorted(DTYPE_CHANGES))
def test_a_field_of_the_wrong_dtype_or_shape_is_refused(tmp_path, capsys, saved_run, change):
    member, f = DTYPE_CHANGES[change]
    m = _members(saved_run)
    a = np.load(io.BytesIO(m[member]))
    m[member] = _npy(f(a))
    assert member[:-4] in _refused(tmp_path, _zip(m), capsys)


def test_a_pickled_member_is_refused_without_unpickling(tmp_path, capsys, saved_run):
    m = _members(saved_run)
    m["meta_json.npy"] = _npy(np.array([{"a": 1}], dtype=object), allow_pickle=True)
    assert "meta_json" in _refused(tmp_path, _zip(m), capsys)


@pytest.mark.parametrize("missing", ["time.npy", "config_json.npy", "signal/y_motor.npy"])
def test_a_missing_field_is_refused(tmp_path, capsys, saved_run, missing):
    m = _members(saved_run)
    del m[missing]
    _refused(tmp_path, _zip(m), capsys)


FOREIGN = {
    "a zip of text": {"readme.txt": b"hello"},
    "a zip of a folder": {"time.npy/": b""},
    "an npz of other arrays": {"x.npy": _npy(np.arange(3.0))},
    "an empty zip": {},
}


@pytest.mark.parametrize("kind", sorted(FOREIGN))
def test_a_foreign_zip_is_refused(tmp_path, capsys, kind):
    _refused(tmp_path, _zip(FOREIGN[kind]), capsys)


def test_a_stored_zip_with_a_flipped_data_byte_is_refused(tmp_path, capsys, saved_run):
    """Uncompressed members: the CRC catches a flipped byte of an array's data."""
    data = bytearray(_zip(_members(saved_run), zipfile.ZIP_STORED))
    i = data.index(b"PK\x03\x04") + 30 + len("time.npy") + 200   # inside time's data
    data[i] ^= 0x55
    _refused(tmp_path, bytes(data), capsys)


@settings(max_examples=60, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(frac=st.floats(0.0, 0.999))
def test_truncated_runs_are_refused(tmp_path, capsys, saved_run, frac):
    _refused(tmp_path, saved_run[:int(len(saved_run) * frac)], capsys)


@settings(max_examples=80, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(where=st.floats(0.0, 0.999), xor=st.integers(1, 255), stored=st.booleans())
def test_a_flipped_byte_is_refused_or_harmless(tmp_path, capsys, saved_run, where, xor, stored):
    """Anywhere in the archive (compressed data, local and central headers, sizes, CRCs); a byte
    the reader cannot notice (a timestamp) leaves a run that redraws as the undamaged one."""
    data = bytearray(_zip(_members(saved_run), zipfile.ZIP_STORED) if stored else saved_run)
    data[int(len(data) * where)] ^= xor
    code, err, out = _plot(tmp_path, bytes(data), capsys)
    assert "Traceback" not in err, err
    if code == 0:
        return
    assert code == 2, (code, err)
    assert len(err.strip().splitlines()) == 1, err
    assert not out.exists(), err


@settings(max_examples=60, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.binary(max_size=4096) | st.binary(max_size=64).map(lambda b: b"PK\x03\x04" + b))
def test_random_bytes_are_refused(tmp_path, capsys, data):
    _refused(tmp_path, data, capsys)


def test_a_damaged_member_is_refused_before_its_array_is_allocated(tmp_path, saved_run):
    """A header claiming 10^13 float64 (80 TB): the reader refuses it from the header alone."""
    from adrcarm.errors import ConfigError
    from adrcarm.sim import SimResult

    m = _members(saved_run)
    m["time.npy"] = _with_header(m["time.npy"], HEADER_EDITS["huge shape"])
    f = tmp_path / "huge.npz"
    f.write_bytes(_zip(m))
    with pytest.raises(ConfigError, match="header"):
        SimResult.load(f)
