"""cosim_client: bring your own controller into the wanli-cosim ring.

A controller is a subclass of :class:`Controller` with a ``step(sample)``
that returns v_k (or an :class:`Output` with the diagnostics); ::

    import sys
    from cosim_client import Controller, run

    class Zero(Controller):
        def step(self, s):
            return 0.0

    sys.exit(run(Zero))

The package joins the run's iceoryx2 domain in the controller role (in
place of ctrl-proc), shakes hands with plant-proc and hysteresis-proc, and
runs the stage loop of the Rust processes (docs/WIRE.md). The layout of
every sample is checked at import.
"""

from .runner import run
from .scenario import Reference, Scenario
from .stage import Controller, Output, Sample

__all__ = ["Controller", "Output", "Reference", "Sample", "Scenario", "run"]
