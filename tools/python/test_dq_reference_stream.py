"""Tests of the streamed-reference client: the byte format (the same golden sample as the
Rust crate `reference-stream`, crates/reference-stream/tests/common/mod.rs), the UDP sender
and the circle of stream_circle.py.

    python3 -m unittest tools/python/test_dq_reference_stream.py
"""

import contextlib
import io
import math
import os
import socket
import struct
import sys
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import dq_reference_stream as rs  # noqa: E402
import stream_circle  # noqa: E402

# The golden sample, byte for byte as in the Rust tests.
GOLDEN_HEX = (
    "4451525301000100" "feffffff00000000" "adfa5c6d454a9340" "9a9999999999d93f"
    "9a9999999999b9bf" "cdcccccccccce43f" "000000000000e03f" "000000000000e03f"
    "000000000000e0bf" "000000000000e03f" "000000000000c03f" "000000000000b0bf"
    "000000000000d03f" "b81e85eb51b88e3f" "000000000000a0bf" "000000000000803f"
)
GOLDEN = {
    "sequence": 0xFFFFFFFE,
    "time_s": 1234.5678,
    "translation": (0.4, -0.1, 0.65),
    "rotation": (0.5, 0.5, -0.5, 0.5),
    "twist": ((0.125, -0.0625, 0.25), (0.015, -0.03125, 0.0078125)),
}


def golden_bytes():
    return bytearray.fromhex(GOLDEN_HEX)


def bits(x):
    return struct.pack("<d", x)


class Wire(unittest.TestCase):
    def test_golden_bytes(self):
        self.assertEqual(rs.encode(**GOLDEN), bytes(golden_bytes()))
        self.assertEqual(rs.decode(golden_bytes()), GOLDEN)

    def test_length_is_fixed(self):
        self.assertEqual(len(rs.encode(**GOLDEN)), rs.SAMPLE_LEN)
        plain = dict(GOLDEN, twist=None)
        data = rs.encode(**plain)
        self.assertEqual(len(data), 128)
        self.assertEqual(data[6:8], b"\x00\x00")
        self.assertEqual(data[80:], bytes(48))
        self.assertEqual(rs.decode(data), plain)

    def test_round_trip_is_bit_exact(self):
        specials = [0.0, -0.0, 5e-324, -1.7976931348623157e308, 1e-300, math.pi, -2.5]
        for i, seq in enumerate([0, 1, 0x7FFFFFFF, 0x80000000, 0xFFFFFFFF]):
            for j, x in enumerate(specials):
                y = specials[(i + j) % len(specials)]
                sample = {
                    "sequence": seq,
                    "time_s": x,
                    "translation": (y, x, -y),
                    "rotation": (x, y, x, -x),
                    "twist": None if (i + j) % 3 == 0 else ((y, y, x), (x, -x, y)),
                }
                data = rs.encode(**sample)
                back = rs.decode(data)
                self.assertEqual(back, sample)
                self.assertEqual(bits(back["time_s"]), bits(x))
                self.assertEqual(rs.encode(**back), data)

    def test_every_decode_error(self):
        def broken(offset, raw):
            b = golden_bytes()
            b[offset:offset + len(raw)] = raw
            return b

        cases = [
            (golden_bytes()[:127], "127 bytes"),
            (golden_bytes() + b"\x00", "129 bytes"),
            (broken(0, b"DQRX"), "magic"),
            (broken(4, struct.pack("<H", 2)), "version 2"),
            (broken(6, struct.pack("<H", 0x0003)), "flags 0x0003"),
            (broken(12, struct.pack("<I", 1)), "reserved"),
            (broken(16, bits(math.nan)), "time is not finite"),
            (broken(40, bits(math.inf)), "translation is not finite"),
            (broken(72, bits(-math.inf)), "rotation is not finite"),
            (broken(80, bits(math.nan)), "angular velocity is not finite"),
            (broken(120, bits(math.nan)), "linear velocity is not finite"),
            (broken(6, b"\x00\x00"), "twist bytes"),
        ]
        for data, message in cases:
            with self.subTest(message=message):
                with self.assertRaisesRegex(ValueError, message):
                    rs.decode(data)
        no_twist = broken(6, b"\x00\x00")
        no_twist[80:] = bytes(48)
        self.assertIsNone(rs.decode(no_twist)["twist"])
        no_twist[127] = 0x80  # -0.0 is not all zero bytes
        with self.assertRaisesRegex(ValueError, "twist bytes"):
            rs.decode(no_twist)

    def test_encode_refuses_what_decode_would(self):
        for change, message in [
            ({"sequence": -1}, "sequence"),
            ({"sequence": 2**32}, "sequence"),
            ({"time_s": math.inf}, "time"),
            ({"translation": (0.0, 0.0)}, "translation"),
            ({"rotation": (1.0, 0.0, 0.0, math.nan)}, "rotation"),
            ({"twist": ((0.0, 0.0, math.nan), (0.0, 0.0, 0.0))}, "angular velocity"),
            ({"twist": ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0))}, "linear velocity"),
        ]:
            with self.subTest(change=change):
                with self.assertRaisesRegex(ValueError, message):
                    rs.encode(**dict(GOLDEN, **change))

    def test_rotation_norm_error(self):
        self.assertEqual(rs.rotation_norm_error((0.5, 0.5, -0.5, 0.5)), 0.0)
        self.assertAlmostEqual(rs.rotation_norm_error((2.0, 0.0, 0.0, 0.0)), 1.0)


class FakeTime:
    def __init__(self, start=100.0):
        self.now = start

    def clock(self):
        return self.now

    def sleep(self, delay):
        if delay < 0:
            raise AssertionError(f"sleep({delay})")
        self.now += delay


