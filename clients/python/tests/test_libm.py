"""cosim_client.libm gives the libm crate's (0.2.16) f64 exp, sin and cos
bit for bit: the fixture tests/libm_0.2.16.txt holds the crate's own results
(special values, thresholds, random bits, the controller's arguments, the
large argument reduction), and the functions never raise where ``math``
would."""

import math
import os
import struct
import unittest

from cosim_client import libm

FIXTURE = os.path.join(os.path.dirname(__file__), "libm_0.2.16.txt")
FUNCTIONS = {"e": libm.exp, "s": libm.sin, "c": libm.cos}
_Q = struct.Struct("<Q")
_D = struct.Struct("<d")


def bits(x):
    return _Q.unpack(_D.pack(x))[0]


def value(b):
    return _D.unpack(_Q.pack(b))[0]


def cases():
    with open(FIXTURE) as f:
        for line in f:
            if line.startswith("#") or not line.strip():
                continue
            fn, cat, arg, res = line.split()
            yield fn, cat, int(arg, 16), int(res, 16)


class AgreesWithTheCrate(unittest.TestCase):
    def test_every_fixture_case_bit_for_bit(self):
        seen = {}
        bad = []
        for fn, cat, arg, res in cases():
            seen[fn] = seen.get(fn, 0) + 1
            got = bits(FUNCTIONS[fn](value(arg)))
            if got != res:
                bad.append(f"{fn} {cat} {arg:016x}: {got:016x}, crate {res:016x}")
        self.assertEqual(bad, [])
        self.assertGreater(min(seen.values()), 800, seen)

    def test_fixture_reaches_every_path(self):
        # the paths of rem_pio2 (small, medium, large) and exp's reductions
        args = {fn: [] for fn in FUNCTIONS}
        for fn, _cat, arg, _res in cases():
            args[fn].append(abs(value(arg)))
        trig = args["s"] + args["c"]
        self.assertTrue(any(1.0 < a < 5.0 for a in trig))
        self.assertTrue(any(10.0 < a < 1.6e6 for a in trig))
        self.assertTrue(any(1.7e6 < a < 1e300 for a in trig))
        self.assertTrue(any(a > 1e300 and a != math.inf for a in trig))
        e = args["e"]
        self.assertTrue(any(709.1 < a <= 709.782712893384 for a in e))  # scalbn by 2^1024
        self.assertTrue(any(708.4 < a < 745.13 for a in e))  # subnormal results


class EdgeCases(unittest.TestCase):
    def test_never_raises_and_propagates(self):
        inf, nan = math.inf, math.nan
        self.assertEqual(libm.exp(inf), inf)
        self.assertEqual(libm.exp(1000.0), inf)
        self.assertEqual(bits(libm.exp(-inf)), 0)
        self.assertEqual(libm.exp(-0.0), 1.0)
        for f in (libm.exp, libm.sin, libm.cos):
            self.assertTrue(math.isnan(f(nan)))
        for f in (libm.sin, libm.cos):
            self.assertTrue(math.isnan(f(inf)))
            self.assertTrue(math.isnan(f(-inf)))
        self.assertEqual(bits(libm.sin(-0.0)), bits(-0.0))
        self.assertEqual(libm.cos(-0.0), 1.0)

    def test_the_crates_own_tests(self):
        # sin.rs test_near_pi and rem_pio2.rs test_near_pi
        self.assertEqual(bits(libm.sin(value(0x400921FB000FD5DD))), 0x3EA50D15CED1A4A2)
        self.assertEqual(
            libm._rem_pio2(3.141592025756836),
            (2, -6.278329573009626e-7, -2.1125998133974653e-23),
        )
        self.assertEqual(
            libm._rem_pio2(3.141592979431152),
            (2, 3.2584135866119817e-7, -2.1125998133974653e-23),
        )
        libm._rem_pio2(-3054214.5490637687)
        libm._rem_pio2(917340800458.2274)

    def test_close_to_math(self):
        # not the same bits as glibc everywhere, but within an ulp or so
        for i in range(-200, 201):
            x = i * 0.173
            for f, g in ((libm.sin, math.sin), (libm.cos, math.cos)):
                self.assertAlmostEqual(f(x), g(x), delta=4e-16 * max(1.0, abs(g(x))))
            y = -abs(x) * 3.0
            self.assertAlmostEqual(libm.exp(y) / math.exp(y), 1.0, delta=4e-16)


if __name__ == "__main__":
    unittest.main()
