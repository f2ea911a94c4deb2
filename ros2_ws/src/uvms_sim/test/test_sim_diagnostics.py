"""The simulator's diagnosis (uvms_sim.simulator_diagnostics): each condition gives its documented level."""

import dataclasses
import math

import pytest

from uvms_ros_common.diagnostic_levels import Level
from uvms_sim.simulator_diagnostics import Condition, SimulatorWindow, diagnose_simulator

RUNNING = SimulatorWindow(
    window_s=1.0,
    started=True,
    finished=False,
    tau_received=True,
    safe_command_active=False,
    tau_age_s=0.01,
    tau_timeout_s=0.5,
    taus_in_window=100,
    rejected_in_window=0,
    rejected_total=0,
    lockstep=True,
    lockstep_timeouts_in_window=0,
    lockstep_timeouts_total=0,
    slips_in_window=0,
    sim_time_s=12.0,
    sim_advance_s=1.0,
    real_time_factor_target=1.0,
)


def diagnose(**changes):
    return diagnose_simulator(dataclasses.replace(RUNNING, **changes))


def test_a_running_simulator_is_ok_with_its_rates():
    d = diagnose()
    values = dict(d.values)
    assert d.level is Level.OK and d.conditions == ()
    assert values["tau_rate_hz"] == 100.0 and values["real_time_factor"] == 1.0
    assert values["safe_command_active"] is False and values["sim_time_s"] == 12.0


def test_safe_command_after_the_controller_commanded_is_an_error():
    d = diagnose(safe_command_active=True, tau_age_s=0.7, taus_in_window=0)
    assert d.level is Level.ERROR and d.conditions == (Condition.SAFE_COMMAND,)
    assert dict(d.values)["safe_command_active"] is True


def test_before_the_first_tau_the_held_plant_is_a_warning_not_the_watchdog():
    d = diagnose(tau_received=False, safe_command_active=True, tau_age_s=math.inf, taus_in_window=0)
    assert d.level is Level.WARN and d.conditions == (Condition.WAITING_FOR_FIRST_TAU,)


def test_waiting_for_the_nodes_is_a_warning():
    d = diagnose(started=False, tau_received=False, safe_command_active=True, tau_age_s=math.inf)
    assert d.level is Level.WARN and d.conditions == (Condition.WAITING_FOR_NODES,)


@pytest.mark.parametrize(
    "changes, condition",
    [
        (dict(rejected_in_window=4, rejected_total=4), Condition.TAU_REJECTED),
        (dict(lockstep_timeouts_in_window=1, lockstep_timeouts_total=1), Condition.LOCKSTEP_TIMEOUT),
        (dict(slips_in_window=3, sim_advance_s=0.8), Condition.SIM_TIME_SLIPPED),
        (dict(tau_age_s=0.3), Condition.TAU_LATE),
    ],
)
def test_degraded_conditions_are_warnings(changes, condition):
    d = diagnose(**changes)
    assert d.level is Level.WARN and d.conditions == (condition,)


def test_a_finished_run_is_ok():
    d = diagnose(finished=True, safe_command_active=True, taus_in_window=0)
    assert d.level is Level.OK and d.message == "finished"
