"""Scenario files: one TOML names everything a run needs (docs/scenarios.md).

``load_scenario_dict(name_or_path) -> (dict, source)`` reads a shipped scenario or a file;
``resolve(d, source) -> Scenario`` validates it and fills in every default;
``set_dotted(d, "plant.payload.mass", 5.0)`` edits a copy by dotted key;
``Scenario.runs() -> [RunSpec]`` one per controller, ``RunSpec.key()`` the sha256 of the resolved run;
``execute_run(spec) -> RunOutcome`` simulates one run in this process, with typed ``Metrics``.
"""

__all__ = ["CONTROLLER_KINDS", "CONTROLLER_LABELS", "ControllerSpec", "FeedforwardKey", "LoadSpec", "Metrics",
           "NominalSpec", "PATH_KINDS", "PLANT_PRESETS", "PlantSpec", "RobotRef", "RunOutcome", "RunSpec", "Scenario", "TICK",
           "builtin_robot", "cached_robot", "dumps_scenario", "execute_run", "get_dotted", "load_scenario",
           "load_scenario_dict", "resolve", "set_dotted", "shipped_scenarios"]

from .._infra.lazy import exports as _exports  # noqa: E402

#: each public name -> its module, imported when the name is first read (naming the shipped
#: scenarios or the plant presets imports no simulator)
_WHERE = {**dict.fromkeys(("TICK", "ControllerSpec", "LoadSpec", "NominalSpec", "PlantSpec", "RobotRef", "RunSpec",
                           "Scenario", "resolve"), "spec"),
          "builtin_robot": "robots:builtin", "cached_robot": "robots:robot",
          **dict.fromkeys(("FeedforwardKey", "Metrics", "RunOutcome", "execute_run"), "run"),
          **dict.fromkeys(("CONTROLLER_KINDS", "CONTROLLER_LABELS", "PATH_KINDS", "PLANT_PRESETS", "get_dotted",
                           "load_scenario_dict", "set_dotted", "shipped_scenarios"), "schema"),
          **dict.fromkeys(("dumps_scenario", "load_scenario"), "toml")}
__getattr__, __dir__ = _exports(__name__, _WHERE)
