"""Shared fixtures for the integration tests: an isolated ROS 2 environment per test.

Every test that starts ROS processes gets its own ROS_DOMAIN_ID, held exclusively for the lifetime
of the test (uvms_bringup.domain), so parallel pytest runs on one machine never share a domain, and
localhost-only discovery, so nothing crosses to other machines.
"""

import pytest

from uvms_bringup.domain import exclusive_domain, isolated_env


@pytest.fixture
def ros_domain():
    """Yield an exclusively held ROS_DOMAIN_ID (int)."""
    with exclusive_domain() as domain:
        yield domain


@pytest.fixture
def ros_env(ros_domain):
    """Environment for child processes: unique domain, localhost-only discovery, unbuffered output."""
    return isolated_env(ros_domain)
