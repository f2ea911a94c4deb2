"""Shared fixtures for the integration tests: an isolated ROS 2 environment per test.

Every test that starts ROS processes gets its own ROS_DOMAIN_ID, held by an flock on a lock file for
the lifetime of the test, so parallel pytest runs on one machine never share a domain, and
localhost-only discovery, so nothing crosses to other machines.
"""
import fcntl
import os
import pathlib
import random

import pytest

from testenv import REPO_ROOT  # noqa: F401  (re-exported for tests)

LOCK_DIR = pathlib.Path(os.environ.get('UVMS_DOMAIN_LOCK_DIR', '/tmp/uvms_ros_domains'))
# Fast DDS maps domain ids 0..232 to UDP ports; stay in the commonly safe 1..100 range.
DOMAIN_RANGE = range(1, 101)


@pytest.fixture
def ros_domain():
    """Yield an exclusively held ROS_DOMAIN_ID (int)."""
    LOCK_DIR.mkdir(parents=True, exist_ok=True)
    candidates = list(DOMAIN_RANGE)
    random.shuffle(candidates)
    for domain in candidates:
        handle = open(LOCK_DIR / f'domain_{domain}.lock', 'w')
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        try:
            yield domain
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)
            handle.close()
        return
    pytest.fail('no free ROS_DOMAIN_ID in 1..100 (all locked by other test runs)')


@pytest.fixture
def ros_env(ros_domain):
    """Environment for child processes: unique domain, localhost-only discovery, unbuffered output."""
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(ros_domain)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.pop('ROS_LOCALHOST_ONLY', None)
    env['PYTHONUNBUFFERED'] = '1'
    return env
