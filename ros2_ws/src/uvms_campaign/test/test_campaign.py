"""Safety campaigns end to end: the `campaign` executable, the local pool against a Dask LocalCluster, a
SIGKILL mid-campaign and its resume, a
SIGTERM that stops the campaign and its workers, the CI version of campaigns/envelope.yaml, and repro.

Runs are short (1.5-3 s of sim time) so that the whole file takes well under a minute on 2 cores."""

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time

import distributed
from testenv import REPO_ROOT

from uvms_campaign.runner import run_campaign
from uvms_campaign.spec import load_campaign_spec
from uvms_campaign.store import CampaignStore
from uvms_headless.loop import run_headless
from uvms_headless.report import headless_report
from uvms_scenario.scenario import load_scenario, resolve_scenario_path

ROOT = REPO_ROOT
ENVELOPE = ROOT / "campaigns" / "envelope.yaml"
PAPER = resolve_scenario_path("paper")
# Columns that depend on when and where a run executed, not on what it computed.
WHERE_AND_WHEN = {"wall_s", "session", "finished_at"}
SUMMARY_KEYS = {
    "runs",
    "completed",
    "rejected",
    "errors",
    "pairs",
    "paired_worse",
    "wall_s",
    "runs_per_hour",
}


def campaign(*args, **kw):
    return subprocess.run(
        [sys.executable, "-m", "uvms_campaign.cli", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=kw.pop("timeout", 600),
        **kw,
    )


def _small_spec(tmp_path, runs=3, duration=1.5, name="small.yaml"):
    p = tmp_path / name
    p.write_text(
        f"base: {PAPER}\nruns: {runs}\nseed: 5\nset: {{duration: {duration}}}\n"
        "vary:\n"
        "  current.amplitude: {uniform: [0.0, 0.3], size: 3, same: true}\n"
        "  sensor.noise_rel: {uniform: [0.0, 0.1]}\n"
        "  force.f_d: {choice: [1.0, 1.5]}\n"  # 1.5 N: f_d + Mhi_f > f_max, rejected
        "  dynamic.delta_bar: {choice: [[10.0, 10.0, 10.0, 1.0, 1.0, 1.0, 0.1, 0.1, 0.1, 0.01]]}\n"
        "pair:\n  cbf: {}\n  off: {kinematic_cbf: false, velocity_cbf: false, energy_cbf: false}\n"
    )
    return p


def _comparable(rows):
    return [{k: v for k, v in r.items() if k not in WHERE_AND_WHEN} for r in rows]


def test_dask_localcluster_rows_equal_the_local_pool_rows(tmp_path):
    spec = load_campaign_spec(_small_spec(tmp_path))
    run_campaign(spec, tmp_path / "local", workers=2, progress=False)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        res = run_campaign(spec, tmp_path / "dask", scheduler=cluster.scheduler_address, progress=False)
    assert res["executed"] == 6
    with (
        CampaignStore(tmp_path / "local", create=False) as a,
        CampaignStore(tmp_path / "dask", create=False) as b,
    ):
        rows_a, rows_b = a.rows(), b.rows()
        assert b.sessions()[0]["scheduler"] == cluster.scheduler_address
    assert len(rows_a) == len(rows_b) == 6
    statuses = {r["status"] for r in rows_a}
    assert "ok" in statuses and "rejected" in statuses  # the spec exercises both paths
    assert _comparable(rows_a) == _comparable(rows_b)  # row by row, every column but where/when


def _wait_for_stored_runs(db, n, proc, timeout_s=300.0):
    """Poll the campaign's store until it holds n runs, the campaign process ended, or timeout_s."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and proc.poll() is None:
        if db.exists():
            with sqlite3.connect(db) as con:
                try:
                    if con.execute("SELECT COUNT(*) FROM runs").fetchone()[0] >= n:
                        return
                except sqlite3.OperationalError:  # table not created yet
                    pass
        time.sleep(0.05)


def test_sigkill_mid_campaign_then_the_same_command_completes_only_the_missing_runs(tmp_path):
    spec = _small_spec(tmp_path, runs=5, duration=3.0)
    out = tmp_path / "c"
    cmd = [sys.executable, "-m", "uvms_campaign.cli", "run", str(spec), "--out", str(out)]
    proc = subprocess.Popen([*cmd, "--workers", "1", "--no-report"], start_new_session=True)
    _wait_for_stored_runs(out / "campaign.sqlite", 3, proc)
    assert proc.poll() is None, "the campaign finished before it could be killed"
    os.killpg(proc.pid, signal.SIGKILL)  # the campaign and its worker, no clean-up of any kind
    proc.wait(timeout=30)
    with CampaignStore(out, create=False) as store:
        first = {r["run_id"]: r for r in store.rows()}
    assert 3 <= len(first) < 10, len(first)
    done = campaign("run", spec, "--out", out, "--workers", "2", "--no-report", "--quiet")
    assert done.returncode == 0, done.stderr
    assert f"{10 - len(first)} run(s) executed, {len(first)} already stored" in done.stdout
    with CampaignStore(out, create=False) as store:
        rows = store.rows()
        sessions = store.sessions()
    ids = [r["run_id"] for r in rows]
    assert len(ids) == len(set(ids)) == 10  # none lost, none duplicated
    assert {r["run_id"] for r in rows if r["session"] == 2} == set(ids) - set(first)
    assert all(r == first[r["run_id"]] for r in rows if r["session"] == 1)  # stored rows untouched
    assert len(sessions) == 2 and sessions[0]["finished"] is None and sessions[1]["finished"] is not None


def _group_alive(pgid):
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


def test_sigterm_mid_campaign_stops_it_and_its_workers_and_keeps_the_finished_runs(tmp_path):
    spec = _small_spec(tmp_path, runs=10, duration=3.0)
    out = tmp_path / "c"
    cmd = [sys.executable, "-m", "uvms_campaign.cli", "run", str(spec), "--out", str(out), "--no-report"]
    # its own process group: the campaign and the pool's workers, nothing else
    proc = subprocess.Popen(
        [*cmd, "--workers", "2"], start_new_session=True, stderr=subprocess.PIPE, text=True
    )
    try:
        _wait_for_stored_runs(out / "campaign.sqlite", 2, proc)
        assert proc.poll() is None, "the campaign finished before it could be stopped"
        proc.send_signal(signal.SIGTERM)  # the campaign's process only, as `kill PID` does
        _, err = proc.communicate(timeout=120)
        assert proc.returncode == 1, err
        assert "interrupted; every finished run is stored" in err and "Traceback" not in err, err
        deadline = time.monotonic() + 60
        while _group_alive(proc.pid) and time.monotonic() < deadline:  # the workers end after their run
            time.sleep(0.1)
        assert not _group_alive(proc.pid), "a worker of the stopped campaign is still running"
    finally:  # a campaign that ignored the signal is not left running
        if _group_alive(proc.pid):
            os.killpg(proc.pid, signal.SIGKILL)
    with CampaignStore(out, create=False) as store:
        assert 2 <= len(store.rows()) < 20


def test_envelope_ci_version_writes_a_complete_summary_and_repro_replays_a_run(tmp_path):
    out = tmp_path / "envelope"
    r = campaign("run", ENVELOPE, "--out", out, "--runs", "6", "--set", "duration=3.0", "--quiet")
    assert r.returncode == 0, r.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert SUMMARY_KEYS <= set(summary), SUMMARY_KEYS - set(summary)
    assert summary["runs"] == 12 and summary["completed"] + summary["rejected"] + summary["errors"] == 12
    assert set(summary["pairs"]) == {"cbf", "off"}
    for label, p in summary["pairs"].items():
        assert {"runs", "safe", "safe_rate", "violations"} <= set(p), label
        assert p["safe_rate"] == (p["safe"] / p["runs"] if p["runs"] else None)
    assert isinstance(summary["paired_worse"], int) and summary["wall_s"] > 0 and summary["runs_per_hour"] > 0
    assert "Traceback" not in r.stderr, r.stderr
    # paired against a label of choice: off against cbf is the reference comparison seen from the other side
    ag = campaign("report", out, "--against", "cbf")
    assert ag.returncode == 0, ag.stderr
    s2 = json.loads((out / "summary.json").read_text())
    off = s2["paired_against"]["groups"]["all"]["off"]
    assert off["worse"]["count"] == s2["paired_better_by_label"]["cbf"]
    assert off["better"]["count"] == s2["paired_worse_by_label"]["cbf"]
    assert off["worse"]["of"] == s2["paired_samples_by_label"]["cbf"]
    assert off["worse"]["count"] + off["better"]["count"] > 0, off  # the check above is not 0 == 0
    assert "## Paired against cbf" in (out / "evidence.md").read_text()
    bad = campaign("report", out, "--against", "nope")
    assert bad.returncode == 2 and bad.stderr.strip().splitlines() == [
        f"campaign: error: {out}: no pair label 'nope' (labels: cbf, off)"
    ], bad.stderr
    for fig in ("envelope.png", "worst_ratio.png"):
        assert (out / fig).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", fig
    # repro: the written scenario file alone replays the run (headless) to the stored numbers
    with CampaignStore(out, create=False) as store:
        row = next(x for x in store.rows() if x["status"] == "ok" and x["label"] == "off")
    rp = campaign("repro", out, row["run_id"], "-o", tmp_path / "run.yaml")
    assert rp.returncode == 0, rp.stderr
    sc = load_scenario(tmp_path / "run.yaml")
    assert sc.kinematic.cbf_enabled is False and sc.duration == 3.0
    _, _, rep = headless_report(run_headless(sc), sc)
    assert rep["max_error_ratio"] == row["max_error_ratio"] and rep["force_max_N"] == row["force_max_N"]


def test_bad_input_gives_one_line_errors_and_exit_2(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(f"base: {PAPER}\nruns: 2\nvary:\n  a.b: {{uniform: [2, 1]}}\n")
    r = campaign("run", bad, "--out", tmp_path / "x")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and f"{bad}:4: vary.a.b" in r.stderr, r.stderr
    r = campaign("repro", tmp_path / "nowhere", "00000-cbf")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "not a campaign directory" in r.stderr
    h = campaign("--help")
    assert h.returncode == 0 and "campaign run" in h.stdout and "resumes" in h.stdout
