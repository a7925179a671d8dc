"""Checks at start that need the machine, not just the configuration file.

The loader checks that ``vision.interface`` is an IPv4 address; only the machine can say whether
it is one of ITS addresses. Without this check a wrong address is accepted and the vision edge
fails to join and restarts every half second for ever; with it the daemon does not start and
says why in one line (``susano-ai run`` and ``sim`` exit 2).
"""

from __future__ import annotations

import socket
import struct

from ..config import Config, ConfigError

ANY = "0.0.0.0"


def check_interfaces(cfg: Config) -> None:
    """Each multicast source the daemon will join (vision, and the referee when enabled) can be
    joined on its configured interface: the address is this machine's (a socket binds to it)
    and the group can be joined there. ``0.0.0.0`` lets the kernel choose at every (re)open, so
    it is not tried here. Raises :class:`ConfigError` naming the key."""
    check_interface("vision", cfg.vision.group, cfg.vision.interface)
    if cfg.referee.enabled:
        check_interface("referee", cfg.referee.group, cfg.referee.interface)


def check_interface(section: str, group: str, interface: str) -> None:
    if interface == ANY:
        return
    key = f"{section}.interface"
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
    try:
        try:
            sock.bind((interface, 0))
        except OSError as exc:
            raise ConfigError(
                f"{key}: '{interface}' is not an address of this machine ({exc.strerror}); "
                f"use the address of the network card that sees {section}, or {ANY}"
            ) from None
        mreq = struct.pack("4s4s", socket.inet_aton(group), socket.inet_aton(interface))
        try:
            sock.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, mreq)
        except OSError as exc:
            raise ConfigError(
                f"{key}: cannot join {section}.group {group} on {interface} ({exc.strerror})"
            ) from None
    finally:
        sock.close()
