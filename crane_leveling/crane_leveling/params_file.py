"""The controller's ROS 2 parameter files, one per vehicle (ROS-free).

A vehicle ``config/vehicles/<stem>.yaml`` has its controller configuration in
``crane_leveling/config/<stem>.params.yaml`` (installed to ``share/crane_leveling/config/``),
the file that ``crane-sim run``, the launch file and the README's ``ros2 run`` line pass with
``--params-file``. Its one entry, ``/**/leveling_controller``, addresses the controller node in
any namespace and holds every parameter of :class:`~crane_leveling.law.LevelingParams`
(``enabled`` is the node's ``leveling_enabled``). The files are written by
:func:`params_file_text` (``crane-sim controller-params VEHICLE``); a test regenerates them
from the vehicle files and compares, so no number is maintained by hand in two places.
"""

from __future__ import annotations

import json
from dataclasses import fields
from pathlib import Path

from .law import LevelingParams

NODE_NAME = "leveling_controller"
NODE_KEY = "/**/" + NODE_NAME
"""Params-file entry of the controller: the node ``leveling_controller`` in any namespace."""
FILE_SUFFIX = ".params.yaml"
DEFAULT_VEHICLE = "ns1600a"
"""Stem of the default vehicle's file (config/vehicles/ns1600a.yaml), whose values are the
node's and LevelingParams' defaults."""
#: LevelingParams field -> node parameter name
PARAM_NAMES: dict[str, str] = {
    f.name: ("leveling_enabled" if f.name == "enabled" else f.name) for f in fields(LevelingParams)
}
#: node-only parameters a params file may hold besides those of LevelingParams
NODE_ONLY = ("pair_timeout", "use_sim_time", "vehicle_file", "realtime", "realtime_priority")


def params_file_name(vehicle_stem: str) -> str:
    """``ns1600a`` -> ``ns1600a.params.yaml``."""
    return vehicle_stem + FILE_SUFFIX


def node_key_matches(key: str) -> bool:
    """Does a params-file entry (node name or wildcard) address the controller node?"""
    name = key.lstrip("/")
    return name in ("**", "*", NODE_NAME) or name.endswith(("/" + NODE_NAME, "/**"))


def _yaml_scalar(value: bool | int | float | str) -> str:
    """A YAML 1.1 scalar that PyYAML and rcl read back as the same typed value."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        text = repr(value)
        mantissa, e, exponent = text.partition("e")
        if "." not in mantissa:
            mantissa += ".0"  # 1e-05 is a string to YAML 1.1; 1.0e-05 a float
        if e and exponent[0] not in "+-":
            exponent = "+" + exponent
        return mantissa + (e + exponent if e else "")
    return value


def params_file_text(params: LevelingParams, vehicle: str, source: str) -> str:
    """The params file of ``params`` for ``vehicle`` (a name), made from ``source`` (a path)."""
    lines = [
        f"# Leveling controller parameters for the {vehicle} (from {source}).",
        "# Generated: crane-sim controller-params " + source,
        "# Do not edit by hand; test/test_controller_config.py checks it against the vehicle.",
        "# ros2 run crane_leveling controller --ros-args --params-file <this file> "
        "-p use_sim_time:=true",
        "# SI units (m, s, rad); see docs/controller.md for each parameter.",
        f"{NODE_KEY}:",
        "  ros__parameters:",
    ]
    for f in fields(LevelingParams):
        lines.append(f"    {PARAM_NAMES[f.name]}: {_yaml_scalar(getattr(params, f.name))}")
    return "\n".join(lines) + "\n"


def load_params_file(path: str | Path) -> LevelingParams:
    """The controller's parameters in a params file (its entries for the node, in order,
    over the LevelingParams defaults). Raises ValueError ``"FILE: KEY: RULE"``."""
    import yaml

    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise ValueError(f"{path}: <top>: cannot be read ({exc.__class__.__name__})") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path}: <top>: must be a mapping of node names")
    by_param = {name: field for field, name in PARAM_NAMES.items()}
    values: dict[str, object] = {}
    for key, entry in data.items():
        if not node_key_matches(str(key)):
            continue
        params = entry.get("ros__parameters") if isinstance(entry, dict) else None
        if not isinstance(params, dict):
            raise ValueError(f"{path}: {key}.ros__parameters: must be a mapping")
        for name, value in params.items():
            if name in by_param:
                values[by_param[name]] = value
            elif name not in NODE_ONLY:
                raise ValueError(f"{path}: {key}.ros__parameters.{name}: unknown parameter")
    try:
        return LevelingParams(**values)  # type: ignore[arg-type]
    except ValueError as exc:
        raise ValueError(f"{path}: {NODE_KEY}.ros__parameters.{exc}") from None


CONFIG_FORMAT = "crane_leveling/controller_config/1"
"""``format`` of the JSON the controller publishes on /crane/controller_config."""


def params_json(params: LevelingParams, node: str = NODE_NAME) -> str:
    """The controller configuration as published on /crane/controller_config (a
    std_msgs/String): ``{"format", "node", "parameters": {node parameter name: value}}``."""
    values = {PARAM_NAMES[f.name]: getattr(params, f.name) for f in fields(LevelingParams)}
    return json.dumps({"format": CONFIG_FORMAT, "node": node, "parameters": values}, sort_keys=True)


def params_from_json(text: str) -> LevelingParams:
    """Inverse of :func:`params_json`; ValueError (one line) for anything else."""
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"not JSON ({exc.msg})") from None
    if (
        not isinstance(doc, dict)
        or doc.get("format") != CONFIG_FORMAT
        or not isinstance(doc.get("parameters"), dict)
    ):
        raise ValueError(f"not a {CONFIG_FORMAT} document")
    by_param = {name: field for field, name in PARAM_NAMES.items()}
    unknown = sorted(set(doc["parameters"]) - set(by_param))
    if unknown:
        raise ValueError(f"unknown parameter {unknown[0]}")
    return LevelingParams(**{by_param[k]: v for k, v in doc["parameters"].items()})
