"""How every command stops: SIGTERM or Ctrl-C ends it within a second, exit 0, no traceback.

``run_command`` runs a command's coroutine in a fresh event loop. The first stop signal
cancels it: its ``finally`` blocks stop child processes, close devices and sessions and
remove what the command put in /dev/shm, each bounded in time. Further signals while it
cleans up are ignored, so a second Ctrl-C cannot leave half of it behind.
"""

from __future__ import annotations

import asyncio
import logging
import signal
import sys
from typing import Awaitable, Callable

STOP_SIGNALS = (signal.SIGTERM, signal.SIGINT)

log = logging.getLogger(__name__)


_stop_requested = False  # a stop signal came before run_command took over


def _early_stop(signum, frame) -> None:
    global _stop_requested
    _stop_requested = True
    raise KeyboardInterrupt  # before the loop runs (imports, set-up): the same quiet exit


def is_stop(exc: BaseException) -> bool:
    """Whether ``exc`` is a stop signal's KeyboardInterrupt, or wraps one.

    Python 3.11 wraps an exception raised in a descriptor's ``__set_name__`` in a RuntimeError:
    a stop that lands while a dataclass is being built (an actor process just spawned, importing
    the messages) comes out as "RuntimeError: Error calling __set_name__", caused by the
    KeyboardInterrupt. It is the same quiet stop.
    """
    seen: set[int] = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ if exc.__cause__ is not None else (
            None if exc.__suppress_context__ else exc.__context__)
    return False


def _quiet_unraisable(unraisable) -> None:
    # a stop that lands in a weakref callback or finaliser (an import's module lock, say) cannot
    # propagate: Python would print "Exception ignored ... KeyboardInterrupt" and go on. It is
    # remembered instead (``_stop_requested``): run_command then returns at once.
    if unraisable.exc_type is not None and issubclass(unraisable.exc_type, KeyboardInterrupt):
        return
    sys.__unraisablehook__(unraisable)


def install_early_handlers() -> None:
    """SIGTERM and Ctrl-C quiet, and never lost, until ``run_command`` takes over."""
    for sig in STOP_SIGNALS:
        signal.signal(sig, _early_stop)
    sys.unraisablehook = _quiet_unraisable


def run_command(main: Callable[[], Awaitable[int]]) -> int:
    """``main()``'s exit code; 0 when a stop signal ended it (or came before it could start)."""
    if _stop_requested:
        return 0
    stopped = False

    async def runner() -> int:
        nonlocal stopped
        task = asyncio.current_task()
        loop = asyncio.get_running_loop()

        def on_signal(signum: int) -> None:
            nonlocal stopped
            if not stopped:
                stopped = True
                log.info("%s: stopping", signal.Signals(signum).name)
                task.cancel()

        for sig in STOP_SIGNALS:
            loop.add_signal_handler(sig, on_signal, sig)
        try:
            return await main()
        except asyncio.CancelledError:
            if stopped:
                return 0
            raise

    before = {sig: signal.getsignal(sig) for sig in STOP_SIGNALS}
    try:
        return asyncio.run(runner())
    except BaseException as exc:
        if is_stop(exc):
            return 0
        raise
    finally:
        # closing the loop puts SIGTERM back to its default, which would kill what is still to be
        # cleaned up after the loop (a command's temporary folder): the handlers of before again
        for sig, handler in before.items():
            if handler is not None:
                signal.signal(sig, handler)
