"""`campaign`: randomized paired safety campaigns of headless runs (spec: uvms_campaign.spec).

    campaign run SPEC --out DIR [--workers N | --scheduler tcp://HOST:8786] [--runs N] [--set KEY=VALUE]
    campaign plan SPEC [--runs N] [--set KEY=VALUE]      samples, runs, which samples the validator rejects
    campaign check SPEC [--runs N] [--set KEY=VALUE]     the spec and its base: 'OK ...' or one line
    campaign report DIR                                  DIR/summary.json, figures, worst-10 table
    campaign repro DIR RUN_ID [-o FILE]                  the exact scenario file of one run

Exit status: 0 done, 1 interrupted or a store problem, 2 usage error or an invalid spec.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import yaml

from uvms_ros_common.cli import ArgumentParser, UsageError, parse_overrides, usage_error
from uvms_scenario.scenario import SCHEMA, scenario_from_dict, validate_dict
from uvms_scenario.schema import ScenarioError

from .report import write_report
from .sampler import OverrideError, apply_overrides, run_overrides, sample, spec_problem
from .spec import CampaignError, load_campaign_spec, located
from .store import CampaignStore, StoreError

EPILOG = """\
examples:
  campaign run campaigns/envelope.yaml --out bags/campaigns/envelope          # all cores
  campaign run campaigns/envelope.yaml --out /tmp/ci --runs 6 --set duration=10
  campaign run campaigns/envelope.yaml --out DIR --scheduler tcp://10.0.0.5:8786   # a Dask cluster
  campaign check campaigns/envelope.yaml                                      # OK, or FILE:LINE: what
  campaign report bags/campaigns/envelope
  campaign repro bags/campaigns/envelope 00042-cbf -o /tmp/run42.yaml
  headless /tmp/run42.yaml                                                     # replay it headless
  run_graph --scenario /tmp/run42.yaml --analyze                               # or through the graph

Kill a campaign at any time (Ctrl-C, SIGKILL): every finished run is stored; the same command resumes
and runs only the missing ones. Results: DIR/campaign.sqlite (SQLite; table runs, one row per run).

exit codes (unsafe runs are results, not failures: they never change the code):
  0  done
  1  interrupted (Ctrl-C; every finished run is stored) or a store / file problem
  2  bad usage, an invalid spec or base scenario, or no campaign in DIR (report, repro)
