"""The coach's page in a real browser (Playwright driving Debian's chromium) against a running
realtime match: robot and ball move on it; its stop button stops the keeper, as the match's own
telemetry says (a separate zenoh session with the coach's credentials hears the robot's view);
its start button makes it play again.

Needs ``playwright`` (test extras) and ``/usr/bin/chromium`` (``.ci/run`` installs it).
"""

from __future__ import annotations

import re
import subprocess
import time
import uuid
from pathlib import Path

import pytest

from kerberos.io import credentials
from tests.support.coachclient import KERBEROS, Views, session, start_match, stop, wait_advertised, wait_served
from tests.support.ports import free_port

CHROMIUM = Path("/usr/bin/chromium")
playwright = pytest.importorskip("playwright.sync_api", reason="playwright is in the test extras")
pytestmark = [pytest.mark.timeout(180),
              pytest.mark.skipif(not CHROMIUM.exists(), reason="no /usr/bin/chromium (apt-get install chromium)")]
NUMBERS = re.compile(r"-?\d+\.\d+")


def _numbers(page, testid: str) -> tuple[float, ...]:
    return tuple(float(x) for x in NUMBERS.findall(page.get_by_test_id(testid).inner_text()))


def _watch(page, testids: list[str], seconds: float) -> list[set[tuple[float, ...]]]:
    """Every value the page showed in each of ``testids`` over ``seconds``, read ten times a second."""
    seen, end = [set() for _ in testids], time.monotonic() + seconds
    while time.monotonic() < end:
        for values, testid in zip(seen, testids):
            values.add(_numbers(page, testid))
        page.wait_for_timeout(100)
    return seen


def test_the_page_shows_the_match_and_its_buttons_stop_and_start_the_keeper(tmp_path, runtime):
    robot = f"test_{uuid.uuid4().hex[:8]}"
    match = start_match(tmp_path, robot, shots=40)
    port = free_port()
    coach = telemetry = None
    try:
        advert = wait_advertised(robot)
        coach = subprocess.Popen(KERBEROS + ["coach", "--http", f"127.0.0.1:{port}"], stdout=subprocess.DEVNULL,
                                 stderr=subprocess.PIPE, text=True)
        wait_served(port)
        telemetry = session(advert["endpoints"], "coach", credentials.local_users().password("coach"))
        views = Views(telemetry, robot)
        with playwright.sync_playwright() as p:
            browser = p.chromium.launch(executable_path=str(CHROMIUM),
                                        args=["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"])
            try:
                page = browser.new_page()
                page.goto(f"http://127.0.0.1:{port}/")
                page.get_by_test_id(f"robot-{robot}").wait_for(timeout=20_000)

                # the match plays on the page: the keeper and the ball move
                assert page.get_by_test_id("game").inner_text().startswith("playing")
                balls, poses = _watch(page, [f"ball-{robot}", f"pose-{robot}"], 10.0)
                assert len(balls) > 3, balls  # shots come: the ball is seen in different places
                assert len(poses) > 1, poses  # the keeper moves to meet them

                # stop: on the page and in the robot's own telemetry, wheels at zero and no kicks
                page.click("#btn-stop")
                page.wait_for_function("document.getElementById('game').textContent.startsWith('stopped')",
                                       timeout=10_000)
                page.wait_for_function(f"document.querySelector('[data-testid=wheels-{robot}]')"
                                       f".textContent === '0.00 0.00'", timeout=10_000)
                stopped = views.wait(lambda v: v.phase == "stopped" and v.left_mps == v.right_mps == 0.0)
                time.sleep(2.0)
                held = views.wait(lambda v: v.seq > stopped.seq + 25)  # a second of views later
                assert held.phase == "stopped" and held.left_mps == held.right_mps == 0.0
                assert held.kicks_fired == stopped.kicks_fired
                assert _watch(page, [f"wheels-{robot}"], 1.0) == [{(0.0, 0.0)}]

                # start: it plays again
                page.click("#btn-start")
                page.wait_for_function("document.getElementById('game').textContent.startsWith('playing')",
                                       timeout=10_000)
                views.wait(lambda v: v.phase == "playing" and (v.left_mps, v.right_mps) != (0.0, 0.0),
                           timeout_s=30.0)
                assert len(_watch(page, [f"pose-{robot}"], 4.0)[0]) > 1  # the keeper moves again
            finally:
                browser.close()
    finally:
        if telemetry is not None:
            telemetry.close()
        stop(*(p for p in (coach, match) if p is not None))
    assert "Traceback" not in (coach.stderr.read() if coach else "")
