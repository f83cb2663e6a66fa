"""A fault-injecting UDP proxy between the HIL plant and controller (a test harness, loopback only).

The plant sends its states to `UDPProxy.controller_port`; the proxy forwards them from its second
socket to the controller, which answers that socket (a controller with ``plant_port = 0`` answers the
sender); the proxy forwards the commands back to the plant. Each direction has a `Fault`: which
sequence numbers to drop, duplicate, swap with the next packet, delay, corrupt (bit flip, truncation,
NaN/inf with a valid CRC), rewrite, or follow with another session's packet or with garbage. Faults
are chosen by sequence number, so what is injected does not depend on scheduling, and the proxy
records exactly what it did (`UDPProxy.injected`), including the reorderings a receiver will see.
"""

from __future__ import annotations

import heapq
import math
import random
import select
import socket
import threading
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field

from auv_mj.experiments import hil_protocol as proto

LOOPBACK = "127.0.0.1"


@dataclass
class Fault:
    """What to do to the packets of one direction, by sequence number (first copy of each seq only;
    start-up handshake and stop packets always pass)."""

    drop: set = field(default_factory=set)
    duplicate: set = field(default_factory=set)
    swap: set = field(default_factory=set)          # held back until the next packet has passed
    flip: set = field(default_factory=set)          # one bit flipped anywhere (header, payload or CRC)
    truncate: set = field(default_factory=set)      # 1 to 8 trailing bytes cut
    nan: set = field(default_factory=set)           # a must-be-finite float set to NaN/inf, CRC made valid
    rewrite_seq: dict = field(default_factory=dict)  # seq -> new seq, CRC made valid
    foreign: set = field(default_factory=set)       # followed by a valid packet of another session
    garbage: set = field(default_factory=set)       # followed by random bytes
    delay: Callable[[int], float] | None = None     # seq -> wall seconds to hold the packet


