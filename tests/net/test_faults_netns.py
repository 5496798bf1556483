"""The coach's link hurt by the kernel: robot and coach in two network namespaces, nftables
dropping packets in each namespace's input hook. One realtime match serves every scenario,
in order; the last checks the robot's control loop over the whole match.

Needs root and nftables (``.ci/run`` installs them); skipped with the reason otherwise.
"""

from __future__ import annotations

import pytest

# The tests of every link, run on this one in this order (the last one looks back over them all).
from tests.net.scenarios import test_loss_30_percent_both_ways  # noqa: F401, I001
from tests.net.scenarios import test_blackout_10_s  # noqa: F401
from tests.net.scenarios import test_loss_in_one_direction  # noqa: F401
from tests.net.scenarios import test_coach_started_during_loss  # noqa: F401
from tests.net.scenarios import test_control_loop_never_waits_on_the_link  # noqa: F401
from tests.net.harness import Match, NamespaceLink
from tests.support import netns

pytestmark = pytest.mark.timeout(400)


@pytest.fixture(scope="module")
def match(tmp_path_factory):
    why = netns.unavailable()
    if why:
        pytest.skip(why)
    with netns.TwoHosts() as hosts, Match.playing(NamespaceLink(hosts), tmp_path_factory.mktemp("netns")) as m:
        yield m
