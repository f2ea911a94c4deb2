"""Benchmark of a safety campaign's throughput (a script, not a test).

    tools/with_env python bench/bench_campaign.py

Runs the first 4 samples of campaigns/envelope.yaml with 60 s runs (x 2 pair labels = 8 runs) on a local
process pool over all cores into a temporary directory, and reports campaign_runs_per_hour = runs /
wall time x 3600 (the pool's start-up and the scenario assembly included) and campaign_run_wall_s_median
(the median wall time of one run inside its worker).
"""

from __future__ import annotations

import os
import statistics
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, ".."))

from uvms_campaign.runner import run_campaign  # noqa: E402
from uvms_campaign.spec import load_campaign_spec  # noqa: E402
from uvms_campaign.store import CampaignStore  # noqa: E402

SPEC = os.path.join(ROOT, "campaigns", "envelope.yaml")


def run(samples: int = 4, duration_s: float = 60.0, verbose: bool = True) -> dict:
    spec = load_campaign_spec(SPEC, runs=samples, set_overrides={"duration": duration_s})
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        res = run_campaign(spec, out, progress=False)
        wall = time.perf_counter() - t0
        with CampaignStore(out, create=False) as store:
            walls = [r["wall_s"] for r in store.rows()]
    out = dict(
        campaign_runs_per_hour=res["executed"] / wall * 3600.0,
        campaign_run_wall_s_median=float(statistics.median(walls)),
        campaign_workers=float(os.cpu_count() or 1),
    )
    if verbose:
        print(
            f"campaign: {res['executed']} runs of {duration_s:g} s in {wall:.1f} s on {os.cpu_count()} "
            f"worker(s): {out['campaign_runs_per_hour']:.0f} runs/h "
            f"(one run {out['campaign_run_wall_s_median']:.1f} s)"
        )
    return out


if __name__ == "__main__":
    sys.exit(0 if run() else 1)
