#!/usr/bin/env python3
"""fingerprint_runs [SCENARIO ...] [--out FILE] [--compare FILE]: a SHA-256 per recorded array of headless
runs, to show that a change left behaviour bit-identical.

Each scenario runs headless for its full duration (default: paper, paper_hard, every library scenario
with --all); every numeric array of the run that does not measure the machine (timing arrays are left
out) is hashed over its raw bytes. `--out FILE` writes the fingerprints as JSON; `--compare FILE` prints
each array that differs from FILE and exits 1 if any does (0 when all are equal).

Run in the project's environment: tools/with_env python tools/fingerprint_runs.py --out /tmp/before.json
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import pathlib
import sys

import numpy as np

TIMING = {"solve_time_s", "step_time_s"}  # measured on the machine, never bit-identical


def fingerprint(series) -> dict:
    out = {}
    for f in dataclasses.fields(series):
        if f.name in TIMING:
            continue
        value = getattr(series, f.name)
        if value is None:
            continue
        if isinstance(value, list):  # statuses: enums or strings
            data = "\n".join(str(v) for v in value).encode()
        else:
            data = np.ascontiguousarray(np.asarray(value, dtype=float)).tobytes()
        out[f.name] = hashlib.sha256(data).hexdigest()[:16]
    return out


def main(argv=None) -> int:
    from uvms_headless.loop import run_headless
    from uvms_scenario.scenario import load_scenario, scenario_dir
    from uvms_scenario.schema import ScenarioError

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("scenarios", nargs="*", default=None)
    p.add_argument("--all", action="store_true", help="every scenario of the library")
    p.add_argument("--out")
    p.add_argument("--compare")
    a = p.parse_args(argv)
    names = a.scenarios or (
        sorted(p.stem for p in pathlib.Path(scenario_dir()).glob("*.yaml"))
        if a.all
        else ["paper", "paper_hard"]
    )
    result = {}
    for name in names:
        try:
            scenario = load_scenario(name)
        except ScenarioError as exc:  # a library file kept to show a rejection (paper_printed)
            print(f"{name}: not run ({exc})"[:160], flush=True)
            continue
        result[name] = fingerprint(run_headless(scenario))
        print(f"{name}: tau {result[name]['tau']} xi {result[name]['xi']} q {result[name]['q']}", flush=True)
    if a.out:
        with open(a.out, "w") as fh:
            json.dump(result, fh, indent=1, sort_keys=True)
    if a.compare:
        with open(a.compare) as fh:
            before = json.load(fh)
        diff = [
            (n, k)
            for n in result
            for k in sorted(set(before.get(n, {})) | set(result[n]))
            if before.get(n, {}).get(k) != result[n].get(k)
        ]
        for n, k in diff:
            print(f"DIFFERS {n}.{k}: {before.get(n, {}).get(k)} -> {result[n].get(k)}")
        print("bit-identical" if not diff else f"{len(diff)} array(s) differ")
        return 1 if diff else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
