"""``swarm run --params-file``: robot parameters a user sets over the shipped defaults.

The file is a ROS 2 parameters file, as ``ros2_ws/params/robot.yaml`` is (and as
``ros2 run ... --ros-args --params-file`` takes one): ``/**`` or ``/**/robot`` (every robot
node, whatever its namespace) over ``ros__parameters``, holding any subset of the robot node's
parameters. A law's settings nest under the law (``lattice: {front_snap: 0.0}``) or are dotted
(``lattice.front_snap: 0.0``).

What the scenario fixes (d_u, the sensor, the speed limits), what a flag sets (``--law``,
``--raw``) and the per-robot seed cannot be set here: the file would silently lose, so it is
refused. Each value takes its parameter's type (an integer where a real is declared becomes a
real, since a ROS parameter's type is fixed when it is declared).
"""

from __future__ import annotations

from pathlib import Path

import yaml

from swarm_msgs_py import names

# Robot parameters a params file may not set, and where each one comes from instead: what
# swarm_cli.run.fixed_robot_parameters sets, and the seed (tests/test_params_file.py).
FIXED_ELSEWHERE = {
    "spacing": "the scenario's spacing",
    "sensing_radius": "the scenario's sensing.radius",
    "range_noise": "the scenario's sensing.range_noise (or --noise)",
    "bearing_noise": "the scenario's sensing.bearing_noise",
    "max_speed": "the scenario's robot.max_speed",
    "max_turn_rate": "the scenario's robot.max_turn_rate",
    "law": "--law",
    "filtered": "--raw",
    "seed": "the orchestrator (one per robot)",
}
# The keys that address every robot node (each is /robot_<k>/robot): one file serves them all.
_NODE_KEYS = ("/**", f"/**/{names.ROBOT_NODE}")


class ParamsFileError(ValueError):
    """A params file that cannot be used; the message names the file and the problem."""


def read_overrides(path: Path, defaults: dict) -> dict:
    """The parameters ``path`` sets, nested as ``defaults`` is (the robot node's parameters,
    from ``ros2_ws/params/robot.yaml``), each of its default's type.

    Raises:
        ParamsFileError: unreadable file, wrong layout, unknown or fixed parameter, bad type.
    """
    where = f"--params-file {path}"
    try:
        raw = yaml.safe_load(Path(path).read_text())
    except OSError as error:
        raise ParamsFileError(f"{where}: {error.strerror or error}") from None
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        line = f"line {mark.line + 1}: " if mark is not None else ""
        raise ParamsFileError(f"{where}: {line}not valid YAML") from None
    if not isinstance(raw, dict) or len(raw) != 1:
        raise ParamsFileError(f"{where}: expected one node entry ({' or '.join(_NODE_KEYS)}) "
                              f"holding ros__parameters")
    (node, body), = raw.items()
    if node not in _NODE_KEYS:
        raise ParamsFileError(f"{where}: node {node!r}: the file is for every robot, under "
                              f"{' or '.join(_NODE_KEYS)}")
    if not isinstance(body, dict) or not isinstance(body.get("ros__parameters"), dict) \
            or len(body) != 1:
        raise ParamsFileError(f"{where}: {node}: expected only a ros__parameters mapping")
    overrides: dict = {}
    for name, value in _flatten(body["ros__parameters"]).items():
        _set(overrides, name, _typed(where, name, value, defaults))
    return overrides


def merged(defaults: dict, overrides: dict) -> dict:
    """``defaults`` with ``overrides`` on top, the laws' blocks merged setting by setting."""
    values = {key: (dict(value) if isinstance(value, dict) else value)
              for key, value in defaults.items()}
    for key, value in overrides.items():
        if isinstance(value, dict):
            values.setdefault(key, {}).update(value)
        else:
            values[key] = value
    return values


def _flatten(parameters: dict, prefix: str = "") -> dict:
    """Nested and dotted names alike, as dotted names (``lattice.front_snap``)."""
    flat: dict = {}
    for key, value in parameters.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(_flatten(value, f"{name}."))
        else:
            flat[name] = value
    return flat


def _set(overrides: dict, name: str, value: object) -> None:
    law, dot, setting = name.partition(".")
    if dot:
        overrides.setdefault(law, {})[setting] = value
    else:
        overrides[name] = value


def _typed(where: str, name: str, value: object, defaults: dict) -> object:
    """``value`` as the type of parameter ``name``'s default, or ParamsFileError.

    The defaults file holds every parameter, each law's settings as a block, with the core's
    values and types (``tests/test_robot_params.py``), so it alone says what is known.
    """
    law, dot, setting = name.partition(".")
    if name in FIXED_ELSEWHERE:
        raise ParamsFileError(f"{where}: {name} is not a robot setting here: it comes from "
                              f"{FIXED_ELSEWHERE[name]}")
    if dot:
        laws = [key for key, block in defaults.items() if isinstance(block, dict)]
        if law not in laws:
            raise ParamsFileError(f"{where}: unknown parameter {name} (known laws: "
                                  f"{', '.join(laws)})")
        if setting not in defaults[law]:
            raise ParamsFileError(f"{where}: unknown parameter {name} (known settings of {law}: "
                                  f"{', '.join(defaults[law])})")
        default = defaults[law][setting]
    else:
        if name not in defaults or isinstance(defaults[name], dict):
            choices = ", ".join(sorted(k for k in defaults if k not in FIXED_ELSEWHERE))
            raise ParamsFileError(f"{where}: unknown parameter {name} (known: {choices})")
        default = defaults[name]
    if isinstance(default, bool):
        ok = isinstance(value, bool)
    elif isinstance(default, int):
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif isinstance(default, float):
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        value = float(value) if ok else value
    else:
        ok = isinstance(value, type(default))
    if not ok:
        raise ParamsFileError(f"{where}: {name}: expected {type(default).__name__} like its "
                              f"default {default!r}, got {value!r}")
    return value
