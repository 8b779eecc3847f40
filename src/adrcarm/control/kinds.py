"""The one registry of controller kinds.

A kind is what a scenario, ``adrcarm run --controller``, ``adrcarm analyze --controllers`` and a
study name: one :class:`ControllerKind` record. It reads one gains table of the gains files
(``[adrc]``, ``[pi]``, ``[adrc2]``: its :attr:`~ControllerKind.config_cls`), may change some of
that table's values (:meth:`ControllerKind.apply`, the only place a kind's changes are made),
builds its :attr:`~ControllerKind.controller_cls` and runs its compiled
:attr:`~ControllerKind.tasks` on parameter records of :attr:`~ControllerKind.params_cls`, which
:func:`register` hands to the simulator's disk-cached loop (:func:`adrcarm.sim.engine.register_tasks`).

Adding a kind is one :func:`register` call (and the code of a new controller, if it has one);
every list of kinds in the package reads this registry when it is used: :data:`TABLE_OF`,
:data:`LABEL_OF` and :data:`NAMES` are live views of it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Callable

from ..errors import ConfigError
from ..sim import engine as _engine
from .adrc import (CascadeADRC, CascadeADRCParams, SecondOrderADRC, SecondOrderADRCParams,
                   adrc2_update, adrc_position, adrc_velocity)
from .config import DEFAULT_TICK, ADRC2Config, ADRCConfig, PIConfig, load_controller_config, set_table_source
from .pi import CascadePI, CascadePIParams, pi_position, pi_velocity

__all__ = ["ControllerKind", "register", "unregister", "get", "names", "tables", "table_class",
           "kind_of_config", "TABLE_OF", "LABEL_OF", "ANALYSIS_LABEL_OF", "NAMES"]


@dataclass(frozen=True)
class ControllerKind:
    """One controller kind.

    Attributes
    ----------
    name : what files and the command line call it (``"pi+ff"``).
    label : its name in figures, tables and reports (summary.md, study.md).
    analysis_label : its name in ``adrcarm analyze``'s tables and Bode plots.
    table : the gains table it reads (``"adrc"``, ``"pi"``, ``"adrc2"``).
    config_cls : the configuration dataclass of that table.
    controller_cls : ``controller_cls(config, nominal_robot, reference, u_ff=None)``.
    params_cls : the class of its controller's parameter record.
    tasks : its compiled tasks, in list order (what ``controller.compiled().tasks`` runs).
    changes : ``(field, value)`` pairs put over the table's values, defaults and file alike.
    """

    name: str
    label: str
    analysis_label: str
    table: str
    config_cls: type
    controller_cls: Callable
    params_cls: type
    tasks: tuple
    changes: tuple = ()

    def apply(self, cfg):
        """``cfg`` (a configuration of :attr:`table`) with this kind's changes."""
        return dataclasses.replace(cfg, **dict(self.changes)) if self.changes else cfg

    def load_config(self, path=None, tick: float = DEFAULT_TICK, n: int = 6, *, table: dict | None = None):
        """The configuration this kind runs with: :func:`load_controller_config` of its table,
        then :meth:`apply`."""
        return self.apply(load_controller_config(path, self.table, tick=tick, n=n, table=table))

    def build(self, cfg, robot, reference, u_ff=None):
        """The controller of ``cfg`` on the (nominal) ``robot`` along ``reference``."""
        return self.controller_cls(cfg, robot, reference, u_ff=u_ff)


_KINDS: dict[str, ControllerKind] = {}


def register(kind: ControllerKind) -> ControllerKind:
    """Add ``kind`` (its name unused, its table read by one configuration class) and give its
    tasks to the simulator's disk-cached loop."""
    if kind.name in _KINDS:
        raise ValueError(f"controller kind {kind.name!r} is registered already")
    other = table_class(kind.table)
    if other is not None and other is not kind.config_cls:
        raise ValueError(f"table {kind.table!r} is read by {other.__name__}, not {kind.config_cls.__name__}")
    _engine.register_tasks(kind.params_cls, kind.tasks)
    _KINDS[kind.name] = kind
    return kind


