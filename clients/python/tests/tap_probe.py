"""A read-only tap for the tests of the spare subscriber slot
(tests/tests/it/python_tap.rs): it joins a domain, subscribes to the three
data services with the settings of docs/WIRE.md section 6, prints
``ready``, then either reads every sample it can (``--read``) or never
reads (``--hold``: a full buffer that must not hold up the ring) until
SIGTERM, and prints how many samples of each service it saw.

    python tap_probe.py --domain D --mode lockstep --read
"""

import argparse
import ctypes
import os
import signal
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from cosim_client import services as sv  # noqa: E402
from cosim_client.transport import Domain, _data_service  # noqa: E402
from cosim_client.wire import ActuatorSample, ControlSample, PlantSample  # noqa: E402

stop = False


def on_term(_sig, _frame):
    global stop
    stop = True


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--domain", required=True)
    p.add_argument("--mode", default="realtime")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--read", action="store_true")
    g.add_argument("--hold", action="store_true")
    a = p.parse_args()
    signal.signal(signal.SIGTERM, on_term)
    signal.signal(signal.SIGINT, on_term)
    dom = Domain(a.domain, sv.iceoryx2_root(), "cosim-tap-probe")
    subs = []
    for name, t in ((sv.PLANT_STATE, PlantSample), (sv.CONTROL, ControlSample), (sv.ACTUATOR, ActuatorSample)):
        service = _data_service(dom.node, name, t, a.mode)
        sub = service.subscriber_builder().buffer_size(sv.service_buffer(a.mode)).create()
        subs.append((name, t(), sub, service))
    print("ready", flush=True)
    counts = [0, 0, 0]
    while not stop:
        if a.read:
            for i, (_name, into, sub, _svc) in enumerate(subs):
                while True:
                    s = sub.receive()
                    if s is None:
                        break
                    ctypes.memmove(ctypes.addressof(into), s.payload_ptr, ctypes.sizeof(into))
                    s.delete()
                    counts[i] += 1
        time.sleep(0.0005)
    print(" ".join(f"{n}={c}" for (n, *_), c in zip(subs, counts)), flush=True)


if __name__ == "__main__":
    main()
