"""A command's output folder (``--out`` of reproduce, run, analyze, tune): checked, locked, replaced whole.

* :func:`check_folder` refuses, before any work starts, a path that cannot become a folder
  adrcarm writes into: empty, too long for the file system, a file (or a file on the way), a
  FIFO or device, or a folder that cannot be read and written. One :class:`ConfigError` names it.
* :class:`OutputFolder` (used as ``with OutputFolder(out) as st: ...; st.commit()``):
  - takes the lock ``OUT/.adrcarm.lock`` holding its pid (and the process start time, so a reused
    pid is not mistaken for the owner). A live owner makes the second run stop with a message;
    the lock of a dead process is taken over;
  - removes staging folders that dead runs left behind (``OUT/.partial-*``, and
    ``.OUT.partial-*`` beside it from earlier versions);
  - builds the new results in ``OUT/.partial-<pid>-<random>`` (same file system, so the final
    moves are renames);
  - ``commit()`` moves the new files in and deletes the files of the previous run that the new
    one did not write (listed in ``OUT/.adrcarm-files``; ``runs/*`` of a folder written before
    that list existed), so the folder never mixes the NPZ sets of two runs;
  - on an error or interrupt removes the staging folder, releases the lock, and removes ``OUT``
    again if this run created it: the folder is left as it was.
"""

from __future__ import annotations

import contextlib
import os
import secrets
import shutil
import stat
from pathlib import Path

from .files import write_text
from .process import deferred_interrupts
from ..errors import ConfigError

LOCK_NAME = ".adrcarm.lock"
MANIFEST_NAME = ".adrcarm-files"
PARTIAL_PREFIX = ".partial-"
_HELD: set[str] = set()


def _name_max(folder: Path) -> int:
    try:
        return os.pathconf(folder, "PC_NAME_MAX")
    except (OSError, ValueError, AttributeError):
        return 255


def _path_max(folder: Path) -> int:
    try:
        return os.pathconf(folder, "PC_PATH_MAX")
    except (OSError, ValueError, AttributeError):
        return 4096


def _nearest_existing(path: Path) -> Path:
    p = path
    while not os.path.lexists(p) and p != p.parent:
        p = p.parent
    return p


def check_folder(out, option: str = "--out", create: bool = False) -> Path:
    """Refuse an ``out`` that cannot be (made into) a folder this process writes; return it.

    With ``create`` the folder (and its parents) are made. Raises :class:`ConfigError` naming
    ``option``, the value and what would be right.
    """
    text = os.fspath(out) if out is not None else ""
    if text == "":
        raise ConfigError(None, option, text, "a folder path (an empty path would mean the current "
                          "folder; write --out . for that)")
    if "\0" in text:
        raise ConfigError(None, option, text, "a folder path without NUL characters")
    path = Path(text)
    absolute = Path(os.path.abspath(text))
    anchor = _nearest_existing(absolute)
    limit = _name_max(anchor if anchor.is_dir() else anchor.parent)
    for part in absolute.parts:
        if len(os.fsencode(part)) > limit:
            raise ConfigError(None, option, text, f"a path whose every name is at most {limit} bytes "
                              f"long (the file system's limit); {part[:20]!r}... has "
                              f"{len(os.fsencode(part))}")
    pmax = _path_max(anchor if anchor.is_dir() else anchor.parent)
    if len(os.fsencode(str(absolute))) + 64 >= pmax:  # room for the staging and run file names
        raise ConfigError(None, option, text, f"a path shorter than {pmax - 64} bytes (the file "
                          f"system allows {pmax}; adrcarm adds file names below it)")
    if os.path.lexists(absolute):
        try:
            st = os.stat(absolute)
        except OSError as exc:
            raise ConfigError(None, option, text, f"a folder adrcarm can reach ({exc.strerror})") from None
        if not stat.S_ISDIR(st.st_mode):
            kind = _kind(st.st_mode)
            raise ConfigError(None, option, text, f"a folder (this path is {kind}); choose another name")
        _check_access(absolute, option, text)
    else:
        if not anchor.is_dir():
            kind = _kind(os.stat(anchor).st_mode) if anchor.exists() else "missing"
            raise ConfigError(None, option, text, f"a folder path ({str(anchor)!r} on the way is "
                              f"{kind}, not a folder)")
        _check_access(anchor, option, text, creating=True)
        if create:
            try:
                absolute.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise ConfigError(None, option, text, f"a folder adrcarm can create ({exc.strerror})") from None
    return path


def _kind(mode: int) -> str:
    if stat.S_ISREG(mode):
        return "a file"
    if stat.S_ISFIFO(mode):
        return "a named pipe (FIFO)"
    if stat.S_ISSOCK(mode):
        return "a socket"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    return "not a folder"


def _check_access(folder: Path, option: str, text: str, creating: bool = False) -> None:
    need = os.W_OK | os.X_OK | (0 if creating else os.R_OK)
    if not os.access(folder, need, effective_ids=os.access in os.supports_effective_ids):
        what = f"a folder adrcarm can create (no write permission in {str(folder)!r})" if creating \
            else "a folder adrcarm can read and write (permission denied)"
        raise ConfigError(None, option, text, what)


