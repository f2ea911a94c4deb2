"""Simulator parameters as users type them: an integer for a double is accepted, and an unpaced
simulator without lockstep is refused with a one-line explanation (exit 2)."""

import subprocess

from uvms_bringup.run_graph import executable


def _sim(ros_env, *params, timeout=60):
    args = [a for p in params for a in ("-p", p)]
    return subprocess.run(
        [executable("uvms_sim", "simulator"), "--ros-args", *args],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def test_unpaced_without_lockstep_is_refused(ros_env):
    r = _sim(ros_env, "real_time_factor:=0.0")
    assert r.returncode == 2
    err = r.stderr.strip()
    assert "\n" not in err and "needs lockstep:=true" in err and "Traceback" not in r.stdout + r.stderr


def test_integer_for_a_double_is_accepted(ros_env):
    # lockstep with no controller: each period waits lockstep_timeout, then runs without tau
    r = _sim(
        ros_env,
        "real_time_factor:=0",
        "lockstep:=true",
        "lockstep_timeout:=0.05",
        "duration:=0.02",
        "wait_for_nodes:=['nobody']",
        "start_timeout:=0",
    )
    assert r.returncode == 0, r.stdout + r.stderr
    assert "duration 0.02 s reached" in r.stdout + r.stderr
    r = _sim(ros_env, "tau_timeout:=fast")
    assert r.returncode == 2 and "must be a number" in r.stderr
