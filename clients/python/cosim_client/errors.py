"""Everything that can end a client's part in a run, as exceptions whose
``str`` is one line naming the peer involved (the wording of
shared-types/src/runtime/error.rs), with the fault role and the END flags
that tell the peers about it, and the exit codes the Rust processes use.
"""

from .services import Role
from .wire import Flags

#: Exit codes (README "Exit codes"): 0 ok, 1 failure, 2 usage, 130 interrupted.
EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130


class CosimError(Exception):
    """A one-line failure. ``fault`` is the role at fault (None: us)."""

    fault = None
    interrupted = False

    def abort_flags(self, me):
        """END|ABORT (|INTERRUPTED) with the fault role bits, as Rust's."""
        fl = Flags.END | Flags.ABORT
        if self.interrupted:
            fl |= Flags.INTERRUPTED
        return Flags.with_fault(fl, self.fault or me)

    def exit_code(self):
        return EXIT_INTERRUPTED if self.interrupted else EXIT_FAILURE


class InputError(CosimError):
    """A bad flag, environment variable or scenario."""


class TransportError(CosimError):
    """iceoryx2 refused to open, send or receive."""


class Interrupted(CosimError):
    """SIGINT or SIGTERM."""

    interrupted = True

    def __init__(self, sig):
        super().__init__(f"interrupted by signal {sig}")
        self.sig = sig


class ProtocolMismatch(CosimError):
    def __init__(self, me, peer, ours, theirs):
        super().__init__(
            f"protocol mismatch: {peer.process_name} speaks protocol v{theirs}, "
            f"{me.process_name} speaks v{ours}; rebuild all three from the same source"
        )


class ScenarioMismatch(CosimError):
    def __init__(self, me, peer, ours, theirs):
        super().__init__(
            f"scenario mismatch: {peer.process_name} runs `{theirs.scenario_name()}` "
            f"seed {theirs.seed} ({theirs.steps} steps, fingerprint {theirs.fingerprint:016x}) "
            f"but {me.process_name} runs `{ours.scenario_name()}` seed {ours.seed} "
            f"({ours.steps} steps, fingerprint {ours.fingerprint:016x}); start all three "
            "with the same --scenario/--seed/--duration/--noise-scale/--switching"
        )


class DomainBusy(CosimError):
    def __init__(self, domain, role, pid):
        super().__init__(
            f"domain `{domain}` is in use: another {role.process_name} is already "
            f"running in it (pid {pid}); pick another --domain or stop that run"
        )


class HandshakeTimeout(CosimError):
    def __init__(self, missing, domain, timeout):
        super().__init__(
            f"timed out after {timeout:g} s waiting for {missing} to join domain "
            f"`{domain}` (is it running? start all three, e.g. with scripts/launch.sh)"
        )


class ConnectTimeout(CosimError):
    def __init__(self, peer, service, timeout):
        super().__init__(
            f"timed out after {timeout:g} s waiting for {peer.process_name} to "
            f"connect to `{service}`"
        )
        self.fault = peer


class Timeout(CosimError):
    def __init__(self, peer, what, k, timeout):
        super().__init__(
            f"no {what} of step {k} from {peer.process_name} within {timeout:g} s "
            "(peer hung or stopped answering)"
        )
        self.fault = peer


class PeerDied(CosimError):
    def __init__(self, peer, pid, what, k):
        super().__init__(f"{peer.process_name} (pid {pid}) died before sending its {what} of step {k}")
        self.fault = peer


class PeerAborted(CosimError):
    def __init__(self, peer, k, flags):
        self.interrupted = bool(flags & Flags.INTERRUPTED)
        f = Flags.fault(flags)
        origin = Role(f) if f in (1, 2, 3) else None
        text = f"{peer.process_name} aborted the run at step {k}"
        if self.interrupted:
            text += " (interrupted)"
        if origin is not None and origin != peer:
            text += f": {origin.process_name} failed"
        super().__init__(text)
        self.fault = origin or peer


class Sequence(CosimError):
    def __init__(self, peer, what, expected, got):
        super().__init__(
            f"protocol error: expected {what} of step {expected} from "
            f"{peer.process_name}, got step {got}"
        )
        self.fault = peer


class StepFailed(CosimError):
    """The user's ``step`` raised or returned something unusable."""
