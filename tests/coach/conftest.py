import pytest


@pytest.fixture
def runtime(tmp_path, monkeypatch):
    """A runtime directory of the test's own: its local users and matches meet no other run's."""
    d = tmp_path / "run"
    monkeypatch.setenv("KERBEROS_RUNTIME_DIR", str(d))
    return d
