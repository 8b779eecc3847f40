"""Reading TOML files (robot descriptions, controller gains) with one kind of error.

Whatever is wrong with the file itself -- missing, a folder, a named pipe or device, unreadable,
too large, not UTF-8, not TOML, nested beyond reason -- becomes one
:class:`~adrcarm.errors.ConfigError` naming the file and the fix. The file is opened only after
``os.stat`` shows a regular file, so a FIFO or a terminal given by mistake cannot block the
process, and it is read with a size cap so ``/dev/zero``-like surprises cannot exhaust memory.
"""

from __future__ import annotations

import os
import stat
import tomllib
from pathlib import Path

from ..errors import ConfigError

#: Largest TOML file accepted [bytes]. A robot file with every comment is ~8 kB and a controller
#: file ~6 kB; 4 MiB is three orders of magnitude above that and still parses in well under a
#: second, so anything larger is not a hand-written configuration.
MAX_TOML_BYTES = 4 * 1024 * 1024

#: Deepest nesting of arrays/inline tables accepted. adrcarm's formats nest two levels (a table
#: of arrays of numbers); tomllib recurses once per level and overflows the interpreter stack
#: near 1000, so a depth check after parsing cannot help: the text is scanned before parsing.
MAX_NESTING = 32


def _nesting_depth(text: str) -> int:
    """Largest depth of ``[``/``{`` nesting inside values, ignoring strings and comments.

    Table headers (``[a]``, ``[[a]]``) open at the start of a line and are closed at once; they
    count as depth 1 or 2, which is harmless against :data:`MAX_NESTING`.
    """
    depth = best = 0
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if c == "#":
            j = text.find("\n", i)
            i = n if j < 0 else j
            continue
        if c in "\"'":
            triple = text.startswith(c * 3, i)
            end_tok = c * 3 if triple else c
            j = i + len(end_tok)
            while j < n:
                if c == '"' and text[j] == "\\":
                    j += 2
                    continue
                if text.startswith(end_tok, j):
                    break
                if not triple and text[j] == "\n":
                    break
                j += 1
            i = j + len(end_tok)
            continue
        if c in "[{":
            depth += 1
            if depth > best:
                best = depth
                if best > MAX_NESTING:
                    return best
        elif c in "]}":
            depth = max(0, depth - 1)
        i += 1
    return best


def check_regular_file(path, what: str = "file") -> Path:
    """Return ``Path(path)`` if it names an existing regular file, else raise ``ConfigError``.

    Uses ``os.stat`` (no ``open``), so a FIFO, socket or device is refused without blocking.
    """
    path = Path(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise ConfigError(path, "<file>", str(path), f"{what} not found; check the path") from None
    except NotADirectoryError:
        raise ConfigError(path, "<file>", str(path),
                          f"{what} not found: a part of the path is not a folder") from None
    except PermissionError:
        raise ConfigError(path, "<file>", str(path),
                          f"{what} cannot be reached: permission denied on a folder of the path; "
                          "check its permissions") from None
    except OSError as exc:  # name too long, loop of symlinks, I/O error
        raise ConfigError(path, "<file>", str(path),
                          f"{what} cannot be opened ({exc.strerror or exc}); check the path") from None
    except ValueError:  # embedded NUL byte
        raise ConfigError(None, "<file>", str(path), "a path without NUL characters") from None
    if stat.S_ISDIR(st.st_mode):
        raise ConfigError(path, "<file>", str(path), f"a {what}, not a folder")
    if not stat.S_ISREG(st.st_mode):
        kind = ("a named pipe (FIFO)" if stat.S_ISFIFO(st.st_mode) else
                "a socket" if stat.S_ISSOCK(st.st_mode) else
                "a device" if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode) else
                "not a regular file")
        raise ConfigError(path, "<file>", str(path),
                          f"a regular {what}; this is {kind} (save the content to a file first)")
    return path


