"""What a client needs to join a run, from the command line or the
environment (a flag wins over its variable; docs/WIRE.md section 7):

=====================  ==================  ==========================================
flag                   variable            meaning (default)
=====================  ==================  ==========================================
--domain D             COSIM_DOMAIN        the run's domain (``default``)
--iox-root DIR         COSIM_IOX_ROOT      iceoryx2 root folder (/tmp/cosim-iceoryx2-UID/)
--scenario S           COSIM_SCENARIO      built-in name or TOML path (``example2``)
--seed N               COSIM_SEED          seed override
--duration S           COSIM_DURATION      duration override [s]
--noise-scale S        COSIM_NOISE_SCALE   noise-scale override
--switching SPEC       COSIM_SWITCHING     switching override
--mode M               COSIM_MODE          ``realtime`` or ``lockstep`` (``realtime``)
--timeout S            COSIM_TIMEOUT       peer timeout [s] (3)
--fingerprint HEX      COSIM_FINGERPRINT   the scenario fingerprint (else asked of plant-proc)
--wait W               COSIM_WAIT          ``yield`` or ``block`` (lockstep: yield, real time: block)
=====================  ==================  ==========================================

``COSIM_BIN`` names the folder of plant-proc when the fingerprint must be
asked for. ``COSIM_TRACEBACK=1`` prints the traceback of a failing step.
"""

import argparse
import os

from .errors import InputError
from .scenario import parse_fingerprint
from .services import iceoryx2_root

#: (flag, variable, type, default, help)
_JOIN = [
    ("--domain", "COSIM_DOMAIN", str, "default", "the run's domain"),
    ("--iox-root", "COSIM_IOX_ROOT", str, None, "iceoryx2 root folder"),
    ("--scenario", "COSIM_SCENARIO", str, "example2", "built-in name or TOML path"),
    ("--seed", "COSIM_SEED", int, None, "seed override"),
    ("--duration", "COSIM_DURATION", float, None, "duration override [s]"),
    ("--noise-scale", "COSIM_NOISE_SCALE", float, None, "noise-scale override"),
    ("--switching", "COSIM_SWITCHING", str, None, "switching override"),
    ("--mode", "COSIM_MODE", str, "realtime", "realtime or lockstep"),
    ("--timeout", "COSIM_TIMEOUT", float, 3.0, "peer timeout [s]"),
    ("--fingerprint", "COSIM_FINGERPRINT", str, None, "scenario fingerprint, 16 hex digits"),
    ("--wait", "COSIM_WAIT", str, None, "yield or block"),
]


def add_join_arguments(parser):
    """The joining flags (each defaulting to its environment variable)."""
    g = parser.add_argument_group("joining a run (flag, else environment variable)")
    for flag, var, _t, default, text in _JOIN:
        g.add_argument(flag, default=None, help=f"{text} [${var}; default {default}]")
    # Announce this protocol version instead of ours (tests of the refusal).
    g.add_argument("--protocol", type=int, default=None, help=argparse.SUPPRESS)


class JoinOptions:
    """The parsed joining options (flags over variables over defaults)."""

    def __init__(self, ns, environ=None):
        env = os.environ if environ is None else environ
        for flag, var, typ, default, _ in _JOIN:
            attr = flag[2:].replace("-", "_")
            raw = getattr(ns, attr, None)
            where = flag
            if raw is None and env.get(var, "") != "":
                raw, where = env[var], var
            if raw is None:
                value = default
            else:
                try:
                    value = typ(raw)
                except ValueError as e:
                    raise InputError(f"{where}: `{raw}` is not a {typ.__name__}") from e
            setattr(self, attr, value)
            setattr(self, attr + "_from", where)
        self.protocol = getattr(ns, "protocol", None)
        if self.iox_root is None:
            self.iox_root = iceoryx2_root()
        if not self.iox_root.endswith("/"):
            self.iox_root += "/"
        if self.mode == "real-time":
            self.mode = "realtime"
        if self.mode not in ("realtime", "lockstep"):
            raise InputError(f"{self.mode_from}: `{self.mode}` is not a mode (expected lockstep or realtime)")
        d = self.domain
        if not (1 <= len(d) <= 64 and all(c.isascii() and (c.isalnum() or c in "._-") for c in d)):
            raise InputError(f"{self.domain_from}: `{d}` must be 1 to 64 characters of A-Z a-z 0-9 . _ -")
        if not (self.timeout > 0 and self.timeout <= 86400):
            raise InputError(f"{self.timeout_from}: {self.timeout} must be a number of seconds in (0, 86400]")
        if self.wait is None:
            self.wait = "yield" if self.mode == "lockstep" else "block"
        if self.wait not in ("yield", "block", "spin"):
            raise InputError(f"{self.wait_from}: `{self.wait}` is not a wait (expected yield, block or spin)")
        if self.fingerprint is not None:
            self.fingerprint = parse_fingerprint(self.fingerprint, self.fingerprint_from)

    def scenario_args(self):
        """The scenario flags, as the Rust processes take them."""
        a = ["--scenario", self.scenario]
        for flag, attr in (
            ("--seed", "seed"),
            ("--duration", "duration"),
            ("--noise-scale", "noise_scale"),
            ("--switching", "switching"),
        ):
            v = getattr(self, attr)
            if v is not None:
                a += [flag, repr(v) if isinstance(v, float) else str(v)]
        return a
