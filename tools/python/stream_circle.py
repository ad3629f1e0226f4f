#!/usr/bin/env python3
"""Streams a circle of the tool point to the dq-admittance streamed reference (UDP).

    python3 tools/python/stream_circle.py --port PORT --center X,Y,Z [--rotation W,X,Y,Z]

The first sample is exactly at --center (the circle's centre is --radius away along the
plane's first axis, in the negative direction), and the angular speed ramps up smoothly
(smoothstep) over the first quarter period, so the stream starts at rest where the desired
pose already is: give the current desired position as --center and the current desired
rotation as --rotation (the default, identity, is rarely it). The rotation stays constant.
Each sample carries the analytic twist unless --no-twist. The stream ends after --duration
(default one period) while still moving; the daemon brings the pose to rest.

Exit codes: 0 sent, 1 socket error, 2 bad arguments, 130 interrupted.
"""

import argparse
import math
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from dq_reference_stream import ReferenceStream, rotation_norm_error  # noqa: E402

PLANES = {"xy": (0, 1), "yz": (1, 2), "xz": (0, 2)}
# A typed rotation is normalised if it is this close to unit; anything else is a mistake.
TYPED_NORM_TOLERANCE = 1e-3


def phase(t, period):
    """Angle on the circle, rad: the speed 2 pi / period ramps in by smoothstep over
    period / 4, so the phase and its first two derivatives start at 0."""
    omega = 2.0 * math.pi / period
    ramp = period / 4.0
    if t <= 0.0:
        return 0.0, 0.0
    if t < ramp:
        x = t / ramp
        return omega * ramp * (x**3 - 0.5 * x**4), omega * (3 * x * x - 2 * x**3)
    return omega * (t - 0.5 * ramp), omega


def circle_pose(t, center, radius, period, plane="xy"):
    """(translation m, linear velocity m/s) at t s after the start."""
    u, v = PLANES[plane]
    theta, rate = phase(t, period)
    position = list(center)
    velocity = [0.0, 0.0, 0.0]
    position[u] += radius * (math.cos(theta) - 1.0)
    position[v] += radius * math.sin(theta)
    velocity[u] = -radius * rate * math.sin(theta)
    velocity[v] = radius * rate * math.cos(theta)
    return tuple(position), tuple(velocity)


def _numbers(n, names):
    def parse(text):
        try:
            values = tuple(float(s) for s in text.split(","))
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {n} numbers {names}") from None
        if len(values) != n or not all(math.isfinite(x) for x in values):
            raise argparse.ArgumentTypeError(f"{text!r} is not {n} finite numbers {names}")
        return values

    return parse


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--port", type=int, required=True, help="the daemon's reference port")
    p.add_argument("--host", default="127.0.0.1", help="default 127.0.0.1")
    p.add_argument("--center", type=_numbers(3, "X,Y,Z"), required=True,
                   help="X,Y,Z m, base frame: the first sample (the current desired position); "
                   "write --center=-0.5,0,0.4 when the first value is negative")
    p.add_argument("--rotation", type=_numbers(4, "W,X,Y,Z"), default=(1.0, 0.0, 0.0, 0.0),
                   help="W,X,Y,Z unit quaternion, base frame: should be the current desired "
                   "rotation (default 1,0,0,0)")
    p.add_argument("--radius", type=float, default=0.02, help="m, default 0.02")
    p.add_argument("--period", type=float, default=8.0, help="s per turn, default 8")
    p.add_argument("--rate", type=float, default=30.0, help="samples per s, default 30")
    p.add_argument("--duration", type=float, default=None, help="s, default one period")
    p.add_argument("--plane", choices=sorted(PLANES), default="xy", help="default xy")
    p.add_argument("--no-twist", action="store_true", help="send the pose only")
    args = p.parse_args(argv)
    if args.duration is None:
        args.duration = args.period
    for name, lo in (("radius", 0.0), ("period", 1e-3), ("rate", 1e-3), ("duration", 0.0)):
        value = getattr(args, name)
        if not (math.isfinite(value) and value >= lo):
            p.error(f"--{name} {value} must be finite and at least {lo}")
    if args.rate > 1000.0:
        p.error(f"--rate {args.rate} exceeds 1000 Hz")
    error = rotation_norm_error(args.rotation)
    if error > TYPED_NORM_TOLERANCE:
        p.error(f"--rotation has norm error {error:.3g}: not a unit quaternion")
    norm = math.sqrt(sum(c * c for c in args.rotation))
    args.rotation = tuple(c / norm for c in args.rotation)
    if not 0 < args.port < 65536:
        p.error(f"--port {args.port} is not a UDP port")
    return args


def main(argv=None, clock=time.monotonic, sleep=time.sleep):
    args = parse_args(argv)
    count = int(math.floor(args.duration * args.rate + 1e-9)) + 1
    try:
        stream = ReferenceStream(args.host, args.port, clock=clock)
    except OSError as e:
        print(f"stream_circle: {args.host}:{args.port}: {e}", file=sys.stderr)
        return 2
    code = 0
    with stream:
        start = clock()
        try:
            for k in range(count):
                delay = start + k / args.rate - clock()
                if delay > 0:
                    sleep(delay)
                now = clock()
                position, velocity = circle_pose(
                    now - start, args.center, args.radius, args.period, args.plane
                )
                twist = None if args.no_twist else ((0.0, 0.0, 0.0), velocity)
                stream.send(position, args.rotation, twist, time_s=now)
        except OSError as e:
            print(f"stream_circle: send to {args.host}:{args.port}: {e}", file=sys.stderr)
            code = 1
        except KeyboardInterrupt:
            code = 130
        print(f"stream_circle: sent {stream.sent} samples in {clock() - start:.2f} s "
              f"to {args.host}:{args.port}")
    return code


if __name__ == "__main__":
    sys.exit(main())
