"""The recogniser's UDP datagram (``humar-actions`` version 1), its sender and its receiver.

The live loop sends one datagram per processed frame; the robot process (or any user's program)
receives them. UDP loses, duplicates and reorders datagrams and anyone on the network can send
garbage, so the format is self-checking and the receiver drops and counts what it cannot trust;
it never raises on a datagram.

Layout (little-endian, no padding; :func:`encode` / :func:`decode`)::

    offset size  field
    0      4     magic            b"HUMA"
    4      1     version          1
    5      1     num_groups       G (1..8)
    6      2     flags            uint16, quality flags of the frame (FLAGS below)
    8      4     session          uint32, random per sender (a restarted sender is a new session)
    12     8     sequence         uint64, +1 per datagram of a session
    20     8     capture_time_ns  int64, the frame's capture time (sender's clock, ns)
    28     8     send_time_ns     int64, when it was sent (sender's clock, ns)
    36     ...   G groups, each:
                   1  name length L (1..32), then L bytes of ASCII name (e.g. "action", "upper")
                   2  label          int16, the confirmed (voted) class, -1 none
                   2  frame_label    int16, this frame's arg-max class, -1 none
                   1  num_classes C (1..64), then C float32 class probabilities
    end-4  4     crc32            zlib.crc32 of every byte before it

At most :data:`MAX_BYTES` (1200, below any Ethernet / VPN MTU, so a datagram is never fragmented).
A receiver drops a datagram that is oversized, truncated, has another magic, version or checksum, is
malformed (a count out of range, a probability outside [0, 1] or NaN, a length that does not add
up) or replays one already accepted (sequence <= the last accepted of its session).
"""

from __future__ import annotations

import dataclasses
import os
import socket
import struct
import time
import zlib
from typing import Mapping, Sequence

import numpy as np

from humar_jax.errors import ConfigError

MAGIC = b"HUMA"
VERSION = 1
MAX_BYTES = 1200
MAX_GROUPS, MAX_NAME, MAX_CLASSES = 8, 32, 64
#: Sessions a receiver remembers (the least recently heard forgotten first).
MAX_SESSIONS = 64
_HEADER = struct.Struct("<4sBBHIQqq")
_CRC = struct.Struct("<I")
#: Quality flags (bit -> meaning), set by the pipeline per frame.
FLAGS = {
    1 << 0: "input_invalid",  # a view's keypoints missing or NaN
    1 << 1: "view_missing",  # a camera gave no frame in time
    1 << 2: "triangulation_failed",  # too few views agreed for some keypoints
    1 << 3: "ik_not_converged",  # the IK residual above its bound
    1 << 4: "calibrating",  # the subject calibration is still being collected
    1 << 5: "frame_dropped",  # the consumer skipped frames to keep up
    1 << 6: "person_lost",  # no person detected
    1 << 7: "recognizer_warming",  # the recogniser's window is not yet filled with real frames
}
#: Why a datagram was dropped (the receiver's counters).
DROP_REASONS = ("oversized", "truncated", "bad_magic", "bad_version", "bad_checksum", "malformed", "replayed")


class DatagramError(ValueError):
    """A datagram that cannot be trusted; ``reason`` is one of :data:`DROP_REASONS`."""

    def __init__(self, reason: str, detail: str):
        super().__init__(f"{reason}: {detail}")
        self.reason = reason


@dataclasses.dataclass(frozen=True)
class GroupResult:
    """One label group's output for a frame."""

    name: str
    label: int
    frame_label: int
    probs: np.ndarray  # (C,) float32


@dataclasses.dataclass(frozen=True)
class ActionMessage:
    """One frame's recognition result (the datagram's content)."""

    sequence: int
    capture_time_ns: int
    groups: tuple[GroupResult, ...]
    flags: int = 0
    session: int = 0
    send_time_ns: int = 0

    def flag_names(self) -> list[str]:
        return [n for bit, n in FLAGS.items() if self.flags & bit]

    def group(self, name: str) -> GroupResult:
        for g in self.groups:
            if g.name == name:
                return g
        raise KeyError(f"no group {name!r} in the message; it has {', '.join(g.name for g in self.groups)}")


