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
from typing import Awaitable, Callable

STOP_SIGNALS = (signal.SIGTERM, signal.SIGINT)

log = logging.getLogger(__name__)


def _early_stop(signum, frame) -> None:
    raise KeyboardInterrupt  # before the loop runs (imports, set-up): the same quiet exit


def install_early_handlers() -> None:
    """SIGTERM as quiet as Ctrl-C until ``run_command`` takes over."""
    signal.signal(signal.SIGTERM, _early_stop)


def run_command(main: Callable[[], Awaitable[int]]) -> int:
    """``main()``'s exit code; 0 when a stop signal ended it."""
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

    try:
        return asyncio.run(runner())
    except KeyboardInterrupt:
        return 0
