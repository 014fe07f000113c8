"""A client whose ControlSample is 8 bytes longer than the contract's
(same type name): iceoryx2 must refuse it, and the run with it
(tests/tests/it/python_launch.rs). Otherwise examples/pid.py.
"""

import ctypes
import os
import sys

here = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(here, ".."))
sys.path.insert(0, os.path.join(here, "..", "examples"))

from cosim_client import run, runner, wire  # noqa: E402
from pid import PID  # noqa: E402


class LongerControlSample(wire.ControlSample):
    _fields_ = [("extra", ctypes.c_double)]


runner.ControlSample = LongerControlSample

if __name__ == "__main__":
    sys.exit(run(PID))
