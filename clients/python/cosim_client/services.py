"""Service names, roles, the protocol version and the iceoryx2 settings of
every service (docs/WIRE.md sections 1, 3 and 6; shared-types/src/services.rs
and shared-types/src/runtime/transport/iox.rs).

A process that opens a service with other settings than the one that
created it is refused by iceoryx2, so these numbers are part of the
contract.
"""

import enum
import os

#: Version of the wire protocol (layouts and message order).
PROTOCOL_VERSION = 3

HELLO = "cosim/v1/hello"
PLANT_STATE = "cosim/v3/plant/state"
CONTROL = "cosim/v3/ctrl/control"
ACTUATOR = "cosim/v3/act/output"
#: Each data service's event service: "<service>/event".
EVENT_SUFFIX = "/event"

#: iceoryx2 file-name prefix of a domain: ``cosim_<domain>_``.
DOMAIN_PREFIX = "cosim_"


def iceoryx2_root():
    """The per-user iceoryx2 root folder, ``/tmp/cosim-iceoryx2-<uid>/``."""
    return f"/tmp/cosim-iceoryx2-{os.getuid()}/"


class Role(enum.IntEnum):
    """The three roles; the value is the wire value (Hello.role, fault bits)."""

    PLANT = 1
    CTRL = 2
    ACTUATOR = 3

    @property
    def process_name(self):
        return {1: "plant-proc", 2: "ctrl-proc", 3: "hysteresis-proc"}[int(self)]

    def peers(self):
        """The other two roles, in ring order."""
        return [r for r in Role if r != self]


#: (service, publisher, subscribers) of the three data links.
LINKS = {
    PLANT_STATE: (Role.PLANT, (Role.CTRL,)),
    CONTROL: (Role.CTRL, (Role.ACTUATOR, Role.PLANT)),
    ACTUATOR: (Role.ACTUATOR, (Role.PLANT,)),
}

#: Subscriber slots beyond the ring's own, per data service (a tap).
SPARE_SUBSCRIBERS = 1
#: max_nodes of every service.
MAX_NODES = 8
#: Lockstep: subscriber buffer of every data service (one in flight + END).
LOCKSTEP_BUFFER = 2
#: Real time: a peer's subscriber buffer.
RT_BUFFER = 4
#: Real time: the plant's subscriber buffer (also the service's maximum).
RT_BUFFER_PLANT = 64
#: The Hello service: history, buffer, publishers, subscribers.
HELLO_HISTORY = 1
HELLO_BUFFER = 4
HELLO_MAX_PUBLISHERS = 4
HELLO_MAX_SUBSCRIBERS = 4


def max_subscribers(service):
    """max_subscribers of a data service: its ring subscribers plus the spare."""
    return len(LINKS[service][1]) + SPARE_SUBSCRIBERS


def service_buffer(mode):
    """subscriber_max_buffer_size of the data services in ``mode``."""
    return LOCKSTEP_BUFFER if mode == "lockstep" else RT_BUFFER_PLANT


def buffer_size(mode, role):
    """The subscriber buffer ``role`` asks for in ``mode``."""
    if mode == "lockstep":
        return LOCKSTEP_BUFFER
    return RT_BUFFER_PLANT if role == Role.PLANT else RT_BUFFER
