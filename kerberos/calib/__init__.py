"""Calibration commands: stereo rig from chessboard pairs, colour tables and the ball classifier
from labelled images. They read files through ``kerberos.io.datasets`` and compute with
``kerberos.world.vision``; ``kerberos calibrate ...`` is their CLI."""
