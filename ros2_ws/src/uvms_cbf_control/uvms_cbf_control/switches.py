"""The ablation switches of the controller, defined once: each switch's name, the scenario key whose value
it replaces, whether the controller nodes also take it as a ROS parameter, and whether it is a CBF layer.

Every tool reads this table (no numpy, no solver: cheap to import): the headless loop and the core take
Switches; `headless --switch` and `run_graph --switch` parse NAME=true|false against its names
(uvms_ros_common.cli.parse_switches; run_graph only the node parameters); a campaign pair writes a switch
as its scenario key; the campaign report's reference pair is the one that turns every CBF layer off.
"""

from __future__ import annotations

import dataclasses


@dataclasses.dataclass(frozen=True)
class Switch:
    name: str  # a Switches field; --switch NAME; a campaign pair entry
    scenario_key: str  # the dotted scenario key whose value the switch replaces
    node_parameter: bool  # also a ROS parameter of both controller nodes (run_graph --switch)
    cbf_layer: bool  # turns one CBF layer on or off (a campaign's reference pair turns them all off)


SWITCH_TABLE = (
    Switch("kinematic_cbf", "kinematic.cbf_enabled", node_parameter=True, cbf_layer=True),
    Switch("velocity_cbf", "dynamic.velocity_cbf.enabled", node_parameter=True, cbf_layer=True),
    Switch("energy_cbf", "dynamic.energy_cbf.enabled", node_parameter=True, cbf_layer=True),
    Switch("actuator_limits", "dynamic.actuator_limits", node_parameter=False, cbf_layer=False),
)
SWITCH_NAMES = tuple(s.name for s in SWITCH_TABLE)
NODE_SWITCH_NAMES = tuple(s.name for s in SWITCH_TABLE if s.node_parameter)


@dataclasses.dataclass(frozen=True)
class Switches:
    """Ablation switches (the fields: SWITCH_NAMES, tested); None keeps the scenario's value."""

    kinematic_cbf: bool | None = None
    velocity_cbf: bool | None = None
    energy_cbf: bool | None = None
    actuator_limits: bool | None = None

    @classmethod
    def of(cls, mapping) -> Switches:
        """From a mapping {name: bool}; unknown names raise ValueError."""
        mapping = dict(mapping or {})
        unknown = sorted(set(mapping) - set(SWITCH_NAMES))
        if unknown:
            raise ValueError(f"unknown switch(es) {unknown}; known: {list(SWITCH_NAMES)}")
        return cls(**{k: (None if v is None else bool(v)) for k, v in mapping.items()})
