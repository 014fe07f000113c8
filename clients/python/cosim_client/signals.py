"""SIGINT/SIGTERM: handlers that only record the signal (iceoryx2's own are
disabled on our node); the loop looks at the flag before every sample and
between the slices of a wait, and ends the run as an interrupt (exit 130).
"""

import signal

_stop = 0


def _on_signal(sig, _frame):
    global _stop
    _stop = sig


def install():
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, _on_signal)


def stop_requested():
    """The signal that asked us to stop, or 0."""
    return _stop


def request_stop(sig):
    """As if ``sig`` had come (tests)."""
    global _stop
    _stop = sig


def clear():
    """Forget a stop request (tests)."""
    global _stop
    _stop = 0