"""


def build_parser() -> ArgumentParser:
    p = ArgumentParser(
        prog="campaign",
        description="Randomized paired safety campaigns: many headless closed-loop runs of one base scenario "
        "with varied keys, each sample run once per pair label (e.g. CBF on / off), stored in SQLite, "
        "summarised with the safety envelope.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = p.add_subparsers(dest="command", metavar="{run,plan,check,report,repro}")

    def spec_args(q):
        q.add_argument("spec", help="campaign spec YAML (see campaigns/*.yaml)")
        q.add_argument(
            "--runs", type=int, default=None, help="replace the spec's runs (samples per grid cell)"
        )
        q.add_argument(
            "--set",
            action="append",
            default=[],
            metavar="KEY=VALUE",
            help="extra fixed scenario override (YAML value), repeatable; e.g. --set duration=10",
        )

    r = sub.add_parser(
        "run",
        help="run the missing runs of a campaign into DIR",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    spec_args(r)
    r.add_argument(
        "--out", required=True, metavar="DIR", help="campaign directory (created; resumed if it exists)"
    )
    g = r.add_mutually_exclusive_group()
    g.add_argument("--workers", type=int, default=None, help="local worker processes (default: all cores)")
    g.add_argument(
        "--scheduler", default=None, metavar="ADDRESS", help="Dask scheduler, e.g. tcp://host:8786"
    )
    r.add_argument("--limit", type=int, default=None, help="stop after this many new runs (partial run)")
    r.add_argument("--no-report", action="store_true", help="do not write the report at the end")
    r.add_argument("--quiet", action="store_true", help="no progress line")

    pl = sub.add_parser("plan", help="print samples and runs; validate every sample without running it")
    spec_args(pl)

    ck = sub.add_parser(
        "check",
        help="validate the spec, its base scenario, its keys, set values and pairs (no sample is drawn "
        "beyond the first); 'OK ...' or one 'FILE:LINE: what' line",
    )
    spec_args(ck)

    rep = sub.add_parser("report", help="write DIR/summary.json, the figures and the worst-10 table")
    rep.add_argument("dir", help="campaign directory")

    rp = sub.add_parser("repro", help="write the exact scenario file of one run")
    rp.add_argument("dir", help="campaign directory")
    rp.add_argument("run_id", help="run id, e.g. 00042-cbf (see the report's worst-10 table)")
    rp.add_argument("-o", "--output", default=None, help="output file (default: DIR/repro/RUN_ID.yaml)")
    return p


def _spec(args):
    try:
        return load_campaign_spec(args.spec, runs=args.runs, set_overrides=parse_overrides(args.set))
    except CampaignError as exc:
        raise UsageError(str(exc)) from None


def cmd_run(args) -> int:
    # the runner imports the control stack (headless loop, controller core, the physical limit's model):
    # only run and plan need it, `campaign report` and `repro` stay light
    from .runner import run_campaign  # noqa: PLC0415

    if args.workers is not None and args.workers < 1:
        raise UsageError("--workers must be >= 1")
    spec = _spec(args)
    n = spec.samples * len(spec.labels)
    where = args.scheduler or f"{args.workers or os.cpu_count()} local worker(s)"
    print(
        f"campaign {spec.digest()}: {spec.samples} samples x {len(spec.labels)} pair(s) = {n} runs on {where}"
    )
    try:
        res = run_campaign(
            spec,
            args.out,
            workers=args.workers,
            scheduler=args.scheduler,
            progress=not args.quiet,
            limit=args.limit,
        )
    except ScenarioError as exc:
        raise UsageError(f"base scenario: {exc}") from None
    except StoreError as exc:
        print(f"campaign: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(
            "\ncampaign: interrupted; every finished run is stored, run the same command to resume",
            file=sys.stderr,
        )
        return 1
    except OSError as exc:
        print(f"campaign: {exc}", file=sys.stderr)
        return 1
    print(
        f"campaign: {res['executed']} run(s) executed, {res['skipped']} already stored, "
        f"{res['planned']} planned"
    )
    if not args.no_report and res["executed"] + res["skipped"] == res["planned"]:
        return cmd_report(argparse.Namespace(dir=args.out))
    return 0


def cmd_plan(args) -> int:
    # the scenario assembly (models) and the runner only for plan and run (see cmd_run)
    from uvms_scenario.assembly import assemble  # noqa: PLC0415

    from .runner import base_source_of  # noqa: PLC0415

    spec = _spec(args)
    try:
        base = base_source_of(spec)
    except ScenarioError as exc:
        raise UsageError(f"base scenario: {exc}") from None
    print(f"spec {spec.path} (digest {spec.digest()})")
    print(f"base {spec.base}")
    print(
        f"{spec.samples} samples ({spec.runs} per grid cell x {spec.cells} cell(s)) "
        f"x pairs {list(spec.labels)}"
    )
    rejected = 0
    for i in range(spec.samples):
        s = sample(spec, i)
        try:
            assemble(
                scenario_from_dict(apply_overrides(base, run_overrides(spec, s, spec.labels[0])), spec.base)
            )
        except (ScenarioError, OverrideError) as exc:
            rejected += 1
            if rejected <= 10:
                print(f"  sample {i} rejected: {' '.join(str(exc).split())}")
    print(f"{rejected} of {spec.samples} samples rejected by the scenario validator")
    return 0


def cmd_check(args) -> int:
    from .runner import base_source_of  # noqa: PLC0415 - the runner only for plan, run and check (cmd_run)

    spec = _spec(args)
    try:
        base = base_source_of(spec)
    except ScenarioError as exc:
        raise UsageError(located(spec.path, f"base: scenario {exc}", key="base")) from None
    problem = spec_problem(spec, base, SCHEMA, validate_dict)
    if problem:
        key, what = problem
        raise UsageError(located(spec.path, f"{key}: {what}", key=key))
    print(
        f"OK {spec.path}: {spec.samples} samples x {len(spec.labels)} pair(s) = "
        f"{spec.samples * len(spec.labels)} runs of {spec.base}"
    )
    return 0


def cmd_report(args) -> int:
    try:
        summary, files = write_report(args.dir)
    except StoreError as exc:
        raise UsageError(str(exc)) from None
    pairs = ", ".join(
        f"{k}: {v['safe']}/{v['runs']} safe ({100.0 * (v['safe_rate'] or 0.0):.1f} %)"
        for k, v in summary["pairs"].items()
    )
    print(
        f"campaign report: {summary['completed']}/{summary['runs']} runs completed, "
        f"{summary['rejected']} rejected, "
        f"{summary['errors']} errors; {pairs}; paired_worse {summary['paired_worse']}"
    )
    for f in files:
        print(f"  wrote {f}")
    return 0


def cmd_repro(args) -> int:
    try:
        store = CampaignStore(args.dir, create=False)
    except StoreError as exc:
        raise UsageError(str(exc)) from None
    with store:
        row = store.row(args.run_id)
        if row is None:
            ids = sorted(store.done_ids())
            hint = f" (e.g. {', '.join(ids[:3])})" if ids else " (the campaign has no runs yet)"
            raise UsageError(f"{args.dir}: no run {args.run_id!r}{hint}")
        raw = apply_overrides(store.meta("base_source"), json.loads(row["overrides"]))
        spec = store.meta("spec")
    out = args.output or os.path.join(args.dir, "repro", f"{args.run_id}.yaml")
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    verdict = "safe" if row["safe"] else f"UNSAFE {row['violations']}"
    head = (
        f"# campaign run {args.run_id} (pair {row['label']}, sample {row['sample_id']}, seed {row['seed']}): "
        f"{row['status']}, {verdict}, max_error_ratio {row['max_error_ratio']}\n"
        f"# base {spec['base']}; the pair's switches are written as their scenario keys, so this file alone\n"
        f"# replays the run: headless FILE, or run_graph --scenario FILE --analyze\n"
    )
    raw["name"] = f"{raw.get('name', 'campaign')}_{args.run_id}"
    with open(out, "w", encoding="utf-8") as fh:
        fh.write(head + yaml.safe_dump(raw, sort_keys=False, default_flow_style=None))
    print(out)
    return 0


def main(argv=None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(sys.argv[1:] if argv is None else argv)
        if args.command is None:
            parser.print_help()
            return 2
        commands = {"run": cmd_run, "plan": cmd_plan, "check": cmd_check, "report": cmd_report}
        return {**commands, "repro": cmd_repro}[args.command](args)
    except UsageError as exc:
        return usage_error("campaign", exc)


if __name__ == "__main__":
    sys.exit(main())
