"""Robot parameters to and from plain dictionaries (JSON, TOML).

``params_from_dict`` is strict: an unknown key or a value of the wrong kind
raises :class:`swmr.errors.ParameterError` naming the key's path.
"""

from __future__ import annotations

import dataclasses
import enum
from typing import Any

from swmr.errors import InputFileError, ParameterError
from swmr.params import ArmParams, BaseParams, DriveParams, RobotParams, SuspensionParams, TireParams, WheelParams

SECTIONS = {  # the tables of a robot document, by key: their parameter classes
    "base": BaseParams,
    "wheel": WheelParams,
    "suspension": SuspensionParams,
    "tire": TireParams,
    "drive": DriveParams,
}


def params_to_dict(params: RobotParams) -> dict:
    """Plain nested dict of ``params`` (tuples as lists, enums as strings)."""

    def plain(x):
        if dataclasses.is_dataclass(x):  # the fields one gives (an ArmSpec's derived ones are read from its file)
            return {f.name: plain(getattr(x, f.name)) for f in dataclasses.fields(x) if f.init}
        if isinstance(x, enum.Enum):
            return x.value
        if isinstance(x, (tuple, list)):
            return [plain(v) for v in x]
        return x

    return plain(params)


def _build(cls, data: Any, where: str):
    if not isinstance(data, dict):
        raise ParameterError(where, data, "must be a table of keys")
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise ParameterError(f"{where}.{unknown[0]}", data[unknown[0]], f"is not a key of {where} {sorted(names)}")
    try:
        return cls(**data)
    except InputFileError:
        raise  # a file at fault (an arm's URDF): its message names it
    except ParameterError as err:
        raise err.with_prefix(where) from None
    except TypeError as err:
        raise ParameterError(where, data, f"is missing keys ({err})") from None


def params_from_dict(data: dict, base: RobotParams | None = None) -> RobotParams:
    """Robot parameters from a nested dict; missing sections come from ``base``.

    Args:
        data: Keys ``name``, ``base``, ``wheel``, ``suspension``, ``tire``, ``drive``,
            ``arms`` (list of arm tables: :class:`ArmParams` fields, or with a key ``urdf`` the
            fields of :class:`swmr.urdf_arm.ArmSpec`), ``gravity``, ``traction``, ``steering``.
        base: Defaults for the sections ``data`` does not give (default:
            :class:`RobotParams` defaults).
    """
    base = base if base is not None else RobotParams()
    if not isinstance(data, dict):
        raise ParameterError("robot", data, "must be a table of keys")
    allowed = {f.name for f in dataclasses.fields(RobotParams)}
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise ParameterError(f"robot.{unknown[0]}", data[unknown[0]], f"is not a key of robot {sorted(allowed)}")
    changes: dict[str, Any] = {}
    if isinstance(data.get("base"), dict) and "urdf" in data["base"]:  # the rigid part of a whole-robot URDF
        from swmr.urdf_base import BaseSpec

        changes["base"] = _build(BaseSpec, data["base"], "base")
    for key, cls in SECTIONS.items():
        if key in changes:
            continue
        if key in data:
            section = dict(dataclasses.asdict(getattr(base, key)))
            if not isinstance(data[key], dict):
                raise ParameterError(key, data[key], "must be a table of keys")
            section.update(data[key])
            changes[key] = _build(cls, section, key)
    if "arms" in data:
        if not isinstance(data["arms"], list):
            raise ParameterError("arms", data["arms"], "must be a list of arm tables")
        arms = []
        for i, arm in enumerate(data["arms"]):
            if isinstance(arm, dict) and "urdf" in arm:  # an arm from a URDF file
                from swmr.urdf_arm import ArmSpec

                arms.append(_build(ArmSpec, arm, f"arms[{i}]"))
            else:
                arms.append(_build(ArmParams, arm, f"arms[{i}]"))
        changes["arms"] = tuple(arms)
    for key in ("name", "gravity", "traction", "steering"):
        if key in data:
            changes[key] = data[key]
    return dataclasses.replace(base, **changes)
