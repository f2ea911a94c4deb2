"""The exact scenario of a stored run (`campaign repro`, the graph twins): the base scenario's completed
source with the run's stored overrides (set, the sample's values with its current along the limit
resolved, the sample seed, the pair's switches as their scenario keys), so the file alone replays the run.
Light: no models, no closed loop."""

from __future__ import annotations

import json
from collections.abc import Mapping

import yaml

from .sampler import apply_overrides


def run_scenario_source(base_source: Mapping, row: Mapping) -> dict:
    """The exact scenario source of a stored run (the base with its stored overrides), named after it."""
    raw = apply_overrides(base_source, json.loads(row["overrides"]))
    raw["name"] = f"{raw.get('name', 'campaign')}_{row['run_id']}"
    return raw


def repro_text(raw: Mapping, row: Mapping, spec: Mapping) -> str:
    """A scenario file replaying a stored run (`campaign repro`), with a comment naming the run."""
    verdict = "safe" if row.get("safe") else f"UNSAFE {row.get('violations')}"
    head = (
        f"# campaign run {row['run_id']} (pair {row['label']}, sample {row['sample_id']}, seed "
        f"{row['seed']}): {row['status']}, {verdict}, max_error_ratio {row.get('max_error_ratio')}\n"
        f"# base {spec['base']}; the pair's switches are written as their scenario keys, so this file alone\n"
        f"# replays the run: headless FILE, or run_graph --scenario FILE --analyze\n"
    )
    return head + yaml.safe_dump(dict(raw), sort_keys=False, default_flow_style=None)