def read_toml(path) -> dict:
    """Read a TOML file; every way the file can be wrong becomes a :class:`ConfigError`.

    Raises
    ------
    ConfigError
        Missing, a folder, not a regular file (FIFO, device), unreadable (permissions), larger
        than :data:`MAX_TOML_BYTES`, not UTF-8 text, nested deeper than :data:`MAX_NESTING`, or
        a TOML syntax error (line and column given).
    """
    path = check_regular_file(path, "TOML file")
    try:
        with open(path, "rb") as fh:
            raw = fh.read(MAX_TOML_BYTES + 1)
    except PermissionError:
        raise ConfigError(path, "<file>", str(path),
                          "a file you may read: permission denied; check its permissions "
                          "(chmod u+r) or copy it") from None
    except OSError as exc:
        raise ConfigError(path, "<file>", str(path),
                          f"a readable file ({exc.strerror or exc})") from None
    if len(raw) > MAX_TOML_BYTES:
        raise ConfigError(path, "<file>", f"more than {MAX_TOML_BYTES} bytes",
                          f"a TOML configuration of at most {MAX_TOML_BYTES // 1024 // 1024} MiB; "
                          "this is not a hand-written configuration file")
    if raw.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise ConfigError(path, "<encoding>", "UTF-16 (byte-order mark)",
                          "UTF-8 text (TOML files must be UTF-8); re-save the file as UTF-8")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        if b"\x00" in raw[:4096]:
            what = "binary data, not text"
        else:
            what = "text in another encoding (Latin-1, Windows-1252, ...)"
        raise ConfigError(path, "<encoding>", f"byte 0x{raw[exc.start]:02x} on line {line}",
                          f"UTF-8 text (TOML files must be UTF-8); this looks like {what}; "
                          "re-save the file as UTF-8") from None
    if text.startswith("\ufeff"):
        text = text[1:]  # a UTF-8 byte-order mark, as some editors write it: harmless
    if "\x00" in text:
        line = text[: text.index("\x00")].count("\n") + 1
        raise ConfigError(path, "<encoding>", f"NUL character on line {line}",
                          "a text file (this looks like binary data)")
    depth = _nesting_depth(text)
    if depth > MAX_NESTING:
        raise ConfigError(path, "<syntax>", f"arrays or tables nested more than {MAX_NESTING} deep",
                          "a flat configuration (adrcarm's formats nest two levels)")
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(path, "<syntax>", str(exc),
                          "TOML syntax error (line/column above); fix the file") from None
    except RecursionError:  # pragma: no cover - the nesting scan above comes first
        raise ConfigError(path, "<syntax>", "nesting too deep",
                          "a flat configuration (adrcarm's formats nest two levels)") from None
    # dotted keys and table headers ([a.b.c...]) nest without brackets: measure the result,
    # without recursion
    # and integers beyond 64 bits, which TOML 1.0 does not allow but tomllib returns (they
    # cannot even be converted to float)
    stack = [(doc, 1, "")]
    while stack:
        node, depth, where = stack.pop()
        if depth > MAX_NESTING:
            raise ConfigError(path, "<syntax>",
                              f"tables or keys nested more than {MAX_NESTING} deep",
                              "a flat configuration (adrcarm's formats nest two levels)")
        items = node.items() if isinstance(node, dict) else enumerate(node)
        for k, c in items:
            key = f"{where}.{k}" if isinstance(k, str) and where else (
                k if isinstance(k, str) else f"{where}[{k}]")
            if isinstance(c, (dict, list)):
                stack.append((c, depth + 1, key))
            elif isinstance(c, int) and not isinstance(c, bool) and not -2**63 <= c < 2**63:
                shown = f"{str(c)[:12]}... ({len(str(c))} digits)"
                raise ConfigError(path, key, shown, "an integer within 64 bits (TOML 1.0: "
                                  "-2^63 .. 2^63 - 1); a number this large is not meant")
    return doc
