"""The robot command payload: one broadcast frame per tick carrying every robot's command.

Pure codec (no I/O). The byte layout is specified in ``docs/radio.md``; in short, all
multi-byte fields little-endian::

    header  0  magic 0x53 ('S')
            1  version (1)
            2  sequence number, uint16
            4  robot count N (0..16)
    robot   5 + 8*i  (8 bytes each)
            +0 id (bits 0-3), stop (bit 4), chip (bit 5), dribbler level 0..3 (bits 6-7)
            +1 forward int16, 1 mm/s
            +3 left    int16, 1 mm/s
            +5 angular int16, 1 mrad/s (counter-clockwise)
            +7 kick speed uint8, 0.05 m/s (a chip when bit 5 is set)
    trailer 5 + 8*N  CRC-16/CCITT-FALSE over every byte before it, uint16

Eleven robots make 95 bytes, within the 100-byte RF payload of an 802.15.4 frame.
"""

from __future__ import annotations

import binascii
import math
import struct
from collections.abc import Sequence
from dataclasses import dataclass

from susano_ai.radio.types import RobotCommand

MAGIC = 0x53
VERSION = 1
HEADER_SIZE = 5
ROBOT_SIZE = 8
CRC_SIZE = 2
MAX_ROBOTS = 16
# The most robots one 802.15.4 frame (100 bytes of RF data) can carry.
MAX_RF_PAYLOAD = 100
MAX_ROBOTS_PER_RF_FRAME = (MAX_RF_PAYLOAD - HEADER_SIZE - CRC_SIZE) // ROBOT_SIZE

VELOCITY_SCALE = 1000.0  # units per m/s (1 mm/s)
ANGULAR_SCALE = 1000.0  # units per rad/s (1 mrad/s)
KICK_UNIT = 0.05  # m/s per unit
DRIBBLER_LEVELS = 3  # levels 0..3; fraction = level / 3
INT16_LIMIT = 32767
KICK_LIMIT = 255
_KICK_SCALE = 1.0 / KICK_UNIT

FLAG_STOP = 0x10
FLAG_CHIP = 0x20
DRIBBLER_SHIFT = 6

_HEADER = struct.Struct("<BBHB")
_ROBOT = struct.Struct("<BhhhB")
_CRC = struct.Struct("<H")


class PayloadError(ValueError):
    """A payload that cannot be decoded. ``reason`` is a short stable code for counting:
    ``too_short``, ``bad_magic``, ``unknown_version``, ``bad_count``, ``wrong_length``,
    ``bad_checksum``, ``duplicate_id``."""

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(f"{reason}: {message}")
        self.reason = reason


@dataclass(frozen=True, slots=True)
class RadioFrame:
    """A decoded payload: the sequence number and one command per robot, in frame order,
    with the quantised values the robot will execute."""

    seq: int
    commands: tuple[RobotCommand, ...]
    version: int = VERSION


def crc16_ccitt(data: bytes | bytearray | memoryview, crc: int = 0xFFFF) -> int:
    """CRC-16/CCITT-FALSE: polynomial 0x1021, init 0xFFFF, no reflection, no final xor.
    ``crc16_ccitt(b"123456789") == 0x29B1``. (``binascii.crc_hqx`` is this CRC, in C.)"""
    return binascii.crc_hqx(data, crc)


def _quantise(value: float, scale: float, limit: int) -> int:
    """Round half away from zero, clamped to +-limit."""
    scaled = value * scale
    if scaled >= limit:
        return limit
    if scaled <= -limit:
        return -limit
    return int(scaled + 0.5) if scaled >= 0.0 else -int(0.5 - scaled)


def _q16(scaled: float) -> int:
    """Round half away from zero and clamp to +-32767 (``scaled`` may be infinite)."""
    if scaled >= 0.0:
        return int(scaled + 0.5) if scaled < INT16_LIMIT else INT16_LIMIT
    return -int(0.5 - scaled) if scaled > -INT16_LIMIT else -INT16_LIMIT


def _robot_fields(command: RobotCommand) -> tuple[int, int, int, int, int]:
    forward, left, angular = command.forward, command.left, command.angular
    kick, chip, dribbler = command.kick, command.chip, command.dribbler
    isfinite = math.isfinite
    if not (
        isfinite(forward)
        and isfinite(left)
        and isfinite(angular)
        and isfinite(kick)
        and isfinite(chip)
        and isfinite(dribbler)
    ):
        # A non-finite value anywhere makes this robot a stop command: nothing else is trusted.
        return (command.id | FLAG_STOP, 0, 0, 0, 0)
    first = command.id | FLAG_STOP if command.stop else command.id
    # A chip wins over a straight kick when its quantised speed is above zero.
    units = _quantise(chip, _KICK_SCALE, KICK_LIMIT) if chip > 0.0 else 0
    if units > 0:
        first |= FLAG_CHIP
    elif kick > 0.0:
        units = _quantise(kick, _KICK_SCALE, KICK_LIMIT)
    if dribbler > 0.0:
        level = _quantise(dribbler if dribbler < 1.0 else 1.0, DRIBBLER_LEVELS, DRIBBLER_LEVELS)
        first |= level << DRIBBLER_SHIFT
    return (
        first,
        _q16(forward * VELOCITY_SCALE),
        _q16(left * VELOCITY_SCALE),
        _q16(angular * ANGULAR_SCALE),
        units,
    )


