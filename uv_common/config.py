"""Each parameter written once: a config dataclass field carries its default, its description with
the unit, and its range; a node's parameter rows (:class:`uv_common.ros.Param`) are made from it.

No rclpy here, so the algorithm modules that own the config classes stay free of it::

    @dataclass(frozen=True)
    class DWAConfig:
        passing_distance_m: float = setting(2.0, 'smallest allowed clearance [m]', 0.0, 50.0)

    PARAMS = param_rows(DWAConfig)            # in the node (uv_common.ros.param_rows)
    cfg = from_values(DWAConfig, p)           # the node's parameter values -> the config
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, TypeVar

T = TypeVar('T')

_KEY = 'uv_setting'


@dataclass(frozen=True)
class Setting:
    """What a config field says of itself as a parameter: description (with unit), inclusive
    range (None = any), allowed strings, whether an empty string is a value, read-only.
    """

    description: str
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] | None = None
    allow_empty: bool = False
    read_only: bool = False


def setting(default: Any, description: str, low: float | None = None, high: float | None = None, *,
            choices: tuple[str, ...] | None = None, allow_empty: bool = False, read_only: bool = False) -> Any:
    """A dataclass field with its parameter description and range (lists: give a tuple default)."""
    meta = {_KEY: Setting(description, low, high, choices, allow_empty, read_only)}
    if isinstance(default, (list, tuple)):
        value = tuple(default)
        return dataclasses.field(default=value, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def settings(cls: type) -> list[tuple[str, Any, Setting]]:
    """(name, default, Setting) of every field of ``cls`` made with :func:`setting`, in order."""
    out = []
    for f in dataclasses.fields(cls):
        s = f.metadata.get(_KEY)
        if s is not None:
            out.append((f.name, f.default, s))
    return out


def from_values(cls: type[T], values: Mapping[str, Any], **overrides: Any) -> T:
    """An instance of config ``cls`` from parameter values (only its own fields are taken;
    lists become tuples), with ``overrides`` on top.
    """
    names = {f.name for f in dataclasses.fields(cls)}
    kwargs = {k: (tuple(v) if isinstance(v, list) else v) for k, v in values.items() if k in names}
    kwargs.update(overrides)
    return cls(**kwargs)
