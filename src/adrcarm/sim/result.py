"""The result of a run: labelled time series plus the configuration that produced them."""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._infra.files import atomic_write
from .._infra.jsonable import default
from .._infra.npzfile import read_npz
from ..errors import ConfigError


@dataclass
class SimResult:
    """Labelled time series of one run.

    Attributes
    ----------
    time : (N,) s.
    signals : name -> (N, n) array. Standard names (docs/architecture.md): ``q_ref, qd_ref`` joint
        reference; ``q, qd`` true link state; ``q_motor, qd_motor`` true motor state [motor rad];
        ``y_motor`` encoder sample; ``i_cmd, i`` commanded and actual current [A]; ``tau_load``
        [N m]; controller internals as ``ctrl.<name>``.
    config : the resolved configuration (JSON-able), saved with the data.
    meta : free information (timings, versions, experiment name).
    """

    time: np.ndarray
    signals: dict[str, np.ndarray]
    config: dict = field(default_factory=dict)
    meta: dict = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.signals[name]
        except KeyError:
            raise KeyError(f"no signal {name!r}; signals are {sorted(self.signals)}") from None

    def __contains__(self, name: str) -> bool:
        return name in self.signals

    @property
    def names(self) -> list[str]:
        return list(self.signals)

    def q_measured(self, eta) -> np.ndarray:
        """Joint angles as the encoders see them, ``y_motor / eta`` [rad]."""
        return self.signals["y_motor"] / np.asarray(eta)

    # ------------------------------------------------------------------ files
    def save(self, path) -> Path:
        """Write an ``.npz`` (atomically: a half-written file never appears under ``path``)."""
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_suffix(".npz")
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {f"signal/{k}": v for k, v in self.signals.items()}
        arrays["time"] = self.time
        arrays["config_json"] = np.array(json.dumps(self.config, default=json_default))
        arrays["meta_json"] = np.array(json.dumps(self.meta, default=json_default))
        with atomic_write(path, "wb") as fh:  # the user's umask, not mkstemp's 0600
            np.savez_compressed(fh, **arrays)
        return path

    @classmethod
    def load(cls, path) -> "SimResult":
        """Read a file written by :meth:`save`; a wrong file stops with a clear message."""
        path = Path(path)
        if not path.is_file():
            raise ConfigError(path, "result file", str(path), "an existing .npz written by adrcarm")
        what = "an .npz written by adrcarm's SimResult.save"
        z = read_npz(path, what)
        for key in ("time", "config_json", "meta_json"):
            if key not in z:
                raise ConfigError(path, key, "missing", f"{what} (it holds {', '.join(sorted(z)) or 'nothing'})")
        time = z["time"]
        if time.ndim != 1 or time.dtype.kind not in "iuf":
            raise ConfigError(path, "time", f"{time.dtype} of shape {time.shape}", "a vector of times [s]")
        signals = {}
        for k, a in z.items():
            if k.startswith("signal/"):
                if a.dtype.kind not in "biuf" or a.ndim == 0 or a.shape[0] != time.size:
                    raise ConfigError(path, k, f"{a.dtype} of shape {a.shape}",
                                      f"real numbers, one row per time sample ({time.size})")
                signals[k[len("signal/"):]] = a
            elif k not in ("time", "config_json", "meta_json"):
                raise ConfigError(path, k, "an array that is not a signal", f"{what}: time, signal/<name>, "
                                  "config_json and meta_json")
        config = _json_member(path, z, "config_json", what)
        meta = _json_member(path, z, "meta_json", what)
        return cls(time=time, signals=signals, config=config, meta=meta)

    def to_csv(self, path) -> Path:
        """One row per sample: ``time``, then ``<signal>[<joint>]`` columns (joints from 1)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        header = ["time"]
        cols = [self.time[:, None]]
        for name, arr in self.signals.items():
            a = arr.reshape(len(self.time), -1)
            header += [f"{name}[{j + 1}]" for j in range(a.shape[1])]
            cols.append(a)
        table = np.hstack(cols)
        with atomic_write(path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(header)
            w.writerows(table.tolist())
        return path


def _json_member(path, z, key, what) -> dict:
    a = z[key]
    if a.dtype.kind != "U" or a.shape != ():
        raise ConfigError(path, key, f"{a.dtype} of shape {a.shape}", "one JSON text")
    try:
        d = json.loads(str(a))
    except (ValueError, RecursionError) as exc:
        raise ConfigError(path, key, str(a)[:60], f"{what}: JSON text ({str(exc)[:60]})") from None
    if not isinstance(d, dict):
        raise ConfigError(path, key, str(a)[:60], "a JSON object {...}")
    return d


#: ``json.dumps(default=...)`` for NumPy arrays and scalars and paths (anything else: str)
json_default = default(nonfinite="keep", other=str)
