"""HIL protocol v2: the UDP datagrams between the plant and the controller, and their bookkeeping.

Every datagram is one message, little endian, laid out as a header, a payload and a CRC-32 trailer:

============ ======= =======================================================================
field        type    meaning
============ ======= =======================================================================
magic        4s      ``b"AUVH"``
version      u8      2
kind         u8      1 = state (plant -> controller), 2 = command (controller -> plant), 3 = stop
flags        u16     bit 0 (`HANDSHAKE`): a start-up state, resent until answered (not counted as
                     a duplicate); other bits 0
session      u64     the run's session id: the plant draws it (or takes ``--session``); the
                     controller takes it from ``--session`` or adopts the first valid state's
seq          u32     state: the control period k (0, 1, 2, ...); command: the k of the state it
                     answers; stop: the number of states the plant sent
payload      ...     the fields of `STATE`, `COMMAND` or `STOP` below, in that order
crc32        u32     ``zlib.crc32`` of every byte before it (header and payload)
============ ======= =======================================================================

Payloads (declared once below, in `STATE`, `COMMAND` and `STOP`; every index comes from them):

- **state** (80 bytes): ``t`` [s] sim time of the sample, ``x``, ``y`` [m], ``psi`` [rad] (inertial
  frame, z up, psi counter-clockwise from +x: docs/conventions.md), ``u``, ``v`` [m/s], ``r`` [rad/s] (body frame).
- **command** (108 bytes): ``thrust_port``, ``thrust_stbd`` [N]; telemetry ``s`` (virtual target arc
  length [m]), ``psi_d`` [rad], ``N`` [N m], ``sigma`` (sliding variable, NaN if none), ``saturated`` (1 if the
  allocation saturated, else 0); then the controller's receive counters as u32 (``rx_valid``,
  ``rx_lost``, ``rx_duplicated``, ``rx_reordered``, ``rx_corrupt``, ``rx_nonfinite``, ``rx_foreign``),
  so the plant's report holds both directions of the link.
- **stop** (24 bytes): no payload; the plant's end of the run.

A receiver checks, in this order, and rejects (never raises, never applies) a datagram whose

1. size is not the size of any message                    -> ``length`` (e.g. a truncated datagram)
2. CRC-32 does not match                                   -> ``crc`` (every 1-bit flip and every burst
                                                              of up to 32 flipped bits is detected)
3. magic, version or kind is not this protocol's, or the
   size does not match the kind                            -> ``header``
4. session id is not this run's                            -> ``foreign`` (ignored; counted apart, since
                                                              it is another run's traffic, not damage)
5. floating-point payload has a NaN or an infinity         -> ``nonfinite`` (``sigma`` alone may be NaN:
                                                              "not defined" for a law without one)

Sequence accounting (`SequenceTracker`), per direction, over the valid datagrams: a seq seen before
is a **duplicate**; a seq below the highest seen is **reordered** (it arrived after a newer one); a seq
above the highest seen is new, and a **forward jump** (seq > highest + 1) is accepted — the skipped
numbers count as **lost** until (unless) they arrive later. Neither duplicates nor reordered messages
are acted on (a newer one already was). The plant also rejects a command whose seq answers no state it
has sent (``unsolicited``), so a bogus seq can never make it discard valid commands, and it counts a
command as **late** when it arrives after the control period of the state it answers has ended.
"""

from __future__ import annotations

import math
import secrets
import struct
import zlib
from dataclasses import dataclass, field

__all__ = ["MAGIC", "VERSION", "HANDSHAKE", "HEADER", "Message", "STATE", "COMMAND", "STOP", "MESSAGES", "Packet",
           "Rejected", "REJECT_REASONS", "encode", "decode", "new_session", "parse_session",
           "SequenceTracker", "RX_COUNTERS"]

MAGIC = b"AUVH"
VERSION = 2
HANDSHAKE = 1  #: flags bit of the start-up state

#: The header, in order: (name, struct code).
HEADER = (("magic", "4s"), ("version", "B"), ("kind", "B"), ("flags", "H"), ("session", "Q"), ("seq", "I"))
_HEADER = struct.Struct("<" + "".join(code for _, code in HEADER))
_CRC = struct.Struct("<I")

#: Why a receiver rejected a datagram (checked in this order; see the module docstring).
REJECT_REASONS = ("length", "crc", "header", "foreign", "nonfinite")

#: The controller's receive counters carried in every command (names of `COMMAND` fields).
RX_COUNTERS = ("rx_valid", "rx_lost", "rx_duplicated", "rx_reordered", "rx_corrupt", "rx_nonfinite",
               "rx_foreign")


