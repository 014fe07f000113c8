"""The controller's stage loop, over a scripted upstream: every rule of
shared-types/src/runtime/stage.rs for the controller role (docs/WIRE.md
section 5.4), and the END|ABORT it leaves behind on each failure."""

import math
import unittest

from cosim_client import signals
from cosim_client.errors import (
    EXIT_INTERRUPTED,
    Interrupted,
    PeerAborted,
    Sequence,
    StepFailed,
    Timeout,
)
from cosim_client.services import Role
from cosim_client.stage import Controller, Output, run_loop
from cosim_client.wire import NONE, ControlSample, Flags, PlantSample

N = 2


def plant(k, flags=0, x=(0.5, -0.25)):
    p = PlantSample()
    p.header.k = k
    p.header.t = k * 1e-3
    p.header.n = N
    p.header.flags = flags
    p.header.stamps.plant_send_ns = 1000 + k
    p.sigma = 1
    for i, v in enumerate(x):
        p.x[i] = v
    return p


class Script:
    """recv/send over a list of PlantSamples (an exception in the list is raised)."""

    def __init__(self, inputs):
        self.inputs = list(inputs)
        self.sent = []
        self.expected = []

    def recv(self, into, k):
        self.expected.append(k)
        item = self.inputs.pop(0)
        if isinstance(item, Exception):
            raise item
        ctypes_copy(into, item)

    def send(self, out):
        c = ControlSample()
        ctypes_copy(c, out)
        self.sent.append(c)


def ctypes_copy(dst, src):
    import ctypes

    ctypes.memmove(ctypes.addressof(dst), ctypes.addressof(src), ctypes.sizeof(src))


class Echo(Controller):
    """v = x1 + 10 k, with every diagnostic."""

    def __init__(self):
        self.calls = []

    def step(self, s):
        self.calls.append(s.k)
        return Output(s.x[0] + 10 * s.k, yd=0.1, z=(1.0, 2.0), theta=(3.0, 4.0), iota=5.0, vbar=6.0)


def run(inputs, ctrl=None, mode="lockstep"):
    sc = Script(inputs)
    c = ctrl or Echo()
    err = None
    rep = None
    try:
        rep = run_loop(sc.recv, sc.send, c, N, mode)
    except Exception as e:  # noqa: BLE001 - the test looks at it
        err = e
    return sc, c, rep, err


