"""Fixtures for io tests."""

import pytest

from tests.support.notify import FakeNotifySocket


@pytest.fixture
def fake_notify(tmp_path):
    """A FakeNotifySocket bound in tmp_path; pass ``fake_notify.environ(...)`` to the daemon."""
    with FakeNotifySocket(tmp_path) as fake:
        yield fake
