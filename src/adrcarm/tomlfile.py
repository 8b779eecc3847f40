"""Reading TOML files (robot descriptions, controller gains) with one kind of error."""

from __future__ import annotations

import tomllib
from pathlib import Path

from .errors import ConfigError


def read_toml(path) -> dict:
    """Read a TOML file; a missing file or a syntax error becomes a :class:`ConfigError`."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError(path, "<file>", str(path), "file not found; check the path") from None
    except IsADirectoryError:
        raise ConfigError(path, "<file>", str(path), "a TOML file, not a folder") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(path, "<syntax>", str(exc),
                          "TOML syntax error (line/column above); fix the file") from None
