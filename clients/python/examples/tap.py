"""Watch a running run from Python, as ``cosim top`` does from Rust: once a
second, the last t, sigma, x, v and u. Read-only: it takes the spare
subscriber slot of each data service (docs/WIRE.md section 6) and never
publishes, so the run does not see it. Ctrl-C to leave.

    .venv/bin/python clients/python/examples/tap.py --domain D [--mode lockstep]
"""

import argparse
import ctypes
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from cosim_client import services as sv  # noqa: E402
from cosim_client.transport import Domain, _data_service  # noqa: E402
from cosim_client.wire import ActuatorSample, ControlSample, PlantSample  # noqa: E402


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--domain", required=True)
    p.add_argument("--mode", default="realtime", choices=["realtime", "lockstep"])
    a = p.parse_args()
    dom = Domain(a.domain, sv.iceoryx2_root(), "cosim-py-tap")
    subs = []
    for name, t in ((sv.PLANT_STATE, PlantSample), (sv.CONTROL, ControlSample), (sv.ACTUATOR, ActuatorSample)):
        service = _data_service(dom.node, name, t, a.mode)
        subs.append((t(), service.subscriber_builder().buffer_size(sv.service_buffer(a.mode)).create(), service))
    x, c, u = (s[0] for s in subs)
    try:
        while True:
            time.sleep(1.0)
            for into, sub, _service in subs:
                while (s := sub.receive()) is not None:
                    ctypes.memmove(ctypes.addressof(into), s.payload_ptr, ctypes.sizeof(into))
                    s.delete()
            n = x.header.n
            print(f"t {x.header.t:.3f} s  sigma {x.sigma}  x {list(x.x[:n])}  v {c.v:+.4f}  u {u.u:+.4f}", flush=True)
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    main()
