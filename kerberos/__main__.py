import sys

try:
    from kerberos.cli import main
except BaseException as exc:  # a stop signal while the command loads (an actor process just spawned): quiet
    from kerberos.stack.signals import is_stop

    if not is_stop(exc):
        raise
    sys.exit(0)

sys.exit(main())