class UDPProxy:
    """Forward between a plant (sending to `controller_port`) and a controller at `controller_addr`.

    Parameters
    ----------
    controller_addr : (str, int)
        Where the controller listens (may be changed while running, e.g. after a restart).
    to_controller, to_plant : Fault
        The faults of the state and of the command direction.
    seed : int
        For the bit positions, truncation lengths, garbage bytes and NaN fields.
    deadline : float
        Wall seconds after which the thread ends on its own (a test can never hang on it).
    """

    def __init__(self, controller_addr, to_controller: Fault | None = None, to_plant: Fault | None = None,
                 seed: int = 0, deadline: float = 60.0):
        self.controller_addr = controller_addr
        self.faults = {"state": to_controller or Fault(), "command": to_plant or Fault()}
        self.rng = random.Random(seed)
        self.deadline = deadline
        self.plant_side = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.plant_side.bind((LOOPBACK, 0))
        self.ctrl_side = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.ctrl_side.bind((LOOPBACK, 0))
        self.controller_port = self.plant_side.getsockname()[1]
        self.plant_addr = None
        self.injected = {"state": Counter(), "command": Counter()}
        self.forwarded = Counter()
        self._released = {"state": (set(), [-1]), "command": (set(), [-1])}
        self._queue: list = []
        self._n = 0
        self._done = set()
        self._held = {"state": None, "command": None}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join(timeout=5)
        self.plant_side.close()
        self.ctrl_side.close()

    # --- forwarding -------------------------------------------------------------------------------
    def _run(self):
        end = time.monotonic() + self.deadline
        socks = [self.plant_side, self.ctrl_side]
        while not self._stop.is_set() and time.monotonic() < end:
            wait = 0.02
            if self._queue:
                wait = max(0.0, min(wait, self._queue[0][0] - time.monotonic()))
            ready, _, _ = select.select(socks, [], [], wait)
            for s in ready:
                try:
                    data, src = s.recvfrom(2048)
                except OSError:
                    continue
                if s is self.plant_side:
                    self.plant_addr = src
                    self._handle("state", data)
                else:
                    self._handle("command", data)
            now = time.monotonic()
            while self._queue and self._queue[0][0] <= now:
                _, _, direction, data = heapq.heappop(self._queue)
                self._send(direction, data)

    def _dest(self, direction):
        if direction == "state":
            return self.ctrl_side, self.controller_addr
        return self.plant_side, self.plant_addr

    def _send(self, direction, data, count=True, sequenced=True):
        sock, addr = self._dest(direction)
        if addr is None:
            return
        if count:
            if sequenced:
                self._note_release(direction, data)
            self.forwarded[direction] += 1
        try:
            sock.sendto(data, addr)
        except OSError:
            pass

    def _note_release(self, direction, data):
        """Count what the receiver's sequence accounting will see as reordered."""
        try:
            pkt = proto.decode(data)
        except proto.Rejected:
            return
        if pkt.layout is proto.STOP or pkt.flags & proto.HANDSHAKE:
            return
        seen, highest = self._released[direction]
        if pkt.seq not in seen and pkt.seq < highest[0]:
            self.injected[direction]["receiver_sees_reordered"] += 1
        seen.add(pkt.seq)
        highest[0] = max(highest[0], pkt.seq)

    def _later(self, direction, data, delay):
        self._n += 1
        heapq.heappush(self._queue, (time.monotonic() + delay, self._n, direction, data))

    def _handle(self, direction, data):
        f = self.faults[direction]
        try:
            pkt = proto.decode(data)
        except proto.Rejected:
            self._send(direction, data)
            return
        first = (direction, pkt.seq) not in self._done
        if pkt.layout is proto.STOP or pkt.flags & proto.HANDSHAKE or not first:
            self._send(direction, data)
            return
        self._done.add((direction, pkt.seq))
        rec, seq = self.injected[direction], pkt.seq
        out = data
        if seq in f.drop:
            rec["dropped"] += 1
            return
        if seq in f.rewrite_seq:     # (left out of the reorder accounting: the receiver may reject it)
            out = proto.encode(pkt.layout, pkt.session, f.rewrite_seq[seq], pkt.values, pkt.flags)
            rec["rewritten"] += 1
            self._send(direction, out, sequenced=False)
            return
        if seq in f.nan:
            values = list(pkt.values)
            i = self.rng.choice(pkt.layout.finite_idx)
            values[i] = self.rng.choice([math.nan, math.inf, -math.inf])
            out = proto.encode(pkt.layout, pkt.session, seq, values, pkt.flags)
            rec["nonfinite"] += 1
        if seq in f.flip:
            b = bytearray(out)
            bit = self.rng.randrange(8 * len(b))
            b[bit // 8] ^= 1 << (bit % 8)
            out = bytes(b)
            rec["flipped"] += 1
        if seq in f.truncate:
            out = out[:-self.rng.randint(1, 8)]
            rec["truncated"] += 1
        if seq in f.swap:
            self._held[direction] = out
            rec["swapped"] += 1
            return
        self._emit(direction, out, f.delay(seq) if f.delay else 0.0)
        if seq in f.duplicate:
            self._emit(direction, out, f.delay(seq) if f.delay else 0.0)
            rec["duplicated"] += 1
        if seq in f.foreign:
            other = (pkt.session + 1) % 2**64 or 1
            self._send(direction, proto.encode(pkt.layout, other, seq, pkt.values), count=False)
            rec["foreign"] += 1
        if seq in f.garbage:
            self._send(direction, self.rng.randbytes(self.rng.choice([0, 1, 7, 24, 80, 108, 300])), count=False)
            rec["garbage"] += 1
        held, self._held[direction] = self._held[direction], None
        if held is not None:
            self._emit(direction, held, 0.0)

    def _emit(self, direction, data, delay):
        if delay > 0:
            self.injected[direction]["delayed"] += 1
            self._later(direction, data, delay)
        else:
            self._send(direction, data)