def _check_group(g: GroupResult) -> bytes:
    name = g.name.encode("ascii", "strict") if g.name.isascii() else b""
    probs = np.asarray(g.probs, np.float32)
    C = probs.size
    if not (1 <= len(name) <= MAX_NAME) or not (1 <= C <= MAX_CLASSES) or probs.ndim != 1:
        raise ConfigError(f"a group needs an ASCII name of 1-{MAX_NAME} characters and 1-{MAX_CLASSES} "
                          f"probabilities, got {g.name!r} with shape {probs.shape}")
    if not (np.isfinite(probs).all() and (probs >= 0).all() and (probs <= 1).all()):
        raise ConfigError(f"group {g.name}: probabilities must be finite and in [0, 1]")
    for v in (g.label, g.frame_label):
        if not (-1 <= int(v) < C):
            raise ConfigError(f"group {g.name}: label {v} is not -1 or a class index below {C}")
    return (bytes([len(name)]) + name + struct.pack("<hhB", int(g.label), int(g.frame_label), C)
            + probs.astype("<f4").tobytes())


def encode(msg: ActionMessage) -> bytes:
    """The datagram of ``msg`` (checked: :class:`ConfigError` for what no receiver would accept)."""
    if not 1 <= len(msg.groups) <= MAX_GROUPS:
        raise ConfigError(f"a message holds 1-{MAX_GROUPS} groups, got {len(msg.groups)}")
    if not (0 <= msg.flags < 1 << 16 and 0 <= msg.session < 1 << 32 and 0 <= msg.sequence < 1 << 64):
        raise ConfigError("flags, session or sequence out of range")
    body = _HEADER.pack(MAGIC, VERSION, len(msg.groups), msg.flags, msg.session, msg.sequence,
                        int(msg.capture_time_ns), int(msg.send_time_ns))
    body += b"".join(_check_group(g) for g in msg.groups)
    out = body + _CRC.pack(zlib.crc32(body))
    if len(out) > MAX_BYTES:
        raise ConfigError(f"the message takes {len(out)} bytes, more than {MAX_BYTES}: fewer groups or classes")
    return out


def decode(data: bytes) -> ActionMessage:
    """The message in ``data``, or :class:`DatagramError` (never another exception)."""
    n = len(data)
    if n > MAX_BYTES:
        raise DatagramError("oversized", f"{n} bytes > {MAX_BYTES}")
    if n < _HEADER.size + _CRC.size:
        raise DatagramError("truncated", f"{n} bytes, shorter than a header")
    if data[:4] != MAGIC:
        raise DatagramError("bad_magic", f"starts with {bytes(data[:4])!r}")
    if data[4] != VERSION:
        raise DatagramError("bad_version", f"version {data[4]}, this receiver reads {VERSION}")
    if _CRC.unpack_from(data, n - 4)[0] != zlib.crc32(data[:n - 4]):
        raise DatagramError("bad_checksum", "the CRC32 does not match (truncated or corrupted)")
    _, _, G, flags, session, seq, t_cap, t_send = _HEADER.unpack_from(data, 0)
    if not 1 <= G <= MAX_GROUPS:
        raise DatagramError("malformed", f"{G} groups")
    off, end, groups = _HEADER.size, n - 4, []
    try:
        for _ in range(G):
            L = data[off]
            name = bytes(data[off + 1:off + 1 + L])
            off += 1 + L
            label, frame_label, C = struct.unpack_from("<hhB", data, off)
            off += 5
            if not (1 <= L <= MAX_NAME and name.isascii() and 1 <= C <= MAX_CLASSES and off + 4 * C <= end):
                raise DatagramError("malformed", "a group's name or class count is out of range")
            probs = np.frombuffer(data, "<f4", C, off).astype(np.float32)
            off += 4 * C
            if not (np.isfinite(probs).all() and (probs >= 0).all() and (probs <= 1).all()
                    and -1 <= label < C and -1 <= frame_label < C):
                raise DatagramError("malformed", "a probability or label out of range")
            groups.append(GroupResult(name.decode("ascii"), label, frame_label, probs))
    except (IndexError, struct.error) as exc:
        raise DatagramError("malformed", f"the groups run past the end ({exc})") from None
    if off != end:
        raise DatagramError("malformed", f"{end - off} bytes left after the groups")
    return ActionMessage(seq, t_cap, tuple(groups), flags, session, t_send)


