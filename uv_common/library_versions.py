"""The installed version of a library, and whether an adapter written for some versions of it may
use its private API (:mod:`uv_common.rclpy_take`, :mod:`uv_sim.tools.bag_flush`).
"""

from __future__ import annotations

import importlib.metadata


def installed_version(distribution: str) -> tuple[int, ...] | None:
    """The version of the installed ``distribution`` as numbers, or None when it says none."""
    try:
        text = importlib.metadata.version(distribution)
    except importlib.metadata.PackageNotFoundError:
        return None
    return tuple(int(p) for p in text.split('.') if p.isdigit())


def unsupported(name: str, version: tuple[int, ...] | None, supported: tuple[tuple[int, int], ...]) -> str | None:
    """Why ``version`` of library ``name`` is not one of the ``supported`` (major, minor), or None."""
    if version is not None and version[:2] in supported:
        return None
    shown = '.'.join(map(str, version)) if version else 'unknown'
    return f'{name} {shown} is not one of {", ".join(f"{a}.{b}.x" for a, b in supported)}'


def first_missing(obj: object, dotted_names: tuple[str, ...]) -> str | None:
    """The first of ``dotted_names`` (``'chunk.bio.tell'``) that ``obj`` does not have, or None."""
    for dotted in dotted_names:
        cur = obj
        for part in dotted.split('.'):
            cur = getattr(cur, part, None)
            if cur is None:
                return dotted
    return None
