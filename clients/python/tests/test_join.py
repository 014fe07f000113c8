"""Joining a run without iceoryx2: the Hello collector's refusals, the
options from flags and environment, the scenario the client reads, the
reference, and the PID example's law."""

import argparse
import math
import os
import sys
import unittest

from cosim_client import libm
from cosim_client.errors import DomainBusy, InputError, ProtocolMismatch, ScenarioMismatch
from cosim_client.handshake import HelloCollector, hello_for
from cosim_client.options import JoinOptions, add_join_arguments
from cosim_client.scenario import Scenario, parse_fingerprint
from cosim_client.services import PROTOCOL_VERSION, Role
from cosim_client.stage import Sample

EXAMPLES = os.path.join(os.path.dirname(__file__), "..", "examples")


def hello(role, pid, fp=0xABC, protocol=PROTOCOL_VERSION, name="example2"):
    s = Scenario.load(name)
    h = hello_for(role, s, fp, protocol)
    h.pid = pid
    return h


class Handshake(unittest.TestCase):
    def test_collects_both_peers_and_ignores_ours_and_taps(self):
        me = hello(Role.CTRL, 10)
        col = HelloCollector(me, "d")
        col.add(me)
        tap = hello(Role.CTRL, 99)
        tap.role = 7
        col.add(tap)
        self.assertIsNone(col.done())
        col.add(hello(Role.PLANT, 11))
        self.assertEqual(col.missing(), "hysteresis-proc")
        col.add(hello(Role.ACTUATOR, 12))
        peers = col.done()
        self.assertEqual((peers[Role.PLANT].pid, peers[Role.ACTUATOR].pid), (11, 12))
        self.assertTrue(col.heard_all())

    def test_refusals_are_one_line(self):
        me = hello(Role.CTRL, 10)
        col = HelloCollector(me, "d")
        with self.assertRaises(ProtocolMismatch) as c:
            col.add(hello(Role.PLANT, 11, protocol=2))
        self.assertEqual(
            str(c.exception),
            "protocol mismatch: plant-proc speaks protocol v2, ctrl-proc speaks v3; rebuild all three from the same source",
        )
        self.assertTrue(col.heard[0])
        with self.assertRaises(ScenarioMismatch) as c:
            col.add(hello(Role.ACTUATOR, 12, fp=0xDEF))
        self.assertIn("fingerprint 0000000000000def", str(c.exception))
        self.assertIn("ctrl-proc runs `example2` seed 1 (40000 steps", str(c.exception))
        with self.assertRaises(DomainBusy):
            col.add(hello(Role.CTRL, 13))
        col.add(hello(Role.PLANT, 11))
        with self.assertRaises(DomainBusy):
            col.add(hello(Role.PLANT, 14))


class Options(unittest.TestCase):
    def parse(self, argv, env):
        p = argparse.ArgumentParser()
        add_join_arguments(p)
        return JoinOptions(p.parse_args(argv), env)

    def test_flags_win_over_variables_over_defaults(self):
        o = self.parse([], {})
        self.assertEqual((o.domain, o.scenario, o.mode, o.timeout, o.wait), ("default", "example2", "realtime", 3.0, "block"))
        self.assertEqual(o.iox_root, f"/tmp/cosim-iceoryx2-{os.getuid()}/")
        self.assertIsNone(o.fingerprint)
        env = {"COSIM_DOMAIN": "d1", "COSIM_MODE": "lockstep", "COSIM_SEED": "4", "COSIM_FINGERPRINT": "00ff", "COSIM_IOX_ROOT": "/tmp/x"}
        o = self.parse(["--domain", "d2"], env)
        self.assertEqual((o.domain, o.mode, o.seed, o.fingerprint, o.wait, o.iox_root), ("d2", "lockstep", 4, 255, "yield", "/tmp/x/"))
        o = self.parse(["--duration", "6", "--switching", "random:0.5"], {})
        self.assertEqual(o.scenario_args(), ["--scenario", "example2", "--duration", "6.0", "--switching", "random:0.5"])

    def test_bad_values_are_one_line_naming_the_source(self):
        for argv, env, msg in [
            (["--mode", "fast"], {}, "--mode: `fast` is not a mode"),
            ([], {"COSIM_SEED": "x"}, "COSIM_SEED: `x` is not a int"),
            ([], {"COSIM_DOMAIN": "a b"}, "COSIM_DOMAIN: `a b` must be 1 to 64"),
            (["--timeout", "0"], {}, "--timeout: 0.0 must be a number"),
            ([], {"COSIM_FINGERPRINT": "xyz"}, "COSIM_FINGERPRINT: `xyz` is not a fingerprint"),
        ]:
            with self.assertRaises(InputError) as c:
                self.parse(argv, env)
            self.assertTrue(str(c.exception).startswith(msg), str(c.exception))
            self.assertNotIn("\n", str(c.exception))


class ScenarioAndReference(unittest.TestCase):
    def test_builtin_names_overrides_and_defaults(self):
        s = Scenario.load("example2")
        self.assertEqual((s.name, s.dt, s.order, s.seed, s.steps), ("example2", 1e-3, 2, 1, 40000))
        s = Scenario.load("example1-noise0.1", seed=7, duration=2.0)
        self.assertEqual((s.order, s.seed, s.steps), (3, 7, 20000))
        self.assertEqual(s.controller["centres"], [-1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5])
        with self.assertRaises(InputError) as c:
            Scenario.load("no-such-scenario")
        self.assertIn("cannot read scenario no-such-scenario", str(c.exception))
        self.assertEqual(parse_fingerprint("0x00000000000000Ff", "x"), 255)

    def test_reference_derivatives(self):
        s = Scenario.load("example2")
        t = 0.7
        d = s.reference.derivatives(t, 3)
        self.assertEqual(d[0], libm.sin(0.5 * t) + libm.sin(1.5 * t))
        self.assertAlmostEqual(d[1], 0.5 * libm.cos(0.5 * t) + 1.5 * libm.cos(1.5 * t), places=15)
        self.assertAlmostEqual(d[2], -0.25 * libm.sin(0.5 * t) - 2.25 * libm.sin(1.5 * t), places=15)
        self.assertAlmostEqual(d[0], math.sin(0.5 * t) + math.sin(1.5 * t), places=15)


class PidLaw(unittest.TestCase):
    def test_the_documented_discrete_law(self):
        sys.path.insert(0, EXAMPLES)
        try:
            import pid
        finally:
            sys.path.remove(EXAMPLES)
        s = Scenario.load("example2")
        args = argparse.Namespace(kp=2.0, ki=0.5, kd=0.25)
        c = pid.PID(s, args)
        dt = s.dt
        e_prev, integral = None, 0.0
        for k, x1 in enumerate([0.0, 0.1, 0.15, 0.12]):
            t = k * dt
            out = c.step(Sample(k, t, 1, (x1, 0.0)))
            yd = s.reference.value(t)
            e = x1 - yd
            ep = e if e_prev is None else e_prev
            integral = integral + e * dt
            de = (e - ep) / dt
            want = -((2.0 * e + 0.5 * integral) + 0.25 * de)
            self.assertEqual(out.v, want)
            self.assertEqual((out.yd, tuple(out.z)), (yd, (e,)))
            if k == 0:
                self.assertEqual(out.v, -((2.0 * e + 0.5 * (e * dt)) + 0.0))
            e_prev = e


if __name__ == "__main__":
    unittest.main()
