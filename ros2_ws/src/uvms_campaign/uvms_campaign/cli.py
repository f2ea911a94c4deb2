"""`campaign`: randomized paired safety campaigns of headless runs (spec: uvms_campaign.spec).

    campaign run SPEC --out DIR [--workers N | --scheduler tcp://HOST:8786] [--runs N] [--set KEY=VALUE]
                 [--samples IDS]
    campaign plan SPEC [--runs N] [--set KEY=VALUE] [--workers N] [--out DIR]
                                                         samples, runs, which samples the validator rejects,
                                                         how many fall inside the design envelope
    campaign check SPEC [--runs N] [--set KEY=VALUE]     the spec and its base: 'OK ...' or one line
    campaign twins DIR [--duration S] [--limit N] [--keep-bags] [--explain RUN_ID]
                                                         the spec's graph twins of stored runs (lockstep)
    campaign report DIR [--against LABEL]                DIR/summary.json, figures, worst-10 table, evidence
    campaign repro DIR RUN_ID [-o FILE]                  the exact scenario file of one run

Exit status: 0 done, 1 interrupted or a store problem, 2 usage error or an invalid spec.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys

from uvms_ros_common.cli import ArgumentParser, UsageError, parse_overrides, usage_error
from uvms_scenario.scenario import SCHEMA, scenario_from_dict, validate_dict
from uvms_scenario.schema import ScenarioError

from .report import write_report
from .repro import repro_text, run_scenario_source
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
  campaign plan campaigns/certified.yaml --out bags/campaigns/certified      # limits, inside count
  campaign run campaigns/certified.yaml --out bags/campaigns/certified
  campaign twins bags/campaigns/certified                                    # the graph twins
  campaign twins bags/campaigns/certified --explain 00360-robust             # where one departs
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
    sub = p.add_subparsers(dest="command", metavar="{run,plan,check,twins,report,repro}")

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
    r.add_argument(
        "--samples",
        default=None,
        metavar="IDS",
        help="run only these sample ids, e.g. 0,3,10-12 (the CI's few samples of a full spec)",
    )
    r.add_argument("--no-report", action="store_true", help="do not write the report at the end")
    r.add_argument("--quiet", action="store_true", help="no progress line")

    pl = sub.add_parser(
        "plan",
        help="print samples and runs; validate every sample without running it; with a current along the "
        "physical limit compute the limits (in a pool) and count the samples inside the design envelope",
    )
    spec_args(pl)
    pl.add_argument("--workers", type=int, default=None, help="processes for the limits (default: all cores)")
    pl.add_argument(
        "--out",
        default=None,
        metavar="DIR",
        help="keep the computed limits in DIR's campaign store (a run of the same base and set reuses them)",
    )

    tw = sub.add_parser(
        "twins",
        help="run the spec's graph twins of the stored runs through the node graph in lockstep and compare "
        "their tau with the headless run's (stored; resumable)",
    )
    tw.add_argument("dir", help="campaign directory")
    tw.add_argument(
        "--duration",
        type=float,
        default=None,
        help="sim s of each twin (default: the spec's, else the run's)",
    )
    tw.add_argument("--limit", type=int, default=None, help="stop after this many new twins")
    tw.add_argument(
        "--keep-bags", action="store_true", help="keep each graph run's bag (DIR/twins/RUN_ID/bag)"
    )
    tw.add_argument("--quiet", action="store_true", help="no progress lines")
    tw.add_argument(
        "--explain",
        metavar="RUN_ID",
        default=None,
        help="where this run's twin departs from its headless run: the first sim s |dtau| exceeds 1e-12 .. 1 "
        "and, per 5 s, |dtau|, slack and OSQP iterations (runs the twin again, its bag kept, unless "
        "DIR/twins/RUN_ID/bag exists)",
    )

    ck = sub.add_parser(
        "check",
        help="validate the spec, its base scenario, its keys, set values and pairs (no sample is drawn "
        "beyond the first); 'OK ...' or one 'FILE:LINE: what' line",
    )
    spec_args(ck)

    rep = sub.add_parser("report", help="write DIR/summary.json, the figures and the worst-10 table")
    rep.add_argument("dir", help="campaign directory")
    rep.add_argument(
        "--against",
        metavar="LABEL",
        default=None,
        help="also compare every other pair label with LABEL, sample by sample (e.g. the default "
        "controller of an ablation campaign): summary.json paired_against, a table in evidence.md",
    )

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
    ids = _sample_ids(args.samples, spec)
    n = (spec.samples if ids is None else len(ids)) * len(spec.labels)
    which = f"{spec.samples} samples" if ids is None else f"{len(ids)} of {spec.samples} samples"
    where = args.scheduler or f"{args.workers or os.cpu_count()} local worker(s)"
    print(f"campaign {spec.digest()}: {which} x {len(spec.labels)} pair(s) = {n} runs on {where}")
    try:
        res = run_campaign(
            spec,
            args.out,
            workers=args.workers,
            scheduler=args.scheduler,
            progress=not args.quiet,
            limit=args.limit,
            sample_ids=ids,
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
        return cmd_report(argparse.Namespace(dir=args.out, against=None))
    return 0


def _sample_ids(text, spec) -> list[int] | None:
    """--samples '0,3,10-12' -> [0, 3, 10, 11, 12] (UsageError for a malformed or out-of-range id)."""
    if text is None:
        return None
    ids = []
    for part in str(text).split(","):
        lo, _, hi = part.strip().partition("-")
        try:
            a, b = int(lo), int(hi) if hi else int(lo)
        except ValueError:
            raise UsageError(f"--samples: {part.strip()!r} is not an id or a range a-b") from None
        if not 0 <= a <= b < spec.samples:
            raise UsageError(f"--samples: {part.strip()!r} outside 0 .. {spec.samples - 1}")
        ids.extend(range(a, b + 1))
    return sorted(set(ids))


def _plan_limits(spec, base, args) -> dict:
    """The limits every sample of an along_limit spec needs: from --out's store, the rest computed in a
    pool (and kept in --out's store)."""
    from .runner import ensure_limits, limit_jobs, open_pool  # noqa: PLC0415

    drawn = [sample(spec, i) for i in range(spec.samples)]
    store = CampaignStore(args.out) if args.out else None
    try:
        have = store.limits() if store is not None else {}
        if store is not None:
            store.ensure_side_tables()
        jobs = limit_jobs(spec, base, drawn, have)
        if not jobs:
            return have
        print(f"computing {len(jobs)} physical limits (about 5 s each per core)", flush=True)
        pool = open_pool(args.workers, None)
        try:
            add = store.add_limit if store is not None else (lambda res: None)
            return ensure_limits(spec, base, drawn, have, pool, add)
        finally:
            pool.close()
    finally:
        if store is not None:
            store.close()


def cmd_plan(args) -> int:
    # the scenario assembly (models) and the runner only for plan and run (see cmd_run)
    from uvms_scenario.assembly import assemble  # noqa: PLC0415

    from .runner import base_source_of, resolved  # noqa: PLC0415
    from .summary import ENVELOPE_LIMIT_FRACTION  # noqa: PLC0415

    if args.workers is not None and args.workers < 1:
        raise UsageError("--workers must be >= 1")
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
    try:
        limits = _plan_limits(spec, base, args) if spec.along_limit is not None else {}
    except StoreError as exc:
        raise UsageError(str(exc)) from None
    rejected, inside, classes = 0, [], {"current": 0, "fraction": 0, "k": 0}
    for i in range(spec.samples):
        s = resolved(spec, base, sample(spec, i), limits)
        try:
            scenario = scenario_from_dict(
                apply_overrides(base, run_overrides(spec, s, spec.labels[0])), spec.base
            )
            assemble(scenario)
        except (ScenarioError, OverrideError) as exc:
            rejected += 1
            if rejected <= 10:
                print(f"  sample {i} rejected: {' '.join(str(exc).split())}")
            continue
        if s.limit_fraction is None:
            continue
        out = {
            "current": scenario.current_outside_design,
            "fraction": s.limit_fraction > ENVELOPE_LIMIT_FRACTION,
            "k": scenario.k_outside_range,
        }
        for k, v in out.items():
            classes[k] += int(v)
        if not any(out.values()):
            inside.append(i)
    print(f"{rejected} of {spec.samples} samples rejected by the scenario validator")
    if spec.along_limit is not None:
        print(
            f"{len(inside)} of {spec.samples} samples inside the design envelope (current within "
            f"design.current_max, limit_fraction <= {ENVELOPE_LIMIT_FRACTION:g}, k in k_range); outside: "
            f"current {classes['current']}, fraction {classes['fraction']}, k {classes['k']} (a sample may "
            "fall in several)"
        )
        print(f"  first inside: {inside[:12]}")
        if spec.twins is not None:
            twins = [i for i in range(spec.samples) if spec.twins.chosen(i)]
            print(
                f"graph twins: {len(twins)} samples x labels {list(spec.twins.labels)} "
                f"({100.0 * len(twins) / spec.samples:.1f} % of the samples)"
            )
    return 0


def cmd_twins(args) -> int:
    from .twins import run_twins  # noqa: PLC0415 - the headless loop and the bag reader only here

    if args.explain is not None:
        return explain(args)

    if args.duration is not None and not args.duration > 0.0:
        raise UsageError("--duration must be > 0")
    try:
        res = run_twins(
            args.dir,
            duration=args.duration,
            limit=args.limit,
            keep_bags=args.keep_bags,
            progress=not args.quiet,
        )
    except StoreError as exc:
        raise UsageError(str(exc)) from None
    except KeyboardInterrupt:
        print(
            "\ncampaign: interrupted; every finished twin is stored, run the same command to resume",
            file=sys.stderr,
        )
        return 1
    print(
        f"campaign twins: {res['executed']} twin(s) run ({res['failed']} failed), {res['skipped']} already "
        f"stored, {res['chosen']} chosen"
    )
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
        summary, files = write_report(args.dir, against=args.against)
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
    ev = summary.get("evidence") or {}
    inside = {
        lab: e["inside"] for lab, e in (ev.get("labels") or {}).items() if (e.get("inside") or {}).get("runs")
    }
    if inside:
        print(
            "inside the design envelope: "
            + "; ".join(
                f"{lab}: {e['safe']['count']}/{e['runs']} SAFE (95 % CI {100 * e['safe']['ci95'][0]:.1f}-"
                f"{100 * e['safe']['ci95'][1]:.1f} %), {e['certified']['count']} certified throughout"
                for lab, e in inside.items()
            )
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
        raw = run_scenario_source(store.meta("base_source"), row)
        spec = store.meta("spec")
    out = args.output or os.path.join(args.dir, "repro", f"{args.run_id}.yaml")
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    with open(out, "w", encoding="utf-8") as fh:
        fh.write(repro_text(raw, row, spec))
    print(out)
    return 0


def explain(args) -> int:
    from .twins import explain_twin  # noqa: PLC0415 - the headless loop and the bag reader only here

    try:
        res = explain_twin(args.dir, args.explain)
    except StoreError as exc:
        raise UsageError(str(exc)) from None
    except KeyboardInterrupt:
        print("\ncampaign: interrupted", file=sys.stderr)
        return 1
    first = ", ".join(
        f"> {thr:g} {'never' if t is None else f'at t = {t:.2f} s'}" for thr, t in res["departures"]
    )
    slack = res["first_slack_s"]
    print(f"campaign twins: {res['run_id']}: graph tau - headless tau {first}")
    print(f"  the headless run's first relaxed row: {'none' if slack is None else f't = {slack:.2f} s'}")
    print(f"  {'sim s':>9s} {'max |dtau|':>11s} {'max slack':>10s} {'OSQP iterations max':>20s}")
    for t0, t1, d, sl, it in res["windows"]:
        print(f"  {t0:4.0f}-{t1:<4.0f} {d:11.3g} {sl:10.3g} {it:20d}")
    return 0


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def main(argv=None) -> int:
    # SIGTERM (a scheduler, `kill`, a CI timeout) stops a campaign the way Ctrl-C does: every finished run
    # stored, the pool shut down (its workers end after their current run), the twin's graph stopped
    signal.signal(signal.SIGTERM, _interrupt)
    parser = build_parser()
    try:
        args = parser.parse_args(sys.argv[1:] if argv is None else argv)
        if args.command is None:
            parser.print_help()
            return 2
        commands = {"run": cmd_run, "plan": cmd_plan, "check": cmd_check, "report": cmd_report}
        return {**commands, "repro": cmd_repro, "twins": cmd_twins}[args.command](args)
    except UsageError as exc:
        return usage_error("campaign", exc)


if __name__ == "__main__":
    sys.exit(main())
