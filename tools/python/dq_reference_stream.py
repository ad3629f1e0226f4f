"""Client of the dq-admittance streamed reference: desired poses over UDP (standard library only).

One sample per datagram, 128 bytes, little-endian, version 1 (docs/protocols.md, part 3):

    offset size  field
    0      4     magic b"DQRS"
    4      2     version u16 = 1
    6      2     flags u16: bit 0 = twist present, every other bit 0
    8      4     sequence u32 (wrapping, +1 per sample)
    12     4     reserved u32 = 0
    16     8     time f64, s, the sender's monotonic clock (any epoch, finite)
    24     24    translation x, y, z f64, m, tool point in the robot base frame
    48     32    rotation w, x, y, z f64, unit quaternion, base frame (either sign)
    80     24    angular velocity x, y, z f64, rad/s, base frame (zero without twist)
    104    24    linear velocity x, y, z f64, m/s, base frame, of the tool point

`encode` and `decode` are the same format as the Rust crate `reference-stream` (a Rust test
runs this module and parses its bytes). `ReferenceStream` sends samples:

    with ReferenceStream(port=PORT) as stream:
        stream.send((0.5, 0.0, 0.4), (1.0, 0.0, 0.0, 0.0))

A twist is a pair `(angular_rad_s, linear_m_s)` of three numbers each.
"""

import math
import socket
import struct
import time

MAGIC = b"DQRS"
VERSION = 1
SAMPLE_LEN = 128
FLAG_TWIST = 0x0001
# Receivers refuse a rotation with | |q| - 1 | above this; they never normalise.
MAX_ROTATION_NORM_ERROR = 1e-6

_SAMPLE = struct.Struct("<4sHHII14d")
assert _SAMPLE.size == SAMPLE_LEN
_TWIST_OFFSET = 80


def _floats(name, values, n):
    values = tuple(float(v) for v in values)
    if len(values) != n:
        raise ValueError(f"{name}: {len(values)} values, {n} expected")
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"{name} is not finite")
    return values


def rotation_norm_error(rotation):
    """| sqrt(w^2 + x^2 + y^2 + z^2) - 1 |: 0 for a unit quaternion."""
    return abs(math.sqrt(sum(float(c) * float(c) for c in rotation)) - 1.0)


def encode(sequence, time_s, translation, rotation, twist=None):
    """One sample as its 128 bytes.

    sequence: int in [0, 2**32); time_s: s on the sender's monotonic clock; translation: m,
    x, y, z; rotation: w, x, y, z (not normalised here); twist: None or
    (angular_rad_s, linear_m_s). Raises ValueError naming the field that is wrong.
    """
    if not isinstance(sequence, int) or not 0 <= sequence <= 0xFFFFFFFF:
        raise ValueError(f"sequence {sequence!r} is not a u32")
    (time_s,) = _floats("time", (time_s,), 1)
    translation = _floats("translation", translation, 3)
    rotation = _floats("rotation", rotation, 4)
    if twist is None:
        flags, velocities = 0, (0.0,) * 6
    else:
        angular, linear = twist
        flags = FLAG_TWIST
        velocities = _floats("angular velocity", angular, 3) + _floats(
            "linear velocity", linear, 3
        )
    return _SAMPLE.pack(
        MAGIC, VERSION, flags, sequence, 0, time_s, *translation, *rotation, *velocities
    )


def decode(data):
    """The fields of one sample, checked as the daemon checks them (not the unit rotation).

    Returns a dict with the keys of `encode`'s arguments: sequence, time_s, translation,
    rotation, twist (None or (angular, linear)). Raises ValueError naming what is wrong.
    """
    data = bytes(data)
    if len(data) != SAMPLE_LEN:
        raise ValueError(f"reference sample: {len(data)} bytes, exactly {SAMPLE_LEN} expected")
    magic, version, flags, sequence, reserved, *v = _SAMPLE.unpack(data)
    if magic != MAGIC:
        raise ValueError(f"reference sample: magic is {magic!r}, expected b'DQRS'")
    if version != VERSION:
        raise ValueError(f"reference sample: version {version}, only version 1 is understood")
    if flags & ~FLAG_TWIST:
        raise ValueError(f"reference sample: flags {flags:#06x} have unknown bits set")
    if reserved != 0:
        raise ValueError(f"reference sample: reserved word is {reserved:#010x}, must be 0")
    fields = [("time", v[0:1]), ("translation", v[1:4]), ("rotation", v[4:8])]
    if flags & FLAG_TWIST:
        fields += [("angular velocity", v[8:11]), ("linear velocity", v[11:14])]
    elif any(data[_TWIST_OFFSET:]):
        raise ValueError("reference sample: twist bytes 80..128 are not zero but the flag is clear")
    for name, values in fields:
        if not all(math.isfinite(x) for x in values):
            raise ValueError(f"reference sample: {name} is not finite")
    return {
        "sequence": sequence,
        "time_s": v[0],
        "translation": tuple(v[1:4]),
        "rotation": tuple(v[4:8]),
        "twist": (tuple(v[8:11]), tuple(v[11:14])) if flags & FLAG_TWIST else None,
    }


class ReferenceStream:
    """A UDP sender of samples to one address, numbering them and stamping their time.

    port is required; clock is the sender's monotonic clock in s (any epoch). The first
    sample carries first_sequence; each send adds 1 (wrapping at 2**32).
    """

    def __init__(self, host="127.0.0.1", port=None, clock=time.monotonic, first_sequence=0):
        if port is None:
            raise TypeError("ReferenceStream: port is required")
        family, kind, proto, _, address = socket.getaddrinfo(
            host, int(port), type=socket.SOCK_DGRAM
        )[0]
        self.address = address
        self.sequence = first_sequence & 0xFFFFFFFF  # the next sample's
        self.sent = 0
        self._clock = clock
        self._socket = socket.socket(family, kind, proto)

    def send(self, translation, rotation, twist=None, time_s=None):
        """Sends one sample stamped time_s (default: clock() now); returns its sequence."""
        stamp = self._clock() if time_s is None else time_s
        data = encode(self.sequence, stamp, translation, rotation, twist)
        self._socket.sendto(data, self.address)
        sent = self.sequence
        self.sequence = (sent + 1) & 0xFFFFFFFF
        self.sent += 1
        return sent

    def close(self):
        self._socket.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False
