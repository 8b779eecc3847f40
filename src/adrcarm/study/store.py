"""The results of a study: one Parquet row per run, written in complete parts.

``DIR/runs/part-*.parquet`` is a Parquet dataset (``pandas.read_parquet(DIR / "runs")``). Each
part is written to a hidden temporary file in the same folder and moved into place with
``os.replace``, so a reader -- and a study killed at any instant -- only ever sees complete parts
(pyarrow skips names starting with ``.`` or ``_``). Every part has the schema the store was
opened with, kept in ``DIR/runs/_common_metadata``; reopening a folder with another schema (a
study with other factors or metrics) is refused rather than mixed. A lock file keeps two study
processes from writing into one folder at once, so a run key is written once. A study stopped
before its first part (Ctrl-C while its cluster starts) removes what opening the store created
(:meth:`RunStore.close` with ``discard_if_empty``): a new folder is not left behind.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import os
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from ..errors import ConfigError


class RunStore:
    """The ``runs`` Parquet dataset of a study folder ``root``, opened for writing with ``schema``."""

    def __init__(self, root: Path, schema: pa.Schema):
        self.root = Path(root)
        self.dir = self.root / "runs"
        self.schema = schema
        #: what opening the store created, outermost first (removed again by a discarding close)
        self._created = [p for p in (*reversed(self.dir.parents), self.dir) if not os.path.lexists(p)]
        self._written = 0
        try:
            self.dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ConfigError(None, "--out", str(root), f"a folder adrcarm can write ({exc.strerror})") from None
        lock_path = self.root / ".study.lock"
        if not os.path.lexists(lock_path):
            self._created.append(lock_path)
        self._lock = open(lock_path, "w")
        try:
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self._lock.close()
            raise ConfigError(None, "--out", str(root), "a folder no other study is writing into "
                              "(another adrcarm study holds its lock)") from None
        for stale in self.dir.glob(".*.tmp"):  # left by a study killed while writing
            stale.unlink(missing_ok=True)
        meta = self.dir / "_common_metadata"
        if meta.exists():
            old = pq.read_schema(meta)
            if not old.equals(schema, check_metadata=False):
                ours, theirs = set(schema.names), set(old.names)
                diff = sorted(ours ^ theirs) or [f"{n}: {old.field(n).type} vs {schema.field(n).type}"
                                                 for n in schema.names if old.field(n).type != schema.field(n).type]
                raise ConfigError(None, "--out", str(root), "a new folder or one of this study: it holds runs "
                                  f"with other columns ({', '.join(diff[:6])})")
        else:
            _atomic(meta, lambda tmp: pq.write_metadata(schema, tmp))
            self._created.append(meta)

    def close(self, discard_if_empty: bool = False) -> None:
        """Release the lock. With ``discard_if_empty``, when no part was ever stored in the folder,
        first remove what opening it created (folders only if nothing else was put in them)."""
        if self._lock.closed:
            return
        try:
            if discard_if_empty and not self._written and not any(self.dir.glob("part-*.parquet")):
                for p in reversed(self._created):   # the lock file goes while it is still held
                    with contextlib.suppress(OSError):
                        p.rmdir() if p.is_dir() and not p.is_symlink() else p.unlink()
        finally:
            fcntl.flock(self._lock, fcntl.LOCK_UN)
            self._lock.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def stored_keys(self) -> set[str]:
        """Keys of the runs already stored (read from the ``key`` column of every part)."""
        parts = sorted(self.dir.glob("part-*.parquet"))
        keys: set[str] = set()
        for p in parts:
            keys.update(pq.read_table(p, columns=["key"]).column("key").to_pylist())
        return keys

    def write(self, rows: list[dict]) -> Path | None:
        """One part from ``rows`` (dicts with the schema's columns); returns its path."""
        if not rows:
            return None
        cols = {name: [r.get(name) for r in rows] for name in self.schema.names}
        table = pa.Table.from_pydict(cols, schema=self.schema)
        # named by the runs it holds (each run is stored once): the same study writes the same names
        keys = "\n".join(sorted(str(r.get("key")) for r in rows))
        final = self.dir / f"part-{hashlib.sha256(keys.encode()).hexdigest()[:16]}.parquet"
        _atomic(final, lambda tmp: pq.write_table(table, tmp))
        self._written += 1
        return final

    def read(self):
        """All stored rows as a pandas DataFrame."""
        import pandas as pd

        if not any(self.dir.glob("part-*.parquet")):
            return pd.DataFrame({n: pd.Series(dtype=object) for n in self.schema.names})
        return pd.read_parquet(self.dir)


def _atomic(final: Path, write) -> None:
    tmp = final.parent / f".{final.name}.{os.getpid()}.tmp"
    try:
        write(str(tmp))
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, final)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
