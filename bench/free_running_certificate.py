"""The free-running certificate on fresh samples (a script, not a test; derivation note D32).

    tools/with_env python bench/free_running_certificate.py --seed 2612 --samples 40 --delay-ms 5 \
        --jitter-ms 5

Draws --samples samples of a campaign spec (default campaigns/certified.yaml) with its seed replaced by
--seed (a seed no parameter was tuned on), computes the physical limits the samples need, and runs the
default label of each sample headless twice: synchronous, and with the free-running graph's actuation
delay (each command acts from its state's time + delay + a uniform draw in [0, jitter];
run_headless(actuation_delay_s=, actuation_jitter_s=)). One JSON line per sample, then per group (inside /
outside the design envelope) and mode: SAFE and bounds kept with 95 % Clopper-Pearson intervals, the
certified fraction of the cycles after the first 0.05 s, the runs certified throughout (a late start's
DELAY aside) and how many of those left a bound, and the samples UNSAFE with the delay where they are
SAFE synchronous. About 10 s of wall per sample on this 2-core machine (--workers processes).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from multiprocessing import Pool

import numpy as np

from uvms_campaign.summary import clopper_pearson
from uvms_cbf_control.status import Uncertified

T_START = 0.05  # s: the start-up excluded from the certified fraction (before the first measured delay)


def count(k: int, n: int) -> str:
    lo, hi = clopper_pearson(k, n)
    return f"{k}/{n} ({100 * lo:.1f}-{100 * hi:.1f} %)"


def run_one(args):
    task, delay_s, jitter_s = args
    from uvms_campaign.sampler import apply_overrides
    from uvms_headless.loop import run_headless
    from uvms_headless.report import headless_report
    from uvms_scenario.scenario import scenario_from_dict
    from uvms_scenario.schema import ScenarioError

    try:
        sc = scenario_from_dict(apply_overrides(task.base_source, task.overrides), task.base_path)
    except ScenarioError as exc:
        return {"sample": task.sample_id, "rejected": " ".join(str(exc).split())[:120]}
    out = {
        "sample": task.sample_id,
        "outside": bool(sc.outside_design),
        "limit_fraction": task.limit_fraction,
    }
    for mode, (d, j) in (("sync", (0.0, 0.0)), ("delay", (delay_s, jitter_s))):
        ts = run_headless(sc, actuation_delay_s=d, actuation_jitter_s=j)
        _, _, rep = headless_report(ts, sc)
        flags = np.asarray(ts.uncertified, dtype=np.int64)[np.asarray(ts.t) >= T_START]
        out[mode] = {
            "verdict": rep["verdict"],
            "safe": rep["verdict"] == "SAFE",
            "bounds_kept": bool(rep["bounds_kept"]),
            "certified": float(np.mean(flags == 0)),
            "margin": float(np.mean(flags & int(Uncertified.MARGIN) > 0)),
            "throughout": bool(np.all(flags & ~int(Uncertified.DELAY) == 0)),
        }
    return out


def summary(rows) -> list[str]:
    done = [r for r in rows if "rejected" not in r]
    lines = [f"{len(done)} samples run, {len(rows) - len(done)} rejected by the loader"]
    groups = (
        ("inside", [r for r in done if not r["outside"]]),
        ("outside", [r for r in done if r["outside"]]),
        ("all", done),
    )
    for name, sel in groups:
        n = len(sel)
        if n == 0:
            continue
        for mode in ("sync", "delay"):
            m = [r[mode] for r in sel]
            left = sum(x["throughout"] and not x["bounds_kept"] for x in m)
            lines.append(
                f"{name:7s} {mode:5s}: SAFE {count(sum(x['safe'] for x in m), n)}, bounds kept "
                f"{count(sum(x['bounds_kept'] for x in m), n)}, certified "
                f"{100 * sum(x['certified'] for x in m) / n:.1f} % of the cycles, certified throughout "
                f"{sum(x['throughout'] for x in m)}/{n} (of those with a bound left: {left})"
            )
        worse = [r["sample"] for r in sel if r["sync"]["safe"] and not r["delay"]["safe"]]
        lines.append(f"{name:7s} UNSAFE delayed where SAFE synchronous: {count(len(worse), n)} {worse}")
    return lines


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawTextHelpFormatter
    )
    p.add_argument("--spec", default="campaigns/certified.yaml", help="campaign spec (default %(default)s)")
    p.add_argument("--seed", type=int, required=True, help="the samples' seed (use one nothing was tuned on)")
    p.add_argument("--samples", type=int, default=40, help="number of samples (default %(default)s)")
    p.add_argument("--label", default=None, help="the spec's label to run (default: its first)")
    p.add_argument(
        "--delay-ms", type=float, default=5.0, help="fixed actuation delay, ms (default %(default)s)"
    )
    p.add_argument(
        "--jitter-ms", type=float, default=5.0, help="uniform jitter on top, ms (default %(default)s)"
    )
    p.add_argument("--workers", type=int, default=2, help="processes (default %(default)s)")
    a = p.parse_args(argv)
    if a.samples < 1 or a.workers < 1 or a.delay_ms < 0 or a.jitter_ms < 0:
        p.error("--samples and --workers must be >= 1, --delay-ms and --jitter-ms >= 0")
    from uvms_campaign.current_limit import compute_limit
    from uvms_campaign.runner import base_source_of, limit_jobs, plan
    from uvms_campaign.sampler import sample
    from uvms_campaign.spec import load_campaign_spec

    try:
        spec = dataclasses.replace(load_campaign_spec(a.spec), seed=a.seed, runs=a.samples)
    except (OSError, ValueError) as exc:
        print(f"free_running_certificate: {a.spec}: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    label = a.label or spec.labels[0]
    if label not in spec.labels:
        p.error(f"--label {label!r}: the spec's labels are {', '.join(spec.labels)}")
    t0 = time.perf_counter()
    base = base_source_of(spec)
    jobs = limit_jobs(spec, base, [sample(spec, i) for i in range(spec.samples)], {})
    with Pool(a.workers) as pool:
        limits = {r["key"]: r["limit_mps"] for r in pool.map(compute_limit, jobs)}
        print(f"# {len(jobs)} physical limits in {time.perf_counter() - t0:.0f} s", flush=True)
        tasks = [t for t in plan(spec, base, limits) if t.label == label]
        work = [(t, a.delay_ms * 1e-3, a.jitter_ms * 1e-3) for t in tasks]
        rows = []
        for row in pool.imap_unordered(run_one, work):
            rows.append(row)
            print(json.dumps(row), flush=True)
    rows.sort(key=lambda r: r["sample"])
    print(f"# spec {a.spec}, seed {a.seed}, label {label}, delay {a.delay_ms:g} ms + 0-{a.jitter_ms:g} ms")
    for line in summary(rows):
        print("# " + line)
    print(f"# {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
