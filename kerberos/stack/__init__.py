"""The composition root: which actors make the stack, how they run, and the daemon.

Above ``kerberos.actors`` and ``kerberos.io``: the registry of actors, the generic runner
and its supervisor (``runtime``), the ports it opens for the actors (``ports``), launching
in one process or one process per actor (``launch``), the robot daemon and its systemd
watchdog (``daemon``, ``monitor``), the traffic watcher (``watch``) and how every command
stops on a signal (``signals``). Nothing below imports this package.
"""
