"""Exclusive ROS_DOMAIN_ID allocation for runs and tests on one machine.

A domain is held by an flock on /tmp/uvms_ros_domains/domain_<id>.lock for as long as the returned
handle is open, so concurrent graph runs and test sessions never share a domain. Discovery is
additionally restricted to localhost by ``isolated_env``. ``shared=True`` (run_graph --shared-domain,
for graphs under different namespaces in one domain) takes the lock shared: other shared holders of
that domain are admitted, an exclusive holder is not (and waits for none of them).
"""

import contextlib
import fcntl
import os
import pathlib
import random

LOCK_DIR = pathlib.Path(os.environ.get("UVMS_DOMAIN_LOCK_DIR", "/tmp/uvms_ros_domains"))
DOMAIN_RANGE = range(1, 101)  # safe for Fast DDS port mapping


class DomainBusyError(RuntimeError):
    """The requested ROS_DOMAIN_ID (or every candidate) is held by another run."""


@contextlib.contextmanager
def exclusive_domain(preferred=None, shared=False):
    """Yield a ROS_DOMAIN_ID (int) nobody else on this machine holds through this module (``shared``:
    nobody holds exclusively; needs ``preferred``).

    DomainBusyError (one-line message) if ``preferred`` is held, or without it if every domain is."""
    if shared and preferred is None:
        raise ValueError("a shared domain needs its id")
    LOCK_DIR.mkdir(parents=True, exist_ok=True)
    candidates = (
        [preferred] if preferred is not None else random.sample(list(DOMAIN_RANGE), len(DOMAIN_RANGE))
    )
    for domain in candidates:
        handle = open(LOCK_DIR / f"domain_{domain}.lock", "w")
        try:
            fcntl.flock(handle, (fcntl.LOCK_SH if shared else fcntl.LOCK_EX) | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        try:
            yield domain
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)
            handle.close()
        return
    if preferred is not None:
        lock = LOCK_DIR / f"domain_{preferred}.lock"
        raise DomainBusyError(
            f"ROS_DOMAIN_ID {preferred} is held by another run (lock {lock}"
            f"{', exclusively' if shared else ''}); pick another --domain-id or omit it for a free one"
        )
    raise DomainBusyError(
        f"no free ROS_DOMAIN_ID in {DOMAIN_RANGE.start}..{DOMAIN_RANGE.stop - 1} (all held)"
    )


def isolated_env(domain, base=None):
    """Environment for child processes: the domain, localhost-only discovery, unbuffered output."""
    env = dict(os.environ if base is None else base)
    env["ROS_DOMAIN_ID"] = str(domain)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.pop("ROS_LOCALHOST_ONLY", None)
    env["PYTHONUNBUFFERED"] = "1"
    return env
