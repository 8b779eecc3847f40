"""A package's public names imported from its modules when first read (PEP 562).

A package whose ``__init__`` imported every module would make naming anything in it (a
parser's choices, a list of shipped files) import all of it, the compiler and the numerical
libraries included. :func:`exports` gives the package a module ``__getattr__`` that imports the
module of a name when the name is first read, and a ``__dir__`` that lists the names.
"""

from __future__ import annotations

import importlib
import sys
import types

__all__ = ["exports"]


def exports(package: str, names: dict[str, str]):
    """``(__getattr__, __dir__)`` for ``package``: ``names`` maps each public name to the module
    that holds it (``"spec"``), or to ``"module:attribute"`` where the name is an alias. Any
    other name of a module of the package imports that module. A public name that is also the
    name of a module (``experiments.reproduce``, the function, in ``reproduce.py``) stays the
    object it names when that module is imported, as it did when ``__init__`` imported it."""
    module = sys.modules[package]
    module.__class__ = _Package
    module._lazy_names = dict(names)

    def __getattr__(name: str):
        where = names.get(name)
        if where is None:
            try:
                return importlib.import_module(f"{package}.{name}")
            except ModuleNotFoundError as exc:
                if exc.name != f"{package}.{name}":
                    raise
                raise AttributeError(f"module {package!r} has no attribute {name!r}") from None
        module, _, attr = where.partition(":")
        value = getattr(importlib.import_module(f"{package}.{module}"), attr or name)
        setattr(importlib.import_module(package), name, value)    # read once, then a plain attribute
        return value

    def __dir__():
        return sorted(set(names) | set(vars(importlib.import_module(package))))

    return __getattr__, __dir__


class _Package(types.ModuleType):
    """A package whose public names are not rebound to a module of the same name by its import."""

    def __setattr__(self, name, value):
        if (isinstance(value, types.ModuleType) and value.__name__ == f"{self.__name__}.{name}"
                and name in getattr(self, "_lazy_names", {})):
            getattr(self, name)          # the public name (imported now if it was not read before)
            return
        super().__setattr__(name, value)
