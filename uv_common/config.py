"""Each parameter written once: a config dataclass field carries its default, its description with
the unit, and its range; a node's parameter rows (:class:`Param`) are made from it
(:func:`param_rows`), and ``uv_common.ros`` declares them with descriptors.

No rclpy here, so the algorithm modules that own the config classes stay free of it::

    @dataclass(frozen=True)
    class DWAConfig:
        passing_distance_m: float = setting(2.0, 'smallest allowed clearance [m]', 0.0, 50.0)

    PARAMS = param_rows(DWAConfig)            # the node's rows
    cfg = from_values(DWAConfig, p)           # the node's parameter values -> the config
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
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


@dataclass(frozen=True)
class Param:
    """One declared parameter: default, description with unit, inclusive range (None = any),
    the allowed strings of an enumeration, and whether an empty string is a value (else it is
    refused: an empty required path is "not set").
    """

    name: str
    default: Any
    description: str
    low: float | None = None
    high: float | None = None
    read_only: bool = False
    choices: tuple[str, ...] | None = None
    allow_empty: bool = False

    def problem(self, value: Any) -> str | None:
        """Why ``value`` is not acceptable for this parameter, or None."""
        if isinstance(self.default, str):
            if not isinstance(value, str):
                return f'expected a string, got {value!r}'
            if self.choices is not None and value not in self.choices:
                return f'{value!r} is not one of {", ".join(self.choices)}'
            if not value and not self.allow_empty:
                return 'required (an empty string is not a value)'
            return None
        if _float_list(self.default):
            if not isinstance(value, (list, tuple)) or len(value) != len(self.default) or \
                    not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                            for v in value):
                shown = list(value) if isinstance(value, (list, tuple)) else value
                return f'expected {len(self.default)} finite numbers, got {shown!r}'
            return None
        if isinstance(self.default, bool):
            return None if isinstance(value, bool) else f'expected true or false, got {value!r}'
        if isinstance(self.default, (int, float)):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                return f'expected a number, got {value!r}'
            if isinstance(self.default, int) and not isinstance(value, int):
                return f'expected an integer, got {value!r}'
            if self.low is not None and not (value >= self.low):
                return f'{value!r} is below the minimum {self.low:g}'
            if self.high is not None and not (value <= self.high):
                return f'{value!r} is above the maximum {self.high:g}'
        return None


def _float_list(default: Any) -> bool:
    """True for the default of a float-array parameter (a mount's offsets or angles)."""
    return isinstance(default, (list, tuple)) and bool(default) and all(isinstance(v, float) for v in default)


def param_rows(cls: type, *, skip: Sequence[str] = (), **renamed_defaults: Any) -> list[Param]:
    """The parameter rows of a config dataclass's :func:`uv_common.config.setting` fields (the one
    home of their defaults, units and ranges); ``skip`` leaves some out, keyword arguments give
    a node's own default for a field (written once, there).
    """
    rows = []
    for name, default, s in settings(cls):
        if name in skip:
            continue
        default = renamed_defaults.get(name, default)
        rows.append(Param(name, list(default) if isinstance(default, tuple) else default, s.description,
                          s.low, s.high, read_only=s.read_only, choices=s.choices, allow_empty=s.allow_empty))
    return rows
