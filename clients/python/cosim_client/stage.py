"""The controller's stage loop, rule for rule that of
shared-types/src/runtime/stage.rs for the controller role (docs/WIRE.md
section 5), and the :class:`Controller` base class a user subclasses.

Per PlantSample: a SIGINT/SIGTERM is looked for first; a PING is echoed at
once (header only, its flags and stamps, no step); an END is forwarded
(header only, zero stamps) and ends the loop, with an error if it carried
ABORT; in real time a later k than expected is accepted and the gap counted
as skipped (older samples were overwritten); any other k than expected is a
protocol error; a replayed skip (SKIP_CTRL or SKIPPED) is answered with a
header-only SKIPPED sample carrying SKIP_ACT through, without a step;
anything else is stepped on: ControlSample k with the values of
``Controller.step``, SKIP_ACT passed through, the plant's stamps plus ours,
``ctrl_prev`` = the step we stepped on before (NONE at first). A failure of
our own is announced downstream as END|ABORT with the fault role.
"""

import ctypes
import os
import sys
import time

from .errors import CosimError, Interrupted, PeerAborted, Sequence, StepFailed
from .services import Role
from .signals import stop_requested
from .wire import NONE, ControlSample, Flags, Header, PlantSample, Stamps

NAN = float("nan")


class Sample:
    """What ``step`` gets: step k, t_k [s], sigma_k (1-based mode), and x_k
    (a tuple of the n states), read from PlantSample k."""

    __slots__ = ("k", "t", "sigma", "x")

    def __init__(self, k, t, sigma, x):
        self.k, self.t, self.sigma, self.x = k, t, sigma, x

    def __repr__(self):
        return f"Sample(k={self.k}, t={self.t}, sigma={self.sigma}, x={self.x})"


class Output:
    """What ``step`` may return instead of a bare v: v_k and the diagnostics
    the trace has columns for. Anything not given is sent as NaN (the trace
    shows ``NaN``; see docs/WIRE.md section 5.6)."""

    __slots__ = ("v", "yd", "z", "theta", "iota", "vbar")

    def __init__(self, v, yd=NAN, z=(), theta=(), iota=NAN, vbar=NAN):
        self.v, self.yd, self.z, self.theta, self.iota, self.vbar = v, yd, z, theta, iota, vbar


class Controller:
    """Subclass this and write ``step``; :func:`cosim_client.run` does the rest.

    ``step(sample)`` is called once per PlantSample the controller steps
    on, in order of k, and returns v_k (a float) or an :class:`Output`.
    It is never called for pings, ENDs or replayed skips.
    """

    @classmethod
    def add_arguments(cls, parser):
        """Add the controller's own flags (gains) to the argparse parser."""

    def __init__(self, scenario, args):
        """``scenario``: :class:`cosim_client.scenario.Scenario`; ``args``:
        the parsed flags (the controller's own among them)."""
        self.scenario = scenario
        self.args = args

    def step(self, sample):
        raise NotImplementedError("a Controller must define step(sample)")


class Report:
    """What the loop did: samples stepped on, samples skipped (real time)."""

    def __init__(self):
        self.handled = 0
        self.skipped = 0


def _bare(out, h, flags, stamps, last):
    """A header-only ControlSample: k, t, n, flags, stamps, prev fields."""
    ctypes.memset(ctypes.addressof(out), 0, ctypes.sizeof(out))
    oh = out.header
    oh.k = h.k
    oh.t = h.t
    oh.n = h.n
    oh.flags = flags
    if stamps is not None:
        oh.stamps = stamps
    oh.act_prev = h.act_prev
    oh.ctrl_prev = last


def _vector(dst, values, n, what, k):
    """Write the first n entries of a wire vector: given values, NaN after."""
    m = len(values)
    if m > n:
        raise StepFailed(f"controller step at step {k} returned {m} values of {what} (n = {n})")
    for i in range(m):
        dst[i] = values[i]
    for i in range(m, n):
        dst[i] = NAN


def _fill(out, r, n, k):
    if isinstance(r, Output):
        out.v = r.v
        out.yd = r.yd
        out.iota = r.iota
        out.vbar = r.vbar
        _vector(out.z, r.z, n, "z", k)
        _vector(out.theta, r.theta, n, "theta", k)
    else:
        out.v = r
        out.yd = out.iota = out.vbar = NAN
        _vector(out.z, (), n, "z", k)
        _vector(out.theta, (), n, "theta", k)


def run_loop(recv, send, controller, n, mode, report=None):
    """Run the stage loop until the plant's END.

    ``recv(into, k)`` copies the next PlantSample into ``into`` (raising
    Timeout, PeerDied, Interrupted); ``send(sample)`` delivers a
    ControlSample. Returns the :class:`Report`; raises the CosimError that
    ended the run (after telling downstream, unless it was forwarded).
    """
    rep = report or Report()
    realtime = mode == "realtime"
    inp = PlantSample()
    out = ControlSample()
    zero = Stamps()
    k = 0
    last = NONE
    forwarded = False
    mono = time.monotonic_ns
    try:
        while True:
            sig = stop_requested()
            if sig:
                raise Interrupted(sig)
            recv(inp, k)
            h = inp.header
            fl = h.flags
            if fl & Flags.PING:
                _bare(out, h, fl, h.stamps, last)
                send(out)
                continue
            if fl & Flags.END:
                _bare(out, h, fl, zero, last)
                try:
                    send(out)
                except CosimError:
                    pass
                if fl & Flags.ABORT:
                    forwarded = True
                    raise PeerAborted(Role.PLANT, h.k, fl)
                return rep
            if realtime and h.k > k:
                rep.skipped += h.k - k
                k = h.k
            if h.k != k:
                raise Sequence(Role.PLANT, "PlantSample", k, h.k)
            if fl & (Flags.SKIP_CTRL | Flags.SKIPPED):
                _bare(out, h, Flags.SKIPPED | (fl & Flags.SKIP_ACT), h.stamps, last)
                send(out)
                k += 1
                continue
            recv_ns = mono()
            sample = Sample(k, h.t, inp.sigma, tuple(inp.x[:n]))
            try:
                r = controller.step(sample)
            except CosimError:
                raise
            except Exception as e:
                if os.environ.get("COSIM_TRACEBACK"):
                    import traceback

                    traceback.print_exc(file=sys.stderr)
                raise StepFailed(
                    f"controller step failed at step {k}: {type(e).__name__}: {e}"
                ) from e
            compute_ns = mono() - recv_ns
            ctypes.memset(ctypes.addressof(out), 0, ctypes.sizeof(out))
            try:
                _fill(out, r, n, k)
            except TypeError as e:
                raise StepFailed(
                    f"controller step at step {k} returned {type(r).__name__}, "
                    "not a number or an Output"
                ) from e
            oh = out.header
            oh.k = k
            oh.t = h.t
            oh.n = h.n
            oh.flags = fl & Flags.SKIP_ACT
            oh.stamps = h.stamps
            oh.act_prev = h.act_prev
            oh.ctrl_prev = last
            st = oh.stamps
            st.ctrl_recv_ns = recv_ns
            st.ctrl_compute_ns = compute_ns
            st.ctrl_send_ns = mono()
            send(out)
            last = k
            k += 1
            rep.handled += 1
    except CosimError as e:
        if not forwarded:
            _bare(out, Header(k=k), e.abort_flags(Role.CTRL), zero, last)
            try:
                send(out)
            except CosimError:
                pass
        raise

