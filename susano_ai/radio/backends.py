"""The radio backends by name, and ``make_link``: the link ``radio.backend`` asks for.

:data:`BACKENDS` maps each backend name to a factory ``(settings, team_color, log) -> RadioLink``.
It is a read-only mapping built once from the link modules (python-can's backend table, without
the plug-in loading); a test or a tool that needs another backend passes its own mapping to
:func:`make_link`. This is the only radio module that imports every backend.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from types import MappingProxyType
from typing import Any

from susano_ai.radio.base import NullLink, RadioLink
from susano_ai.radio.link import XBeeLink
from susano_ai.radio.simlink import GrSimLink, SimProtocolLink
from susano_ai.settings import RadioSettings

LinkFactory = Callable[[RadioSettings, str, Any], RadioLink]


def _xbee(settings: RadioSettings, team_color: str, log: Any) -> RadioLink:
    return XBeeLink(settings, log=log)


def _sim(settings: RadioSettings, team_color: str, log: Any) -> RadioLink:
    port = settings.sim_blue_port if team_color == "blue" else settings.sim_yellow_port
    return SimProtocolLink(settings, settings.sim_host, port, log=log)


def _grsim(settings: RadioSettings, team_color: str, log: Any) -> RadioLink:
    return GrSimLink(settings, team_color == "yellow", log=log)


def _none(settings: RadioSettings, team_color: str, log: Any) -> RadioLink:
    return NullLink()


BACKENDS: Mapping[str, LinkFactory] = MappingProxyType(
    {"xbee": _xbee, "sim": _sim, "grsim": _grsim, "none": _none}
)


def make_link(
    settings: RadioSettings,
    team_color: str,
    log: Any = None,
    *,
    backends: Mapping[str, LinkFactory] = BACKENDS,
) -> RadioLink:
    """The link ``radio.backend`` names, for the team ``team_color`` ("blue" / "yellow").
    Raises ``ValueError`` naming a backend that ``backends`` does not know."""
    factory = backends.get(settings.backend)
    if factory is None:
        raise ValueError(
            f"unknown radio backend {settings.backend!r} (known: {', '.join(sorted(backends))})"
        )
    return factory(settings, team_color, log)


__all__ = ["BACKENDS", "LinkFactory", "make_link"]
