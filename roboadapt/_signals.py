"""SIGTERM (and SIGHUP) as an exception, so that ``finally`` blocks remove partial output.

By default SIGTERM ends a Python process at once, without running ``finally`` blocks or
context managers; a command killed that way leaves its temporary files behind.  Inside
:func:`cleanup_on_signals` the signal raises :class:`Terminated` instead (SIGINT already
raises ``KeyboardInterrupt``).  Only the main thread can install handlers; elsewhere the
context does nothing.  The CPython handler runs when the main thread next executes Python
code, so a signal that arrives during a long C call (a CasADi code generation) takes effect
when that call returns.
"""
from __future__ import annotations

import signal
import threading
from contextlib import contextmanager


class Terminated(BaseException):
    """SIGTERM or SIGHUP arrived (raised by the handler so that cleanup runs); exit 128 + signum."""

    def __init__(self, signum: int = signal.SIGTERM):
        super().__init__(signum)
        self.signum = int(signum)

    def __reduce__(self):
        return (type(self), (self.signum,))


@contextmanager
def cleanup_on_signals():
    """While active, SIGTERM and SIGHUP raise :class:`Terminated`; the previous handlers are
    restored on exit (nested uses compose)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        raise Terminated(signum)

    saved = {}
    for name in ("SIGTERM", "SIGHUP"):
        sig = getattr(signal, name, None)
        if sig is None:
            continue
        try:
            saved[sig] = signal.signal(sig, handler)
        except (ValueError, OSError):
            pass
    try:
        yield
    finally:
        for sig, old in saved.items():
            signal.signal(sig, old)