class Udp(unittest.TestCase):
    def setUp(self):
        self.rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.rx.bind(("127.0.0.1", 0))
        self.rx.settimeout(5.0)
        self.port = self.rx.getsockname()[1]

    def tearDown(self):
        self.rx.close()

    def receive(self, n):
        return [rs.decode(self.rx.recv(rs.SAMPLE_LEN + 1)) for _ in range(n)]

    def test_stream_numbers_and_stamps_samples(self):
        times = iter([10.0, 10.5, 11.0])
        with rs.ReferenceStream(port=self.port, clock=lambda: next(times),
                                first_sequence=0xFFFFFFFF) as stream:
            self.assertEqual(stream.send((0.1, 0.2, 0.3), (1, 0, 0, 0)), 0xFFFFFFFF)
            stream.send((0.1, 0.2, 0.3), (1, 0, 0, 0), twist=((0, 0, 1), (0.1, 0, 0)))
            stream.send((0.1, 0.2, 0.3), (0, 0, 0, -1))
            self.assertEqual(stream.sent, 3)
            self.assertEqual(stream.sequence, 2)
        got = self.receive(3)
        self.assertEqual([s["sequence"] for s in got], [0xFFFFFFFF, 0, 1])
        self.assertEqual([s["time_s"] for s in got], [10.0, 10.5, 11.0])
        self.assertEqual(got[1]["twist"], ((0.0, 0.0, 1.0), (0.1, 0.0, 0.0)))
        self.assertEqual(got[2]["rotation"], (0.0, 0.0, 0.0, -1.0))

    def test_port_is_required(self):
        with self.assertRaises(TypeError):
            rs.ReferenceStream()

    def test_stream_circle_sends_duration_times_rate_plus_one(self):
        fake = FakeTime()
        out = io.StringIO()
        argv = ["--port", str(self.port), "--center=-0.5,0.1,0.4", "--rate", "20",
                "--period", "2", "--rotation", "0,0,1,0"]
        with contextlib.redirect_stdout(out):
            code = stream_circle.main(argv, clock=fake.clock, sleep=fake.sleep)
        self.assertEqual(code, 0)
        self.assertIn("sent 41 samples", out.getvalue())
        got = self.receive(41)
        self.assertEqual(got[0]["translation"], (-0.5, 0.1, 0.4))
        self.assertEqual(got[0]["twist"], ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))
        self.assertEqual([s["sequence"] for s in got], list(range(41)))
        for a, b in zip(got, got[1:]):
            self.assertAlmostEqual(b["time_s"] - a["time_s"], 0.05)
        self.assertTrue(all(s["rotation"] == (0.0, 0.0, 1.0, 0.0) for s in got))

    def test_stream_circle_bad_arguments_exit_2(self):
        for argv in [
            ["--center", "0,0,0"],
            ["--port", str(self.port), "--center", "0,0"],
            ["--port", str(self.port), "--center", "0,0,nan"],
            ["--port", str(self.port), "--center", "0,0,0", "--rotation", "1,1,0,0"],
            ["--port", str(self.port), "--center", "0,0,0", "--period", "0"],
            ["--port", str(self.port), "--center", "0,0,0", "--plane", "xx"],
            ["--port", "70000", "--center", "0,0,0"],
        ]:
            with self.subTest(argv=argv), contextlib.redirect_stderr(io.StringIO()):
                with self.assertRaises(SystemExit) as e:
                    stream_circle.main(argv, clock=FakeTime().clock, sleep=FakeTime().sleep)
                self.assertEqual(e.exception.code, 2)


class Circle(unittest.TestCase):
    CENTER = (0.5, -0.2, 0.3)

    def test_starts_at_center_at_rest(self):
        for plane in stream_circle.PLANES:
            position, velocity = stream_circle.circle_pose(0.0, self.CENTER, 0.02, 8.0, plane)
            self.assertEqual(position, self.CENTER)
            self.assertEqual(velocity, (0.0, 0.0, 0.0))

    def test_stays_on_the_circle_in_its_plane(self):
        for plane, (u, v) in stream_circle.PLANES.items():
            normal = 3 - u - v
            centre = list(self.CENTER)
            centre[u] -= 0.02
            for k in range(100):
                p, _ = stream_circle.circle_pose(0.13 * k, self.CENTER, 0.02, 8.0, plane)
                self.assertAlmostEqual(math.dist(p, centre), 0.02, places=12)
                self.assertEqual(p[normal], self.CENTER[normal])

    def test_velocity_is_the_derivative_and_ramps_smoothly(self):
        h = 1e-6
        previous_speed = 0.0
        for k in range(1, 200):
            t = 0.05 * k
            p0, _ = stream_circle.circle_pose(t - h, self.CENTER, 0.02, 8.0, "yz")
            p1, v = stream_circle.circle_pose(t, self.CENTER, 0.02, 8.0, "yz")
            p2, _ = stream_circle.circle_pose(t + h, self.CENTER, 0.02, 8.0, "yz")
            for i in range(3):
                self.assertAlmostEqual(v[i], (p2[i] - p0[i]) / (2 * h), places=7)
            speed = math.hypot(*v)
            self.assertGreaterEqual(speed, previous_speed - 1e-12)
            previous_speed = speed
        self.assertAlmostEqual(previous_speed, 2 * math.pi * 0.02 / 8.0, places=12)

    def test_phase_is_continuous_at_the_end_of_the_ramp(self):
        before, rate_before = stream_circle.phase(2.0 - 1e-9, 8.0)
        after, rate_after = stream_circle.phase(2.0, 8.0)
        self.assertAlmostEqual(before, after, places=8)
        self.assertAlmostEqual(rate_before, rate_after, places=8)


if __name__ == "__main__":
    unittest.main()