def parse_address(text: str, default_host: str = "127.0.0.1") -> tuple[str, int]:
    """``HOST:PORT`` or ``PORT`` -> ``(host, port)``; :class:`ConfigError` when malformed."""
    host, _, port = text.rpartition(":")
    try:
        p = int(port)
    except ValueError:
        p = -1
    if not 0 < p < 65536:
        raise ConfigError(f"{text!r} is not HOST:PORT (a port 1-65535)")
    return (host or default_host).strip("[]"), p


class _Socket:
    """A UDP socket owner: ``close()`` and a context manager."""

    _sock: socket.socket

    def close(self) -> None:
        self._sock.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class ActionSender(_Socket):
    """Sends :class:`ActionMessage` datagrams to ``(host, port)``: a random session id per sender,
    the sequence numbered here. A send that the OS refuses (no route, buffer full) is counted in
    ``failed``, not raised: the live loop goes on."""

    def __init__(self, host: str, port: int, session: int | None = None):
        self.address = (host, int(port))
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        self._sock = socket.socket(family, socket.SOCK_DGRAM)
        self.session = int.from_bytes(os.urandom(4), "little") if session is None else int(session)
        self.sequence = 0
        self.sent = self.failed = 0

    def send(self, groups: Sequence[GroupResult], capture_time_ns: int, flags: int = 0) -> int:
        """Send one frame's result; returns its sequence number."""
        self.sequence += 1
        data = encode(ActionMessage(self.sequence, int(capture_time_ns), tuple(groups), flags, self.session,
                                    time.time_ns()))
        try:
            self._sock.sendto(data, self.address)
            self.sent += 1
        except OSError:
            self.failed += 1
        return self.sequence


class ActionReceiver(_Socket):
    """Receives datagrams on ``(host, port)`` (port 0: any free one, see ``address``); every
    datagram is accepted or dropped and counted (``counts``: ``received``, ``accepted``, one entry
    per :data:`DROP_REASONS`, ``sessions``), never raised on. ``last`` is the latest accepted message."""

    def __init__(self, host: str = "127.0.0.1", port: int = 0):
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        self._sock = socket.socket(family, socket.SOCK_DGRAM)
        self._sock.bind((host, int(port)))
        self.address = self._sock.getsockname()[:2]
        self.counts: dict[str, int] = dict(received=0, accepted=0, sessions=0, **{r: 0 for r in DROP_REASONS})
        self._seen: dict[int, int] = {}  # session -> last accepted sequence
        self.last: ActionMessage | None = None

    def accept(self, data: bytes) -> ActionMessage | None:
        """Check one datagram (as :meth:`receive` does); the message, or ``None`` if dropped."""
        self.counts["received"] += 1
        try:
            msg = decode(data)
        except DatagramError as exc:
            self.counts[exc.reason] += 1
            return None
        last = self._seen.get(msg.session)
        if last is None:
            self.counts["sessions"] += 1
        elif msg.sequence <= last:
            self.counts["replayed"] += 1
            return None
        self._seen.pop(msg.session, None)
        self._seen[msg.session] = msg.sequence  # most recent last
        if len(self._seen) > MAX_SESSIONS:  # a flood of made-up sessions cannot grow this without bound
            self._seen.pop(next(iter(self._seen)))
        self.counts["accepted"] += 1
        self.last = msg
        return msg

    def receive(self, timeout_s: float | None = None) -> ActionMessage | None:
        """The next accepted message, waiting at most ``timeout_s`` (``None``: block); ``None`` when
        the time ran out. Dropped datagrams are counted and skipped."""
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        while True:
            wait = None if deadline is None else max(0.0, deadline - time.monotonic())
            self._sock.settimeout(wait)
            try:
                data = self._sock.recv(65536)
            except (socket.timeout, BlockingIOError):
                return None
            msg = self.accept(data)
            if msg is not None:
                return msg
            if deadline is not None and time.monotonic() >= deadline:
                return None



def results_from_probs(names: Sequence[str], probs: Mapping[str, np.ndarray],
                       labels: Mapping[str, int] | None = None) -> tuple[GroupResult, ...]:
    """Groups for :meth:`ActionSender.send` from per-group probabilities (arg-max as the frame label;
    ``labels`` the confirmed ones, -1 where absent)."""
    out = []
    for n in names:
        p = np.asarray(probs[n], np.float32)
        out.append(GroupResult(n, int((labels or {}).get(n, -1)), int(np.argmax(p)), p))
    return tuple(out)
