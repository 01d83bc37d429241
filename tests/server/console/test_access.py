"""Who may reach a page: never off loopback without credentials; a gate where there are some."""

import pytest

from houston.core.errors import HoustonError
from houston.server.console.access import Access, is_loopback_host, needs_gate
from houston.server.console.credentials import Credentials


@pytest.mark.parametrize("host", ["127.0.0.1", "localhost", "::1"])
def test_loopback_is_open_unless_given_credentials(host):
    assert is_loopback_host(host)
    assert not needs_gate(host, None) and not needs_gate(host, Access())
    assert needs_gate(host, Access(Credentials.generate()))


@pytest.mark.parametrize("host", ["127.0.0.2", "0.0.0.0", "192.168.1.20", "robot-pc", "::"])
def test_off_loopback_without_credentials_is_refused(host):
    with pytest.raises(HoustonError, match=f"refusing to serve on {host} without sign-in"):
        needs_gate(host, None)
    assert needs_gate(host, Access(Credentials.generate()))
