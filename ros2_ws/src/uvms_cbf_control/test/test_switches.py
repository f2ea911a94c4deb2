"""The one table of ablation switches (uvms_cbf_control.switches) agrees with everything that names a
switch: the Switches fields, the scenario schema's keys, the controller nodes' parameters."""

import dataclasses

from uvms_cbf_control import controller_node_common
from uvms_cbf_control.switches import NODE_SWITCH_NAMES, SWITCH_NAMES, SWITCH_TABLE, Switches
from uvms_scenario.scenario import SCHEMA


def test_the_switches_fields_are_the_table_in_its_order():
    assert tuple(f.name for f in dataclasses.fields(Switches)) == SWITCH_NAMES
    assert len(set(SWITCH_NAMES)) == len(SWITCH_NAMES)


def test_every_switch_replaces_a_boolean_scenario_key():
    for switch in SWITCH_TABLE:
        assert switch.scenario_key in SCHEMA, switch
        assert SCHEMA[switch.scenario_key].type is bool, switch


def test_the_node_parameter_switches_are_the_controller_nodes_switch_parameters():
    """Both controller nodes declare a parameter of each node_parameter switch's name, defaulting to the
    switch's scenario key (and no parameter of another switch's name)."""
    params = {p.name: p for p in controller_node_common.COMMON_PARAMETERS}
    assert set(NODE_SWITCH_NAMES) == set(params) & set(SWITCH_NAMES)
    for switch in SWITCH_TABLE:
        if switch.node_parameter:
            assert params[switch.name].default_from == f"scenario {switch.scenario_key}", switch