class StageLoop(unittest.TestCase):
    def setUp(self):
        signals.clear()

    def tearDown(self):
        signals.clear()

    def test_steps_forward_the_end_and_chain_prev(self):
        sc, c, rep, err = run([plant(0), plant(1), plant(2), plant(3, Flags.END)])
        self.assertIsNone(err)
        self.assertEqual(rep.handled, 3)
        self.assertEqual(c.calls, [0, 1, 2])
        self.assertEqual([o.header.k for o in sc.sent], [0, 1, 2, 3])
        self.assertEqual([o.header.ctrl_prev for o in sc.sent], [NONE, 0, 1, 2])
        first = sc.sent[0]
        self.assertEqual(first.v, 0.5)
        self.assertEqual((first.yd, first.iota, first.vbar), (0.1, 5.0, 6.0))
        self.assertEqual(list(first.z[:3]), [1.0, 2.0, 0.0])
        self.assertEqual(list(first.theta[:3]), [3.0, 4.0, 0.0])
        self.assertEqual((first.header.t, first.header.n, first.header.flags), (0.0, N, 0))
        st = first.header.stamps
        self.assertEqual(st.plant_send_ns, 1000)
        self.assertGreater(st.ctrl_recv_ns, 0)
        self.assertGreaterEqual(st.ctrl_send_ns, st.ctrl_recv_ns)
        end = sc.sent[3]
        self.assertEqual(end.header.flags, Flags.END)
        self.assertEqual(end.header.stamps.plant_send_ns, 0)  # zero stamps on the END
        self.assertEqual(sc.expected, [0, 1, 2, 3])

    def test_a_ping_is_echoed_without_a_step(self):
        sc, c, rep, err = run([plant(0, Flags.PING), plant(1, Flags.PING), plant(0), plant(1, Flags.END)], mode="realtime")
        self.assertIsNone(err)
        self.assertEqual(c.calls, [0])
        echo = sc.sent[0]
        self.assertEqual((echo.header.k, echo.header.flags), (0, Flags.PING))
        self.assertEqual(echo.header.stamps.plant_send_ns, 1000)
        self.assertEqual(echo.header.ctrl_prev, NONE)
        self.assertEqual(echo.v, 0.0)
        self.assertEqual(sc.sent[2].header.k, 0)

    def test_replayed_skips(self):
        sc, c, rep, err = run(
            [
                plant(0),
                plant(1, Flags.SKIP_CTRL),
                plant(2, Flags.SKIP_ACT),
                plant(3, Flags.SKIPPED),
                plant(4, Flags.END),
            ]
        )
        self.assertIsNone(err)
        self.assertEqual(c.calls, [0, 2])
        fl = [o.header.flags for o in sc.sent]
        self.assertEqual(fl, [0, Flags.SKIPPED, Flags.SKIP_ACT, Flags.SKIPPED, Flags.END])
        self.assertEqual([o.header.ctrl_prev for o in sc.sent], [NONE, 0, 0, 2, 2])
        self.assertEqual(sc.sent[1].v, 0.0)  # header only
        self.assertEqual(sc.sent[1].header.stamps.plant_send_ns, 1001)  # stamps kept
        sc, c, rep, err = run([plant(0, Flags.SKIP_CTRL | Flags.SKIP_ACT), plant(1, Flags.END)])
        self.assertEqual(sc.sent[0].header.flags, Flags.SKIPPED | Flags.SKIP_ACT)

    def test_real_time_skips_overwritten_samples(self):
        sc, c, rep, err = run([plant(0), plant(3), plant(4, Flags.END)], mode="realtime")
        self.assertIsNone(err)
        self.assertEqual(rep.skipped, 2)
        self.assertEqual(c.calls, [0, 3])
        self.assertEqual(sc.sent[1].header.ctrl_prev, 0)
        self.assertEqual(sc.expected, [0, 1, 4])

    def test_lockstep_refuses_a_gap_and_aborts_downstream(self):
        sc, c, rep, err = run([plant(0), plant(2)])
        self.assertIsInstance(err, Sequence)
        self.assertEqual(str(err), "protocol error: expected PlantSample of step 1 from plant-proc, got step 2")
        abort = sc.sent[-1]
        self.assertEqual(abort.header.flags, Flags.with_fault(Flags.END | Flags.ABORT, Role.PLANT))
        self.assertEqual((abort.header.k, abort.header.ctrl_prev), (1, 0))

    def test_an_abort_from_the_plant_is_forwarded_once(self):
        fl = Flags.with_fault(Flags.END | Flags.ABORT | Flags.INTERRUPTED, Role.PLANT)
        sc, c, rep, err = run([plant(0), plant(1, fl)])
        self.assertIsInstance(err, PeerAborted)
        self.assertEqual(str(err), "plant-proc aborted the run at step 1 (interrupted)")
        self.assertEqual(err.exit_code(), EXIT_INTERRUPTED)
        self.assertEqual([o.header.flags for o in sc.sent], [0, fl])
        fl = Flags.with_fault(Flags.END | Flags.ABORT, Role.ACTUATOR)
        sc, c, rep, err = run([plant(0, fl)])
        self.assertEqual(str(err), "plant-proc aborted the run at step 0: hysteresis-proc failed")
        self.assertEqual(err.exit_code(), 1)

    def test_a_failing_step_is_named_and_aborts_with_our_fault(self):
        class Bad(Controller):
            def __init__(self):
                pass

            def step(self, s):
                if s.k == 1:
                    raise ZeroDivisionError("division by zero")
                return 0.0

        sc, c, rep, err = run([plant(0), plant(1)], ctrl=Bad())
        self.assertIsInstance(err, StepFailed)
        self.assertEqual(str(err), "controller step failed at step 1: ZeroDivisionError: division by zero")
        self.assertEqual(sc.sent[-1].header.flags, Flags.with_fault(Flags.END | Flags.ABORT, Role.CTRL))

    def test_a_bare_v_leaves_the_diagnostics_nan_and_zero_beyond_n(self):
        class Bare(Controller):
            def __init__(self):
                pass

            def step(self, s):
                return -1.5

        sc, c, rep, err = run([plant(0), plant(1, Flags.END)], ctrl=Bare())
        o = sc.sent[0]
        self.assertEqual(o.v, -1.5)
        for v in (o.yd, o.iota, o.vbar, o.z[0], o.z[1], o.theta[0], o.theta[1]):
            self.assertTrue(math.isnan(v))
        self.assertEqual((o.z[2], o.theta[15]), (0.0, 0.0))

    def test_a_wrong_return_is_one_line(self):
        class Wrong(Controller):
            def __init__(self):
                pass

            def step(self, s):
                return "fast"

        sc, c, rep, err = run([plant(0)], ctrl=Wrong())
        self.assertIsInstance(err, StepFailed)
        self.assertEqual(str(err), "controller step at step 0 returned str, not a number or an Output")

        class TooMany(Controller):
            def __init__(self):
                pass

            def step(self, s):
                return Output(0.0, z=(1.0, 2.0, 3.0))

        sc, c, rep, err = run([plant(0)], ctrl=TooMany())
        self.assertEqual(str(err), "controller step at step 0 returned 3 values of z (n = 2)")

    def test_a_signal_ends_the_loop_as_an_interrupt(self):
        class Stopper(Controller):
            def __init__(self):
                pass

            def step(self, s):
                signals.request_stop(15)
                return 0.0

        sc, c, rep, err = run([plant(0), plant(1)], ctrl=Stopper())
        self.assertIsInstance(err, Interrupted)
        self.assertEqual(err.exit_code(), EXIT_INTERRUPTED)
        want = Flags.with_fault(Flags.END | Flags.ABORT | Flags.INTERRUPTED, Role.CTRL)
        self.assertEqual(sc.sent[-1].header.flags, want)
        self.assertEqual(sc.sent[-1].header.k, 1)

    def test_a_silent_plant_is_named_as_the_fault(self):
        sc, c, rep, err = run([plant(0), Timeout(Role.PLANT, "PlantSample", 1, 3.0)])
        self.assertEqual(str(err), "no PlantSample of step 1 from plant-proc within 3 s (peer hung or stopped answering)")
        self.assertEqual(sc.sent[-1].header.flags, Flags.with_fault(Flags.END | Flags.ABORT, Role.PLANT))


if __name__ == "__main__":
    unittest.main()