# One struct per robot count: the whole frame body is packed in one call.
_BODIES = tuple(struct.Struct("<BBHB" + "BhhhB" * count) for count in range(MAX_ROBOTS + 1))


def frame_size(count: int) -> int:
    """Bytes of a payload carrying ``count`` robots."""
    return HEADER_SIZE + ROBOT_SIZE * count + CRC_SIZE


def encode_frame(seq: int, commands: Sequence[RobotCommand]) -> bytes:
    """Encode one tick's commands. ``seq`` is taken modulo 65536. Values are clamped to the
    representable range; a command with any NaN or infinite field is sent as a stop.

    Raises ``ValueError`` for more than 16 commands, an id outside 0..15 or a repeated id
    (these are programming errors upstream, not data to be clamped)."""
    if len(commands) > MAX_ROBOTS:
        raise ValueError(f"at most {MAX_ROBOTS} robots per frame, got {len(commands)}")
    seen = 0
    values: list[int] = [MAGIC, VERSION, seq & 0xFFFF, len(commands)]
    for command in commands:
        robot_id = command.id
        if not 0 <= robot_id < MAX_ROBOTS:
            raise ValueError(f"robot id {robot_id} outside 0..{MAX_ROBOTS - 1}")
        bit = 1 << robot_id
        if seen & bit:
            raise ValueError(f"robot id {robot_id} appears twice")
        seen |= bit
        values += _robot_fields(command)
    body = _BODIES[len(commands)].pack(*values)
    return body + _CRC.pack(binascii.crc_hqx(body, 0xFFFF))


def split_commands(
    commands: Sequence[RobotCommand], per_frame: int = MAX_ROBOTS_PER_RF_FRAME
) -> list[Sequence[RobotCommand]]:
    """Commands cut into groups that each fit one RF frame (one group for up to 11 robots)."""
    if len(commands) <= per_frame:
        return [commands]
    return [commands[i : i + per_frame] for i in range(0, len(commands), per_frame)]


def encode_frames(seq: int, commands: Sequence[RobotCommand]) -> tuple[bytes, ...]:
    """One tick's commands as the radio payloads that carry them: one payload for up to 11
    robots, more (each with the same ``seq``) when they do not fit one RF frame."""
    return tuple(encode_frame(seq, group) for group in split_commands(commands))


def decode_frame(data: bytes | bytearray | memoryview) -> RadioFrame:
    """Decode one payload, or raise :class:`PayloadError` saying why it is refused."""
    raw = bytes(data)
    if len(raw) < HEADER_SIZE + CRC_SIZE:
        raise PayloadError("too_short", f"{len(raw)} bytes, a payload has at least 7")
    magic, version, seq, count = _HEADER.unpack_from(raw, 0)
    if magic != MAGIC:
        raise PayloadError("bad_magic", f"first byte 0x{magic:02X}, expected 0x{MAGIC:02X}")
    if version != VERSION:
        raise PayloadError("unknown_version", f"version {version}, this decoder knows {VERSION}")
    if count > MAX_ROBOTS:
        raise PayloadError("bad_count", f"robot count {count} above {MAX_ROBOTS}")
    if len(raw) != frame_size(count):
        raise PayloadError(
            "wrong_length", f"{len(raw)} bytes, {count} robots need {frame_size(count)}"
        )
    (crc,) = _CRC.unpack_from(raw, len(raw) - CRC_SIZE)
    expected = crc16_ccitt(memoryview(raw)[: len(raw) - CRC_SIZE])
    if crc != expected:
        raise PayloadError("bad_checksum", f"CRC 0x{crc:04X}, computed 0x{expected:04X}")
    commands = []
    seen = 0
    for i in range(count):
        first, forward, left, angular, kick = _ROBOT.unpack_from(raw, HEADER_SIZE + ROBOT_SIZE * i)
        robot_id = first & 0x0F
        if seen & (1 << robot_id):
            raise PayloadError("duplicate_id", f"robot id {robot_id} appears twice")
        seen |= 1 << robot_id
        speed = kick * KICK_UNIT
        chip = bool(first & FLAG_CHIP)
        commands.append(
            RobotCommand(
                id=robot_id,
                forward=forward / VELOCITY_SCALE,
                left=left / VELOCITY_SCALE,
                angular=angular / ANGULAR_SCALE,
                kick=0.0 if chip else speed,
                chip=speed if chip else 0.0,
                dribbler=(first >> DRIBBLER_SHIFT) / DRIBBLER_LEVELS,
                stop=bool(first & FLAG_STOP),
            )
        )
    return RadioFrame(seq=seq, commands=tuple(commands), version=version)


__all__ = [
    "MAX_ROBOTS",
    "MAX_ROBOTS_PER_RF_FRAME",
    "PayloadError",
    "RadioFrame",
    "crc16_ccitt",
    "decode_frame",
    "encode_frame",
    "frame_size",
    "split_commands",
]
