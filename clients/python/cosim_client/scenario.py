"""The scenario as a client sees it: the TOML file (a built-in name resolves
to the repository's ``scenarios/NAME.toml``), the overrides that change what
a client needs (seed, duration), the defaults of the fields a controller
reads, the reference y_d, and the fingerprint the handshake compares.

The fingerprint is not computed here: the supervisor hands it over
(``COSIM_FINGERPRINT``), or ``plant-proc --print-fingerprint`` with the same
scenario flags prints it (docs/WIRE.md section 4). Validation is the Rust
side's; a scenario the Rust side refuses never gets past the handshake.
"""

import math
import os
import shutil
import subprocess
import tomllib

from . import libm
from .errors import InputError

#: The repository's root (this file is clients/python/cosim_client/scenario.py).
REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))
BUILTIN_DIR = os.path.join(REPO, "scenarios")

_CONTROLLER_DEFAULTS = {
    "iota0": 0.0,
    "x0_next": [],
    "v0": 0.0,
    "centres": [-1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5],
    "width": 2.0,
    "substeps": 1,
}


def resolve(name_or_path):
    """The file of a built-in name, or the path as given."""
    builtin = os.path.join(BUILTIN_DIR, name_or_path + ".toml")
    if os.sep not in name_or_path and os.path.isfile(builtin):
        return builtin
    return name_or_path


class Reference:
    """y_d(t) = offset + sum_j amp_j sin(freq_j t + phase_j), with the
    arithmetic of ctrl-proc/src/reference.rs (terms in file order,
    omega^j by repeated multiplication) and its sin/cos (the libm crate's,
    ported in cosim_client.libm)."""

    def __init__(self, spec):
        self.offset = float(spec.get("offset", 0.0))
        self.terms = [
            (float(t["amp"]), float(t["freq"]), float(t.get("phase", 0.0)))
            for t in spec.get("terms", [])
        ]

    def derivatives(self, t, count):
        """[y_d(t), y_d'(t), ..., y_d^(count-1)(t)]."""
        out = [self.offset] + [0.0] * (count - 1)
        for amp, freq, phase in self.terms:
            arg = freq * t + phase
            s = libm.sin(arg)
            c = libm.cos(arg)
            cycle = (s, c, -s, -c)
            wj = 1.0
            for j in range(count):
                out[j] += amp * wj * cycle[j & 3]
                wj *= freq
        return out

    def value(self, t):
        """y_d(t)."""
        return self.derivatives(t, 1)[0]


class Scenario:
    """The parts of a scenario a client reads; ``raw`` is the whole TOML."""

    def __init__(self, raw, source, seed=None, duration=None):
        try:
            self.raw = raw
            self.source = source
            self.name = str(raw["name"])
            sim = raw["sim"]
            self.dt = float(sim["dt"])
            self.duration = float(sim["duration"] if duration is None else duration)
            self.seed = int(sim.get("seed", 1) if seed is None else seed)
            self.order = len(raw["plant"]["x0"])
            ctrl = dict(_CONTROLLER_DEFAULTS)
            ctrl.update(raw["controller"])
            self.controller = ctrl
            self.reference = Reference(raw.get("reference", {}))
        except (KeyError, TypeError, ValueError) as e:
            raise InputError(f"scenario {source}: missing or malformed field {e}") from e

    @property
    def steps(self):
        """K = round(duration / dt) (half away from zero, as Rust's round)."""
        return int(math.floor(self.duration / self.dt + 0.5))

    @classmethod
    def load(cls, name_or_path, seed=None, duration=None):
        path = resolve(name_or_path)
        try:
            with open(path, "rb") as f:
                raw = tomllib.load(f)
        except OSError as e:
            raise InputError(f"cannot read scenario {name_or_path}: {e.strerror}") from e
        except tomllib.TOMLDecodeError as e:
            raise InputError(f"scenario {name_or_path}: {e}") from e
        return cls(raw, name_or_path, seed, duration)


def parse_fingerprint(text, where):
    """16 hex digits (an optional 0x) -> int."""
    t = text.strip().lower()
    if t.startswith("0x"):
        t = t[2:]
    if not (1 <= len(t) <= 16) or any(c not in "0123456789abcdef" for c in t):
        raise InputError(f"{where}: `{text.strip()}` is not a fingerprint (16 hex digits)")
    return int(t, 16)


def plant_proc():
    """The plant-proc executable: $COSIM_BIN/plant-proc, PATH, target/release."""
    d = os.environ.get("COSIM_BIN")
    if d:
        return os.path.join(d, "plant-proc")
    found = shutil.which("plant-proc")
    if found:
        return found
    target = os.environ.get("CARGO_TARGET_DIR", os.path.join(REPO, "target"))
    return os.path.join(target, "release", "plant-proc")


def fetch_fingerprint(scenario_args):
    """Ask ``plant-proc --print-fingerprint`` for the fingerprint of the
    effective scenario of ``scenario_args`` (the scenario flags)."""
    exe = plant_proc()
    try:
        r = subprocess.run(
            [exe, "--print-fingerprint", *scenario_args],
            capture_output=True,
            text=True,
            timeout=30,
        )
    except subprocess.TimeoutExpired as e:
        raise InputError(f"{exe} --print-fingerprint did not answer within 30 s") from e
    except OSError as e:
        raise InputError(
            f"no fingerprint given (--fingerprint or COSIM_FINGERPRINT) and {exe} "
            f"cannot print it: {e.strerror}"
        ) from e
    if r.returncode != 0:
        msg = (r.stderr.strip().splitlines() or ["(no message)"])[-1]
        raise InputError(f"{exe} --print-fingerprint failed: {msg}")
    return parse_fingerprint(r.stdout, f"{exe} --print-fingerprint")
