"""A blocking wait shorter than a microsecond returns at once: iceoryx2
0.10's listener takes whole microseconds and 0 means no timeout, so
without the guard a client whose publisher died would hang in it."""

import os
import threading
import unittest

from cosim_client import services as sv
from cosim_client.services import Role
from cosim_client.transport import Domain, Rx
from cosim_client.wire import ActuatorSample


class SubMicrosecondBlock(unittest.TestCase):
    def test_returns_without_a_publisher(self):
        dom = Domain(f"t-pyblock-{os.getpid()}", sv.iceoryx2_root(), "cosim-test-block")
        rx = Rx(dom.node, dom.config, sv.ACTUATOR, ActuatorSample, "realtime", Role.PLANT, True)
        done = threading.Event()

        def waits():
            for s in (0.0, 1e-9, 0.9e-6, -1.0):
                rx.block(s)
            rx.block(50e-6)
            done.set()

        t = threading.Thread(target=waits, daemon=True)
        t.start()
        self.assertTrue(done.wait(30.0), "block(< 1 us) did not return")
        del rx, dom
        prefix = f"{sv.DOMAIN_PREFIX}t-pyblock-{os.getpid()}_"
        for d in ("/dev/shm", sv.iceoryx2_root()):
            for name in os.listdir(d) if os.path.isdir(d) else ():
                if name.startswith(prefix):
                    os.remove(os.path.join(d, name))


if __name__ == "__main__":
    unittest.main()
