"""The same fault scenarios through a userspace relay (``tests/support/faultproxy.py``) on
loopback: where network namespaces cannot be made, this is what still runs. The relay drops
UDP datagrams and stalls TCP as a lost segment would; the robot and coach are unchanged.
"""

from __future__ import annotations

import pytest

# The tests of every link, run on this one in this order (the last one looks back over them all).
from tests.net.scenarios import test_loss_30_percent_both_ways  # noqa: F401, I001
from tests.net.scenarios import test_blackout_10_s  # noqa: F401
from tests.net.scenarios import test_loss_in_one_direction  # noqa: F401
from tests.net.scenarios import test_coach_started_during_loss  # noqa: F401
from tests.net.scenarios import test_control_loop_never_waits_on_the_link  # noqa: F401
from tests.net.harness import Match, ProxyLink
from tests.support.faultproxy import FaultProxy
from tests.support.ports import free_port

pytestmark = pytest.mark.timeout(400)


@pytest.fixture(scope="module")
def match(tmp_path_factory):
    with FaultProxy(listen_port=free_port(), target_port=free_port()) as proxy:
        with Match.playing(ProxyLink(proxy), tmp_path_factory.mktemp("proxy")) as m:
            yield m
        print(f"proxy: dropped {proxy.dropped}")
