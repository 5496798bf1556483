"""A stop signal before a command's loop runs is never lost and never printed (kerberos/stack/signals.py)."""

import os
import subprocess
import sys
import textwrap

# A SIGTERM that lands in a finaliser (CI caught one in an import's module-lock callback in
# an actor process a match was stopping): Python cannot raise it there, prints "Exception
# ignored ... KeyboardInterrupt" and goes on, so the stop was both printed and lost.
PROGRAM = textwrap.dedent("""
    import asyncio, os, signal, sys
    from kerberos.stack.signals import install_early_handlers, run_command

    install_early_handlers()

    class Finalised:
        def __del__(self):
            os.kill(os.getpid(), signal.SIGTERM)  # its handler runs inside this finaliser

    f = Finalised()
    del f

    async def main():
        await asyncio.sleep(30)
        return 5

    sys.exit(run_command(main))
""")


def test_a_stop_that_lands_in_a_finaliser_still_stops_the_command_quietly():
    p = subprocess.run([sys.executable, "-c", PROGRAM], capture_output=True, text=True, timeout=20)
    assert (p.returncode, p.stderr) == (0, "")


AFTER_THE_LOOP = textwrap.dedent("""
    import os, signal, sys, tempfile
    from kerberos.stack.signals import install_early_handlers, run_command

    async def main():
        return 0

    install_early_handlers()
    with tempfile.TemporaryDirectory(prefix="kerberos-test-after-loop-") as tmp:
        print(tmp, flush=True)
        run_command(main)
        try:  # a stop while the command cleans up after its loop
            os.kill(os.getpid(), signal.SIGTERM)
            signal.pause()
        except KeyboardInterrupt:
            pass
    sys.exit(0)
""")


def test_a_stop_after_the_loop_lets_the_command_clean_up():
    # asyncio's loop, closing, sets SIGTERM back to its default: the process died there, its
    # temporary folder left behind
    p = subprocess.run([sys.executable, "-c", AFTER_THE_LOOP], capture_output=True, text=True, timeout=20)
    tmp = p.stdout.strip()
    assert (p.returncode, p.stderr) == (0, "") and tmp and not os.path.exists(tmp)


def test_a_stop_is_known_bare_or_wrapped_and_nothing_else_is_taken_for_one():
    from kerberos.stack.signals import is_stop

    def raised(fn):
        try:
            fn()
        except BaseException as exc:  # noqa: BLE001 - the exception is the result
            return exc

    def wrapped():  # as Python 3.11 wraps what a __set_name__ raises
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as ki:
            raise RuntimeError("Error calling __set_name__") from ki

    def cleanup_error_during_stop():
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt:
            raise SystemExit(2) from None  # the stop is suppressed: a real exit of its own

    assert is_stop(KeyboardInterrupt())
    assert is_stop(raised(wrapped))
    assert not is_stop(RuntimeError("a genuine error"))
    assert not is_stop(raised(cleanup_error_during_stop))
    assert not is_stop(SystemExit(0))