# ---------------------------------------------------------------------------------- lock
def _start_time(pid: int) -> str:
    """The process start time in clock ticks since boot (Linux), '' where unknown."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            data = fh.read().decode("ascii", "replace")
        return data.rsplit(")", 1)[1].split()[19]
    except (OSError, IndexError):
        return ""


def _alive(pid: int, start: str) -> bool:
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    except OSError:
        return False
    now = _start_time(pid)
    return not (start and now and start != now)


def _read_lock(lock: Path) -> tuple[int, str]:
    try:
        parts = lock.read_text(encoding="ascii", errors="replace").split()
        return int(parts[0]), (parts[1] if len(parts) > 1 else "")
    except (OSError, ValueError, IndexError):
        return -1, ""


class OutputFolder:
    """A locked output folder with a staging folder inside; see the module docstring."""

    def __init__(self, out, option: str = "--out"):
        self.option = option
        self.out = check_folder(out, option)
        self.text = os.fspath(out)
        self.created = not self.out.exists()
        try:
            self.out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ConfigError(None, option, self.text, f"a folder adrcarm can create ({exc.strerror})") from None
        self.lock = self.out / LOCK_NAME
        self.tmp: Path | None = None
        try:
            self._acquire()
            self._remove_stale()
            self.tmp = self.out / f"{PARTIAL_PREFIX}{os.getpid()}-{secrets.token_hex(4)}"
            self.tmp.mkdir()
        except BaseException:
            self._release()
            raise

    def _acquire(self) -> None:
        me = f"{os.getpid()} {_start_time(os.getpid())}\n"
        for _ in range(3):
            try:
                fd = os.open(self.lock, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
            except FileExistsError:
                pid, start = _read_lock(self.lock)
                mine = pid == os.getpid() and str(self.lock.resolve()) not in _HELD
                if pid != -1 and _alive(pid, start) and not mine:
                    raise ConfigError(None, self.option, self.text,
                                      f"a folder no other run is writing into (adrcarm pid {pid} "
                                      f"holds {str(self.lock)!r}); wait for it or choose another "
                                      "folder") from None
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(self.lock)  # a dead run's lock: take it over
                continue
            except OSError as exc:
                self._undo_mkdir()
                raise ConfigError(None, self.option, self.text,
                                  f"a folder adrcarm can write ({exc.strerror})") from None
            with os.fdopen(fd, "w") as fh:
                fh.write(me)
            _HELD.add(str(self.lock.resolve()))
            return
        raise ConfigError(None, self.option, self.text, "a folder no other run is writing into "
                          f"(could not take {str(self.lock)!r})")

    def _remove_stale(self) -> None:
        """Holding the lock, every staging folder left here is a dead run's."""
        for p in self.out.glob(PARTIAL_PREFIX + "*"):
            shutil.rmtree(p, ignore_errors=True)
        parent = self.out.resolve().parent
        with contextlib.suppress(OSError):
            for p in parent.glob(f".{self.out.resolve().name}.partial-*"):
                shutil.rmtree(p, ignore_errors=True)

    def _release(self) -> None:
        key = str(self.lock.resolve())
        if key in _HELD:
            _HELD.discard(key)
            with contextlib.suppress(FileNotFoundError):
                os.unlink(self.lock)
        self._undo_mkdir()

    def _undo_mkdir(self) -> None:
        if self.created:
            with contextlib.suppress(OSError):
                self.out.rmdir()  # only if still empty

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if self.tmp is not None:
            shutil.rmtree(self.tmp, ignore_errors=True)
        self._release()
        return False

    def commit(self) -> list[Path]:
        """Move the staged files into the folder; files of the previous run not written again go."""
        new = sorted(p.relative_to(self.tmp) for p in self.tmp.rglob("*") if p.is_file())
        old = self._previous()
        moved = []
        with deferred_interrupts():
            for rel in new:
                dst = self.out / rel
                dst.parent.mkdir(parents=True, exist_ok=True)
                os.replace(self.tmp / rel, dst)
                moved.append(dst)
            keep = set(new)
            for rel in sorted(old - keep):
                with contextlib.suppress(FileNotFoundError, IsADirectoryError):
                    (self.out / rel).unlink()
            for rel in sorted({r.parent for r in old - keep}, key=lambda p: -len(p.parts)):
                if rel != Path("."):
                    with contextlib.suppress(OSError):
                        (self.out / rel).rmdir()
            write_text(self.out / MANIFEST_NAME, "".join(f"{r.as_posix()}\n" for r in new))
            shutil.rmtree(self.tmp, ignore_errors=True)
            self.tmp = None
        return moved

    def _previous(self) -> set[Path]:
        """What the last run wrote here: its list, else (older folders) everything in runs/."""
        try:
            lines = (self.out / MANIFEST_NAME).read_text(encoding="utf-8").splitlines()
            rels = {Path(s) for s in lines if s.strip()}
            return {r for r in rels if not r.is_absolute() and ".." not in r.parts}
        except FileNotFoundError:
            runs = self.out / "runs"
            return {p.relative_to(self.out) for p in runs.glob("*") if p.is_file()} if runs.is_dir() else set()
        except (OSError, UnicodeDecodeError):
            return set()

