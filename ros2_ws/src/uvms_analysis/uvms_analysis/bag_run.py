"""One recorded run: a bag directory opened, validated and analysed (its arrays, scenario and report)."""

from __future__ import annotations

from pathlib import Path

from .bagio import bag_scenario, open_bag
from .metrics import RunMeta
from .report import compute_report
from .run_arrays import REQUIRED_TOPICS, RunArrays, from_bag
from .run_params import RunParams


def load_run(bag_path, namespace=None) -> tuple[RunArrays, RunParams, dict]:
    """Open, validate and analyse a bag: (arrays, params, report). Raises BagError. ``namespace``: the
    graph's namespace in the bag (default: the one the bag's project topics are in)."""
    bag_path = Path(bag_path)
    with open_bag(bag_path, required=REQUIRED_TOPICS, namespace=namespace) as bag:
        arrays = from_bag(bag)
        scenario, warning = bag_scenario(bag_path)
        meta = RunMeta(
            bag_name=bag_path.resolve().name,
            bag_path=str(bag_path.resolve()),
            duration_wall_s=bag.duration_wall_s,
            namespace=bag.namespace,
            message_counts=dict(bag.topic_counts),
            warnings=(warning,) if warning else (),
        )
    params = RunParams.of(scenario)
    return arrays, params, compute_report(arrays, params, meta)
