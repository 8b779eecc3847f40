"""Writing files: atomically (a reader never sees half a file) and with the user's umask.

``tempfile.mkstemp`` creates its file with mode 0600 whatever the umask says, so a figure or an
NPZ written through it and renamed into place cannot be read by another user of a shared results
folder. :func:`atomic_write` creates its temporary file with ``os.open(..., 0o666)`` instead: the
kernel applies the umask exactly as for any other new file (0644 under the usual umask 022).
"""

from __future__ import annotations

import contextlib
import os
import secrets
from pathlib import Path

#: mode requested for new files; the process umask is subtracted by the kernel
FILE_MODE = 0o666


@contextlib.contextmanager
def atomic_write(path, mode: str = "wb", encoding: str | None = None, newline: str | None = None):
    """Open a temporary file beside ``path`` for writing; on success move it onto ``path``.

    ``mode`` is ``"wb"`` or ``"w"`` (text, ``encoding`` default UTF-8). On any exception,
    KeyboardInterrupt included, the temporary file is removed and ``path`` is left as it was.
    """
    if mode not in ("wb", "w"):
        raise ValueError(f"atomic_write: mode must be 'wb' or 'w', not {mode!r}")
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{secrets.token_hex(4)}.tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), FILE_MODE)
    try:
        if mode == "wb":
            fh = os.fdopen(fd, "wb")
        else:
            fh = os.fdopen(fd, "w", encoding=encoding or "utf-8", newline=newline)
        with fh:
            yield fh
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def write_text(path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; returns ``path``."""
    with atomic_write(path, "w") as fh:
        fh.write(text)
    return Path(path)


def write_bytes(path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; returns ``path``."""
    with atomic_write(path, "wb") as fh:
        fh.write(data)
    return Path(path)


def check_input_file(path, option: str, what: str) -> Path:
    """Refuse, before anything runs, an input that is not a regular file this process can read.

    A named pipe would block the reader forever, a folder or device is not a file, and an
    unreadable file would surface as a traceback deep inside a loader; each becomes one
    :class:`~adrcarm.errors.ConfigError` naming ``option``, the path and ``what`` is expected.
    """
    import stat

    from ..errors import ConfigError

    text = os.fspath(path)
    if text == "":
        raise ConfigError(None, option, text, f"the path of {what}")
    if "\0" in text:
        raise ConfigError(None, option, text, f"the path of {what} (no NUL characters)")
    try:
        st = os.stat(text)
    except FileNotFoundError:
        raise ConfigError(None, option, text, f"{what}; no such file, check the path") from None
    except OSError as exc:
        raise ConfigError(None, option, text, f"{what} adrcarm can reach ({exc.strerror})") from None
    if stat.S_ISDIR(st.st_mode):
        raise ConfigError(None, option, text, f"{what}, not a folder")
    if not stat.S_ISREG(st.st_mode):
        kind = "a named pipe (FIFO)" if stat.S_ISFIFO(st.st_mode) else "a device or socket"
        raise ConfigError(None, option, text, f"{what}; this is {kind}, not a regular file")
    try:
        fd = os.open(text, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        try:
            os.read(fd, 1)
        finally:
            os.close(fd)
    except OSError as exc:
        raise ConfigError(None, option, text, f"{what} adrcarm can read ({exc.strerror})") from None
    return Path(text)
