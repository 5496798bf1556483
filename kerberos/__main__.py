import sys

from kerberos.cli import main

sys.exit(main())
