"""The iceoryx2 side of a client: one node in the domain's prefix and root
folder, the data ports of a role with the settings of docs/WIRE.md section 6
(shared-types/src/runtime/transport/iox.rs), the Hello exchange, and the
wait for a sample (poll or block, with the timeout that names a silent peer
and the liveness check that names a dead one).

Samples are copied out of shared memory into a ctypes structure owned by
the caller and released at once (``subscriber_max_borrowed_samples`` is 1).
"""

import ctypes
import os
import time

import iceoryx2 as iox2

from . import services as sv
from .errors import (
    ConnectTimeout,
    HandshakeTimeout,
    Interrupted,
    PeerDied,
    Timeout,
    TransportError,
)
from .handshake import HelloCollector, check_peer
from .signals import stop_requested
from .wire import Hello

#: Longest single block of a blocking wait [s] (stop flag, liveness and
#: timeout are checked between blocks), as the Rust waiter.
BLOCK_SLICE = 0.020
#: How often a stalled wait checks that the publisher's node is alive [s].
LIVENESS_EVERY = 0.050
#: How long a refusing process keeps its Hello visible [s].
HELLO_LINGER = 0.100
#: The shortest wait handed to iceoryx2's listener [s] (whole microseconds;
#: 0 would mean no timeout).
MIN_WAIT = 1e-6


def _err(what, service, e, payload=None):
    text = f"cannot open {what} of service `{service}`: {type(e).__name__} {e}"
    if payload is not None and "IncompatibleTypes" in str(e):
        # iceoryx2 compares type name, size and alignment: say ours.
        from .wire import LAYOUT

        want = [(n, sz, al) for (n, sz, al, _) in LAYOUT.values() if n == payload.type_name()]
        contract = f"docs/WIRE.md section 2 gives {want[0][1]} bytes, align {want[0][2]}" if want else (
            "docs/WIRE.md section 2 has no such type name"
        )
        text += (
            f" (this client's payload `{payload.type_name()}` is {ctypes.sizeof(payload)} bytes, "
            f"align {ctypes.alignment(payload)}; {contract})"
        )
    return TransportError(text)


class Rx:
    """The receiving end of a data link."""

    def __init__(self, node, config, service_name, payload, mode, role, blocking):
        self.name = service_name
        self.payload = payload
        self.config = config
        self.publisher_node = 0
        try:
            self.service = _data_service(node, service_name, payload, mode)
            self.subscriber = (
                self.service.subscriber_builder()
                .buffer_size(sv.buffer_size(mode, role))
                .create()
            )
        except iox2.SubscriberCreateError as e:
            raise TransportError(
                f"cannot subscribe to `{service_name}`: {e} (is another process of this role in the domain?)"
            ) from e
        except Exception as e:  # iceoryx2 raises its own exception types
            raise _err("subscriber", service_name, e, payload) from e
        self.listener = None
        if blocking:
            try:
                self.event = _event_service(node, service_name)
                self.listener = self.event.listener_builder().create()
            except Exception as e:
                raise _err("listener", service_name, e) from e
        self._size = ctypes.sizeof(payload)

    def try_recv(self, into):
        """Copy the next sample into ``into``; False if none is there."""
        try:
            s = self.subscriber.receive()
        except Exception as e:
            raise TransportError(f"receive on `{self.name}` failed: {e}") from e
        if s is None:
            return False
        ctypes.memmove(ctypes.addressof(into), s.payload_ptr, self._size)
        s.delete()
        return True

    def block(self, seconds):
        """Sleep on the link's event (or briefly) for at most ``seconds``."""
        if self.listener is None:
            time.sleep(min(max(seconds, 0.0), 50e-6))
            return
        if seconds < MIN_WAIT:
            # iceoryx2 0.10 cuts the timeout to whole microseconds and 0
            # means none: the wait would last until the next event (forever
            # if the publisher is dead). Nothing is left to wait for.
            return
        try:
            self.listener.timed_wait(iox2.Duration.from_secs_f64(seconds))
        except iox2.ListenerWaitError:
            pass  # a signal woke the wait: the caller looks at the stop flag

    def publisher_alive(self):
        """Whether the publisher's node is alive (True until its Hello named it)."""
        if self.publisher_node == 0:
            return True
        try:
            states = iox2.Node.list(iox2.ServiceType.Ipc, self.config)
        except Exception:
            return True  # the list could not be read: do not call a peer dead for that
        for st in states:
            if isinstance(st, iox2.NodeState.Alive) and st._0.id.value == self.publisher_node:
                return True
        return False

    def wait_connected(self, timeout):
        peer = sv.LINKS[self.name][0]
        _poll_until(
            timeout,
            lambda: self.service.dynamic_config.number_of_publishers >= 1,
            lambda: ConnectTimeout(peer, self.name, timeout),
        )


