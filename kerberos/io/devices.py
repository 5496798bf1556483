"""What can go wrong with a device, for the runner that owns the ports.

* :class:`DeviceMissing` - the device is not there (not plugged in, no such path, a board
  that does not answer PING). The runner waits for it, retrying with back-off, and says so
  in the actor's health; the other actors run on.
* :class:`DeviceLost` - a device that was open stopped working (unplugged, driver gone,
  a board that stopped answering). The runner closes the port and reopens it.

Both name the device (``device``: its spec or path) in their message.
"""

from __future__ import annotations


class DeviceError(Exception):
    def __init__(self, device: str, why: str) -> None:
        super().__init__(f"{device}: {why}")
        self.device, self.why = device, why


class DeviceMissing(DeviceError):
    """The device cannot be opened now; it may appear later."""


class DeviceLost(DeviceError):
    """An open device stopped working."""
