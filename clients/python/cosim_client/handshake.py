"""The start-up handshake's logic (shared-types/src/runtime/handshake.rs):
our Hello, and the collector of the peers' Hellos that refuses a protocol
or scenario difference, or a second process of a role, in one line. The
transport (``transport.py``) moves the Hellos; this file only judges them.
"""

import ctypes
import os

from .errors import DomainBusy, ProtocolMismatch, ScenarioMismatch
from .services import PROTOCOL_VERSION, Role
from .wire import Hello

_SCHED_FIFO = 1
_PR_GET_TIMERSLACK = 30


def _timer_slack_ns():
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        v = libc.prctl(_PR_GET_TIMERSLACK, 0, 0, 0, 0)
        return max(int(v), 0)
    except (OSError, AttributeError):
        return 0


def hello_for(role, scenario, fingerprint, protocol=None):
    """Our Hello: protocol, role, fingerprint, seed, steps, pid, name and the
    scheduling facts in force (the node id is added by the transport)."""
    h = Hello()
    h.protocol = PROTOCOL_VERSION if protocol is None else protocol
    h.role = int(role)
    h.fingerprint = fingerprint
    h.seed = scenario.seed
    h.steps = scenario.steps
    h.pid = os.getpid()
    h.set_scenario_name(scenario.name)
    try:
        fifo = os.sched_getscheduler(0) == _SCHED_FIFO
        h.fifo = 1 if fifo else 0
        h.priority = os.sched_getparam(0).sched_priority if fifo else 0
        h.cpus = sum(1 << c for c in os.sched_getaffinity(0) if c < 64)
    except (AttributeError, OSError):
        pass
    h.timer_slack_ns = _timer_slack_ns()
    return h


def check_peer(me, p):
    """Raise unless peer Hello ``p`` speaks our protocol and runs our scenario."""
    my_role = Role(me.role)
    peer = Role(p.role)
    if p.protocol != me.protocol:
        raise ProtocolMismatch(my_role, peer, me.protocol, p.protocol)
    if p.fingerprint != me.fingerprint:
        raise ScenarioMismatch(my_role, peer, me, p)


class HelloCollector:
    """Collects the peers' Hellos during a handshake."""

    def __init__(self, me, domain):
        self.me = me
        self.role = Role(me.role)
        self.peers = self.role.peers()
        self.domain = domain
        self.seen = [None, None]
        self.heard = [False, False]

    def add(self, h):
        """Account for one received Hello (a copy); raise on a refusal."""
        if h.pid == self.me.pid and h.role == self.me.role:
            return  # our own
        if h.role not in (1, 2, 3):
            return  # not a role of the ring (a tap's): not ours to judge
        role = Role(h.role)
        if role == self.role:
            raise DomainBusy(self.domain, role, h.pid)
        i = self.peers.index(role)
        self.heard[i] = True
        prev = self.seen[i]
        if prev is not None and prev.pid != h.pid:
            raise DomainBusy(self.domain, role, h.pid)
        check_peer(self.me, h)
        self.seen[i] = h

    def heard_all(self):
        return all(self.heard)

    def done(self):
        """{role: Hello} once both peers' Hellos came and matched."""
        if all(s is not None for s in self.seen):
            return dict(zip(self.peers, self.seen))
        return None

    def missing(self):
        """The peers not seen yet, e.g. "hysteresis-proc"."""
        return " and ".join(
            r.process_name for r, s in zip(self.peers, self.seen) if s is None
        )