class Tx:
    """The sending end of a data link (publisher and notifier)."""

    def __init__(self, node, service_name, payload, mode):
        self.name = service_name
        try:
            self.service = _data_service(node, service_name, payload, mode)
            self.publisher = (
                self.service.publisher_builder()
                .max_loaned_samples(1)
                # Safe overflow is on: the strategy is never consulted. A
                # discarding one can never block (the Python binding has no
                # timeout handler).
                .backpressure_strategy(iox2.BackpressureStrategy.DiscardData)
                .create()
            )
        except iox2.PublisherCreateError as e:
            raise TransportError(
                f"cannot publish on `{service_name}`: {e} (is another process of this role in the domain?)"
            ) from e
        except Exception as e:
            raise _err("publisher", service_name, e, payload) from e
        try:
            self.event = _event_service(node, service_name)
            self.notifier = self.event.notifier_builder().create()
        except Exception as e:
            raise _err("notifier", service_name, e) from e

    def send(self, sample):
        """Deliver ``sample`` (a ctypes structure) and wake the listeners."""
        try:
            self.publisher.send_copy(sample)
            self.notifier.notify()
        except Exception as e:
            raise TransportError(f"send on `{self.name}` failed: {e}") from e

    def wait_connected(self, timeout):
        subs = sv.LINKS[self.name][1]
        _poll_until(
            timeout,
            lambda: self.service.dynamic_config.number_of_subscribers >= len(subs),
            lambda: ConnectTimeout(subs[0], self.name, timeout),
        )


def _data_service(node, name, payload, mode):
    return (
        node.service_builder(iox2.ServiceName.new(name))
        .publish_subscribe(payload)
        .enable_safe_overflow(True)
        .history_size(0)
        .subscriber_max_buffer_size(sv.service_buffer(mode))
        .subscriber_max_borrowed_samples(1)
        .max_publishers(1)
        .max_subscribers(sv.max_subscribers(name))
        .max_nodes(sv.MAX_NODES)
        .open_or_create()
    )


def _event_service(node, name):
    return (
        node.service_builder(iox2.ServiceName.new(name + sv.EVENT_SUFFIX))
        .event()
        .max_notifiers(1)
        .max_listeners(sv.max_subscribers(name))
        .max_nodes(sv.MAX_NODES)
        .open_or_create()
    )


def _poll_until(timeout, cond, on_timeout):
    start = time.monotonic()
    while not cond():
        sig = stop_requested()
        if sig:
            raise Interrupted(sig)
        if time.monotonic() - start >= timeout:
            raise on_timeout()
        time.sleep(0.001)