@dataclass(frozen=True)
class Message:
    """One message: its kind and its payload fields (name, struct code), declared once.

    Attributes
    ----------
    name : str
    kind : int
        The header's kind byte.
    fields : tuple of (str, str)
        Payload fields in wire order and their codes: ``"d"`` a float64 that must be finite, ``"n"`` a
        float64 that may be NaN (not defined, e.g. sigma of a law without a sliding variable) but not
        infinite, ``"I"`` a u32 counter.
    """

    name: str
    kind: int
    fields: tuple[tuple[str, str], ...]
    struct: struct.Struct = field(init=False, repr=False, compare=False)
    names: tuple[str, ...] = field(init=False, repr=False, compare=False)
    finite_idx: tuple[int, ...] = field(init=False, repr=False, compare=False)
    nullable_idx: tuple[int, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        codes = "".join("d" if code == "n" else code for _, code in self.fields)
        object.__setattr__(self, "struct", struct.Struct("<" + _HEADER.format[1:] + codes))
        object.__setattr__(self, "names", tuple(n for n, _ in self.fields))
        object.__setattr__(self, "finite_idx", tuple(i for i, (_, c) in enumerate(self.fields) if c == "d"))
        object.__setattr__(self, "nullable_idx", tuple(i for i, (_, c) in enumerate(self.fields) if c == "n"))

    @property
    def size(self) -> int:
        """Bytes on the wire, CRC included."""
        return self.struct.size + _CRC.size

    def index(self, name: str) -> int:
        """Position of payload field `name`."""
        return self.names.index(name)


STATE = Message("state", 1, (("t", "d"), ("x", "d"), ("y", "d"), ("psi", "d"), ("u", "d"), ("v", "d"),
                            ("r", "d")))
COMMAND = Message("command", 2, (("thrust_port", "d"), ("thrust_stbd", "d"), ("s", "d"), ("psi_d", "d"),
                                ("N", "d"), ("sigma", "n"), ("saturated", "d"),
                                *((name, "I") for name in RX_COUNTERS)))
STOP = Message("stop", 3, ())
MESSAGES = {lay.kind: lay for lay in (STATE, COMMAND, STOP)}
_SIZES = {lay.size for lay in MESSAGES.values()}


@dataclass(frozen=True)
class Packet:
    """A decoded, valid datagram."""

    layout: Message
    session: int
    seq: int
    values: tuple
    flags: int = 0

    def __getitem__(self, name: str):
        return self.values[self.layout.index(name)]


class Rejected(ValueError):
    """A datagram that fails a check; `reason` is one of `REJECT_REASONS`."""

    def __init__(self, reason: str, detail: str = ""):
        super().__init__(f"{reason}: {detail}" if detail else reason)
        self.reason = reason


def new_session() -> int:
    """A random 64-bit session id (never 0, which means "adopt the first one heard")."""
    while True:
        s = secrets.randbits(64)
        if s:
            return s


def parse_session(text: str) -> int:
    """A session id from its hexadecimal text (as printed and written in metrics.json)."""
    value = int(text, 16)
    if not 0 < value < 2**64:
        raise ValueError("a session id is 1 to 16 hexadecimal digits, not 0")
    return value


def encode(layout: Message, session: int, seq: int, values=(), flags: int = 0) -> bytes:
    """One datagram of `layout` (values in `layout.fields` order), CRC-32 appended."""
    body = layout.struct.pack(MAGIC, VERSION, layout.kind, flags, session, seq, *values)
    return body + _CRC.pack(zlib.crc32(body))


def decode(data: bytes, session: int | None = None) -> Packet:
    """Check and unpack one datagram; raises `Rejected` naming the first failed check.

    Parameters
    ----------
    data : bytes
    session : int or None
        This run's session id; None accepts any (a controller that has not adopted one yet).
    """
    if len(data) not in _SIZES:
        raise Rejected("length", f"{len(data)} bytes")
    body, (crc,) = data[:-_CRC.size], _CRC.unpack_from(data, len(data) - _CRC.size)
    if zlib.crc32(body) != crc:
        raise Rejected("crc")
    magic, version, kind, flags, sess, seq = _HEADER.unpack_from(body)
    layout = MESSAGES.get(kind)
    if magic != MAGIC or version != VERSION or layout is None or layout.size != len(data):
        raise Rejected("header", f"magic {magic!r}, version {version}, kind {kind}")
    if session is not None and sess != session:
        raise Rejected("foreign", f"session {sess:016x}")
    values = layout.struct.unpack(body)[len(HEADER):]
    if not (all(math.isfinite(values[i]) for i in layout.finite_idx)
            and not any(math.isinf(values[i]) for i in layout.nullable_idx)):
        raise Rejected("nonfinite")
    return Packet(layout, sess, seq, values, flags)


class SequenceTracker:
    """Counts of one direction's valid messages by sequence number (see the module docstring).

    `observe` classifies each seq as ``"new"`` (act on it), ``"duplicate"`` or ``"reordered"``
    (do not). `lost` is the number of seqs in [first, expected) never received.
    """

    def __init__(self):
        self.highest = -1
        self.lowest = None
        self.seen: set[int] = set()
        self.duplicated = 0
        self.reordered = 0
        self.forward_jumps = 0

    def observe(self, seq: int) -> str:
        if seq in self.seen:
            self.duplicated += 1
            return "duplicate"
        self.seen.add(seq)
        self.lowest = seq if self.lowest is None else min(self.lowest, seq)
        if seq > self.highest:
            if self.highest >= 0 and seq > self.highest + 1:
                self.forward_jumps += 1
            self.highest = seq
            return "new"
        self.reordered += 1
        return "reordered"

    @property
    def valid(self) -> int:
        """Distinct seqs received."""
        return len(self.seen)

    def lost(self, expected: int | None = None, first: int = 0) -> int:
        """Seqs never received: in [first, expected) if `expected` is given, else between the lowest and
        the highest seq received (a receiver that joined late does not count what it never could see)."""
        if expected is not None:
            return max(0, expected - first - len(self.seen))
        if self.lowest is None:
            return 0
        return self.highest - self.lowest + 1 - len(self.seen)
