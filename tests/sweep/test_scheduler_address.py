"""Who can reach a sweep's workers: a plain tcp:// scheduler off this machine is warned about;
the local cluster's dashboard listens on 127.0.0.1 only."""
from __future__ import annotations

import pytest

from cosim.sweep.scheduler_address import LOCAL_DASHBOARD, plain_remote


@pytest.mark.parametrize("address", ["tcp://10.1.2.3:8786", "192.168.7.9:8786", "tcp://[2001:db8::1]:8786"])
def test_plain_tcp_off_this_machine_is_warned_about(address):
    line = plain_remote(address)
    assert line is not None and "\n" not in line
    assert "plain tcp://" in line and "trusted network" in line and address in line


@pytest.mark.parametrize("address", ["tcp://127.0.0.1:8786", "localhost:8786", "tcp://[::1]:8786",
                                     "tls://10.1.2.3:8786", "inproc://10.1.2.3/1/2"])
def test_loopback_and_tls_are_not(address):
    assert plain_remote(address) is None


def test_the_local_dashboard_listens_on_loopback_only():
    """The sockets the dashboard's HTTP server bound (dask's default ':0' binds 0.0.0.0)."""
    from dask.distributed import LocalCluster

    with LocalCluster(n_workers=0, processes=False, dashboard_address=LOCAL_DASHBOARD) as cluster:
        bound = [s.getsockname()[0] for s in cluster.scheduler.http_server._sockets.values()]
    assert bound and set(bound) == {"127.0.0.1"}, bound