class Domain:
    """Our iceoryx2 node in a domain (prefix ``cosim_<domain>_``, root folder)."""

    def __init__(self, domain, root, node_name):
        iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
        self.domain = domain
        try:
            cfg = iox2.config.default()
            cfg.global_cfg.prefix = iox2.FileName.new(f"{sv.DOMAIN_PREFIX}{domain}_")
            cfg.global_cfg.root_path = iox2.Path.new(root)
            cfg.global_cfg.node.cleanup_dead_nodes_on_creation = True
            cfg.global_cfg.node.cleanup_dead_nodes_on_destruction = True
            cfg.global_cfg.service.cleanup_dead_nodes_on_open = True
            self.config = cfg
            self.node = (
                iox2.NodeBuilder.new()
                .name(iox2.NodeName.new(node_name))
                .config(cfg)
                .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
                .create(iox2.ServiceType.Ipc)
            )
        except Exception as e:
            raise TransportError(f"cannot create the iceoryx2 node in domain `{domain}`: {e}") from e
        self._hello = None

    def node_id(self):
        """Our node id as Hello.node_id: [low, high] 64-bit halves."""
        v = self.node.id.value
        return (v & 0xFFFFFFFFFFFFFFFF, v >> 64)

    def handshake(self, me, timeout):
        """Publish our Hello, collect both peers', refuse a mismatch in one
        line. Call after opening every data port. Returns {role: Hello}."""
        name = sv.HELLO
        try:
            service = (
                self.node.service_builder(iox2.ServiceName.new(name))
                .publish_subscribe(Hello)
                .enable_safe_overflow(True)
                .history_size(sv.HELLO_HISTORY)
                .subscriber_max_buffer_size(sv.HELLO_BUFFER)
                .max_publishers(sv.HELLO_MAX_PUBLISHERS)
                .max_subscribers(sv.HELLO_MAX_SUBSCRIBERS)
                .max_nodes(sv.MAX_NODES)
                .open_or_create()
            )
            sub = (
                service.subscriber_builder()
                .buffer_size(sv.HELLO_BUFFER)
                .history_request(sv.HELLO_HISTORY)
                .create()
            )
            pub = service.publisher_builder().create()
        except Exception as e:
            raise _err("ports", name, e) from e
        lo, hi = self.node_id()
        me.node_id[0], me.node_id[1] = lo, hi
        pub.send_copy(me)
        col = HelloCollector(me, self.domain)
        start = time.monotonic()

        def drain(strict):
            while True:
                s = sub.receive()
                if s is None:
                    return
                h = Hello()
                ctypes.memmove(ctypes.addressof(h), s.payload_ptr, ctypes.sizeof(h))
                s.delete()
                if strict:
                    col.add(h)
                else:
                    try:
                        col.add(h)
                    except Exception:
                        pass

        while True:
            pub.update_connections()
            try:
                drain(True)
            except Exception as refusal:
                # Let the peers see our Hello too, so that every process
                # reports the mismatch (not a timeout).
                while not col.heard_all() and time.monotonic() - start < timeout:
                    if stop_requested():
                        break
                    pub.update_connections()
                    drain(False)
                    time.sleep(0.002)
                linger = time.monotonic()
                while time.monotonic() - linger < HELLO_LINGER:
                    pub.update_connections()
                    time.sleep(0.002)
                raise refusal
            peers = col.done()
            if peers is not None:
                break
            sig = stop_requested()
            if sig:
                raise Interrupted(sig)
            if time.monotonic() - start >= timeout:
                raise HandshakeTimeout(col.missing(), self.domain, timeout)
            time.sleep(0.001)
        for p in peers.values():
            check_peer(me, p)
        pub.update_connections()
        # Keep the Hello ports open for the life of the node: a slower peer
        # can still read our Hello.
        self._hello = (service, sub, pub)
        return peers


def wait_for(rx, into, peer, pid, what, k, timeout, wait):
    """Receive the next sample on ``rx`` into ``into``: poll (``yield``:
    sched_yield between polls, ``spin``: busy) or ``block`` on the event;
    raise Timeout, PeerDied or Interrupted as the Rust waiter does."""
    if rx.try_recv(into):
        return
    start = time.monotonic()
    last_liveness = start
    polls = 0
    while True:
        if rx.try_recv(into):
            return
        polls += 1
        blocking = wait == "block"
        if blocking:
            left = timeout - (time.monotonic() - start)
            rx.block(min(max(left, 0.0), BLOCK_SLICE))
        elif wait == "yield":
            os.sched_yield()
        if blocking or polls & 63 == 0:
            sig = stop_requested()
            if sig:
                raise Interrupted(sig)
            now = time.monotonic()
            if now - last_liveness >= LIVENESS_EVERY:
                last_liveness = now
                if not rx.publisher_alive():
                    if rx.try_recv(into):
                        return
                    raise PeerDied(peer, pid, what, k)
            if now - start >= timeout:
                raise Timeout(peer, what, k, timeout)
