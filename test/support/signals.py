"""Signal helpers for tests that interrupt a child process."""
from __future__ import annotations

import signal


def default_sigint() -> None:
    """In a child before exec: SIGINT back to its default action. A test runner started in
    the background by a shell (``make test &``, nohup, a soak script) ignores SIGINT, and an
    ignored signal stays ignored across exec, so Python would install no KeyboardInterrupt
    handler and the child would run to the end (seen as exit 0 instead of 130)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
