"""A client process from start to exit: flags and environment, the
scenario and its fingerprint, the controller, the iceoryx2 ports, the
handshake, the connection checks, the stage loop, and one exit code
(0 done, 1 failed, 2 bad usage, 130 interrupted), every failure one line
on stderr.
"""

import argparse
import os
import sys

from . import signals
from .errors import CosimError, InputError
from .handshake import hello_for
from .options import JoinOptions, add_join_arguments
from .scenario import Scenario, fetch_fingerprint
from .services import CONTROL, PLANT_STATE, Role
from .stage import run_loop
from .wire import ControlSample, PlantSample


def run(controller_cls, argv=None, prog=None):
    """Run ``controller_cls`` (a :class:`cosim_client.Controller`) in the
    controller role of a run; returns the exit code."""
    prog = prog or os.path.basename(sys.argv[0]) or "cosim-client"
    parser = argparse.ArgumentParser(
        prog=prog,
        description=(controller_cls.__doc__ or "").strip().split("\n")[0] or None,
    )
    add_join_arguments(parser)
    controller_cls.add_arguments(parser)
    ns = parser.parse_args(argv)
    try:
        return _run(controller_cls, ns, prog)
    except CosimError as e:
        print(f"{prog}: {e}", file=sys.stderr)
        return e.exit_code()


def _run(controller_cls, ns, prog):
    opts = JoinOptions(ns)
    signals.install()
    scenario = Scenario.load(opts.scenario, opts.seed, opts.duration)
    fp = opts.fingerprint
    if fp is None:
        fp = fetch_fingerprint(opts.scenario_args())
    try:
        controller = controller_cls(scenario, ns)
    except CosimError:
        raise
    except (ValueError, KeyError, TypeError) as e:
        raise InputError(f"cannot build the controller: {type(e).__name__}: {e}") from e
    # iceoryx2 is imported only here, so the rest of the package (and its
    # tests) works without the wheel.
    from .transport import Domain, Rx, Tx, wait_for

    hello = hello_for(Role.CTRL, scenario, fp, opts.protocol)
    dom = Domain(opts.domain, opts.iox_root, "cosim-py-ctrl")
    rx = Rx(dom.node, dom.config, PLANT_STATE, PlantSample, opts.mode, Role.CTRL, opts.wait == "block")
    tx = Tx(dom.node, CONTROL, ControlSample, opts.mode)
    peers = dom.handshake(hello, opts.timeout)
    plant = peers[Role.PLANT]
    rx.publisher_node = int(plant.node_id[0]) | (int(plant.node_id[1]) << 64)
    tx.wait_connected(opts.timeout)
    rx.wait_connected(opts.timeout)
    pid = plant.pid
    timeout, wait = opts.timeout, opts.wait

    def recv(into, k):
        wait_for(rx, into, Role.PLANT, pid, "PlantSample", k, timeout, wait)

    rep = run_loop(recv, tx.send, controller, scenario.order, opts.mode)
    if opts.mode == "realtime" and rep.skipped:
        print(f"{prog}: {rep.skipped} plant samples skipped (overwritten before read)", file=sys.stderr)
    return 0