def unregister(name: str) -> None:
    """Remove the kind ``name`` (and its tasks from the simulator, if no other kind shares them)."""
    kind = _KINDS.pop(name, None)
    if kind is not None and not any(k.params_cls is kind.params_cls for k in _KINDS.values()):
        _engine.unregister_tasks(kind.params_cls)


def names() -> tuple[str, ...]:
    """The registered kinds' names, in registration order."""
    return tuple(_KINDS)


def get(name: str, source=None, key: str = "controller") -> ControllerKind:
    """The kind ``name``; a ConfigError naming ``source`` and ``key`` for an unknown one."""
    try:
        return _KINDS[name]
    except (KeyError, TypeError):
        raise ConfigError(source, key, name, f"one of {', '.join(_KINDS)}") from None


def tables() -> dict[str, type]:
    """Every gains table a kind reads -> its configuration class (first use first)."""
    out: dict[str, type] = {}
    for k in _KINDS.values():
        out.setdefault(k.table, k.config_cls)
    return out


def table_class(table: str):
    """The configuration class of gains table ``table``, or None."""
    return tables().get(table)


def kind_of_config(cfg) -> str | None:
    """The gains table whose configuration class ``cfg`` is an instance of, or None."""
    return next((t for t, cls in tables().items() if isinstance(cfg, cls)), None)


class _View(Mapping):
    """A read-only mapping kind name -> ``get(kind)``, read from the registry at every use."""

    def __init__(self, get_value):
        self._get = get_value

    def __getitem__(self, name):
        return self._get(_KINDS[name])

    def __iter__(self):
        return iter(list(_KINDS))

    def __len__(self):
        return len(_KINDS)

    def __repr__(self):
        return repr(dict(self))


class _Names(Sequence):
    """The kinds' names as a sequence (argparse ``choices``), read from the registry at every use."""

    def __getitem__(self, i):
        return names()[i]

    def __len__(self):
        return len(_KINDS)

    def __contains__(self, name):
        return name in _KINDS

    def __repr__(self):
        return repr(names())


set_table_source(tables)        # the gains files read the tables of the registered kinds

#: kind -> the gains table it reads
TABLE_OF = _View(lambda k: k.table)
#: kind -> its name in figures, tables and reports
LABEL_OF = _View(lambda k: k.label)
#: kind -> its name in ``adrcarm analyze``'s tables and plots
ANALYSIS_LABEL_OF = _View(lambda k: k.analysis_label)
#: the kinds' names
NAMES = _Names()


# --- the package's kinds ----------------------------------------------------------------------
register(ControllerKind("adrc", "ADRC", "ADRC (Table 2, fal ESO linearised)", "adrc", ADRCConfig,
                        CascadeADRC, CascadeADRCParams, (adrc_position, adrc_velocity)))
register(ControllerKind("pi", "PI", "PI (paper)", "pi", PIConfig, CascadePI, CascadePIParams,
                        (pi_position, pi_velocity)))
#: the paper's PI given the ADRC's velocity and current feedforward
register(ControllerKind("pi+ff", "PI + feedforward", "PI + feedforward", "pi", PIConfig, CascadePI,
                        CascadePIParams, (pi_position, pi_velocity),
                        (("feedforward", "full"), ("velocity_feedforward", True))))
#: the cascade ADRC with linear, exactly discretised observers
register(ControllerKind("adrc-leso", "ADRC, linear ESO", "ADRC, linear ESO", "adrc", ADRCConfig,
                        CascadeADRC, CascadeADRCParams, (adrc_position, adrc_velocity),
                        (("eso", "linear_exact"),)))
register(ControllerKind("adrc2", "ADRC (2nd order)", "second-order ADRC", "adrc2", ADRC2Config,
                        SecondOrderADRC, SecondOrderADRCParams, (adrc2_update,)))

