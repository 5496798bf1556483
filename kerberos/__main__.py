import sys

try:
    from kerberos.cli import main
except KeyboardInterrupt:  # a stop signal while the command loads (an actor process just spawned): quiet
    sys.exit(0)

sys.exit(main())
