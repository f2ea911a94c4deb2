"""Tests of bagio + analyze (bag_run, metrics, verdict, plots) on synthetic MCAP bags with known values.

write_synthetic_bag() (tests/helpers/synthetic_bag.py) builds a rosbag2 MCAP directory with the real
message types and values chosen so that every report value is known by construction; the expected values
below are computed here independently (plain Python loops), never by calling the analysis code.
"""

import json
import math
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from synthetic_bag import M_HI, M_LO, synthetic_scenario, write_synthetic_bag

from uvms_analysis import analyze, plots
from uvms_analysis.bag_run import load_run
from uvms_analysis.bagio import BagError, make_typestore, open_bag
from uvms_analysis.run_arrays import REQUIRED_TOPICS

# --------------------------------------------------------------------- independent expectations


def pct(values, q):
    """Linear-interpolation percentile (numpy's default definition), written out."""
    v = sorted(values)
    pos = (len(v) - 1) * q / 100.0
    lo = math.floor(pos)
    hi = min(lo + 1, len(v) - 1)
    return v[lo] + (v[hi] - v[lo]) * (pos - lo)


def expected_report(s, f_d=1.0):
    """f_d: a number (N) or a function of the absolute sim time t (s) of a sample (= scenario time)."""
    n = s["n"]
    ratios = []
    for i in range(n):
        f_d_i = f_d(int(s["stamp"][i]) / 1e9) if callable(f_d) else f_d
        e_f_true = s["f"][i] - f_d_i  # e_f from the ground-truth force
        ratios.append(e_f_true / M_HI[0] if e_f_true >= 0 else -e_f_true / M_LO[0])
        for j in range(1, 6):
            e = s["e"][i][j]
            ratios.append(e / s["e_upper"][i][j] if e >= 0 else -e / s["e_lower"][i][j])
    barriers = [(s["e"][i][j] + M_LO[j]) * (M_HI[j] - s["e"][i][j]) for i in range(n) for j in range(1, 6)]
    for i in range(n):  # e_f from the ground-truth force, as max_error_ratio
        e_f_true = s["f"][i] - (f_d(int(s["stamp"][i]) / 1e9) if callable(f_d) else f_d)
        barriers.append((e_f_true + M_LO[0]) * (M_HI[0] - e_f_true))
    st = [int(x) for x in s["stamp"]]
    wl = [int(x) for x in s["wall"]]
    tau_log = [wl[i] + int(s["latency_ns"][i]) for i in range(n)]
    d_sim = [(st[i + 1] - st[i]) / 1e6 for i in range(n - 1)]
    d_wall = [(tau_log[i + 1] - tau_log[i]) / 1e6 for i in range(n - 1)]
    lat = [int(s["latency_ns"][i]) / 1e6 for i in range(n)]
    e2e_ms = [float(x) * 1e3 for x in s["e2e_latency"] if x == x]  # NaN (no source timestamp) left out
    us = [float(x) * 1e6 for x in s["solve_time"]]
    compute_ms = [float(x) * 1e3 for x in s["compute_time"]]
    return {
        "duration_s": (st[-1] - st[0]) / 1e9,
        "force_min_N": min(s["f"]),
        "force_max_N": max(s["f"]),
        "contact_lost": not all(s["in_contact"]),
        "max_error_ratio": max(ratios),
        "min_barrier": min(barriers),
        "max_xi": max(abs(x) for row in s["xi"] for x in row),
        "qp_solves": n,
        "qp_infeasible": sum(1 for ok in s["qp_ok"] if not ok),
        "slack_max": max(abs(x) for row in s["slack"] for x in row),
        "qp_solve_us_p50": pct(us, 50),
        "qp_solve_us_p99": pct(us, 99),
        "tau_rate_hz": (n - 1) / ((st[-1] - st[0]) / 1e9),
        "tau_period_ms_p99": pct(d_sim, 99),
        "tau_max_gap_ms": max(d_sim),
        "tau_rate_hz_wall": (n - 1) / ((tau_log[-1] - tau_log[0]) / 1e9),
        "tau_period_ms_p99_wall": pct(d_wall, 99),
        "tau_max_gap_ms_wall": max(d_wall),
        "e2e_latency_log_ms_p50": pct(lat, 50),
        "e2e_latency_log_ms_p99": pct(lat, 99),
        "e2e_latency_ms_p50": pct(e2e_ms, 50),
        "e2e_latency_ms_p99": pct(e2e_ms, 99),
        "e2e_latency_ms_max": max(e2e_ms),
        "e2e_latency_ms_min": min(e2e_ms),
        "torque_compute_ms_p50": pct(compute_ms, 50),
        "torque_compute_ms_p99": pct(compute_ms, 99),
    }


def dir_listing(p):
    return sorted(str(x.relative_to(p)) for x in Path(p).rglob("*"))


# ----------------------------------------------------------------------------------------- tests


@pytest.fixture
def good_bag(tmp_path):
    p = tmp_path / "20250101-120000_synthetic"
    s = write_synthetic_bag(p)
    return p, s


def test_report_values_match_independent_computation(good_bag, capsys):
    p, s = good_bag
    assert analyze.main([str(p)]) == 0
    rep = json.loads((p / "report.json").read_text())
    exp = expected_report(s)
    for k, v in exp.items():
        assert rep[k] == pytest.approx(v, rel=1e-9, abs=1e-9), k
    # values chosen by construction
    assert rep["force_min_N"] == pytest.approx(0.40) and rep["force_max_N"] == pytest.approx(1.40)
    assert rep["max_error_ratio"] == pytest.approx(0.9)  # e_y = -0.09 against Mlo_y = 0.1
    assert rep["max_xi"] == pytest.approx(0.93)
    assert rep["tau_max_gap_ms"] == pytest.approx(40.0)  # 3 missing cycles at 10 ms
    assert rep["e2e_latency_matched"] == s["n"] and rep["e2e_latency_unmatched"] == 0
    assert rep["scenario"] == "synthetic"
    assert rep["safe"] is True and rep["unsafe_reasons"] == []
    assert rep["degraded_s"] == 0.0  # no cycle relaxed a CBF row
    # the bag's scenario.yaml (paper.yaml, 2 s, named synthetic) validates: f_d(t) = 1 N from it
    assert rep["f_d_N"] == rep["f_d_min_N"] == rep["f_d_max_N"] == 1.0
    assert rep["warnings"] == [] and rep["k_outside_range"] is False
    assert rep["message_counts"]["/uvms/tau"] == s["n"]
    assert rep["message_counts"]["/uvms/wrench"] == s["n"]
    for fig in plots.FIGURES:
        assert (p / fig).stat().st_size > 1000, fig
    out = capsys.readouterr().out
    assert "VERDICT: SAFE" in out and "max_error_ratio" in out
    assert not [x for x in p.iterdir() if x.name.startswith(".uvms-analysis-")]


@pytest.mark.parametrize(
    "kw,reason",
    [
        (dict(contact_lost_at=33), "contact_lost"),
        (dict(force_min=0.15), "force_min_N"),
        (dict(force_max=1.85), "force_max_N"),
        (dict(error_peak=(2, 0.1)), "max_error_ratio"),  # e_z == Mhi_z: ratio exactly 1
        (dict(force_max=1.5), "max_error_ratio"),  # true e_f == Mhi_f: ratio exactly 1
        (dict(xi_peak=(3, 1.2)), "max_xi"),
        (dict(qp_fail_at=(10, 11)), "qp_infeasible"),
        (dict(slack_at=(5, 1e-6)), "slack_max"),
    ],
)
def test_each_unsafe_condition_flips_verdict(tmp_path, kw, reason):
    p = tmp_path / "bag"
    s = write_synthetic_bag(p, **kw)
    assert analyze.main([str(p), "--no-plots", "--quiet"]) == 0
    rep = json.loads((p / "report.json").read_text())
    assert rep["safe"] is False
    assert any(reason in r for r in rep["unsafe_reasons"]), rep["unsafe_reasons"]
    # time degraded: the cycles with a relaxed row x the median period (10 ms); one cycle with slack
    assert rep["degraded_s"] == pytest.approx(rep["slack_cycles"] * 0.01, rel=1e-9)
    assert (rep["degraded_s"] > 0) is ("slack_at" in kw)
    exp = expected_report(s)
    for k in (
        "contact_lost",
        "force_min_N",
        "force_max_N",
        "max_error_ratio",
        "max_xi",
        "qp_infeasible",
        "slack_max",
        "min_barrier",
    ):
        assert rep[k] == pytest.approx(exp[k]), k
    if kw.get("error_peak"):
        assert rep["min_barrier"] == pytest.approx(0.0, abs=1e-12)
    assert analyze.main([str(p), "--no-plots", "--quiet", "--fail-unsafe"]) == 3


def test_missing_scenario_force_limits_is_not_safe(tmp_path):
    p = tmp_path / "bag"
    write_synthetic_bag(p, scenario=None)
    assert analyze.main([str(p), "--no-plots", "--quiet"]) == 0
    rep = json.loads((p / "report.json").read_text())
    assert rep["safe"] is False and any("f_min" in r for r in rep["unsafe_reasons"])
    assert rep["max_error_ratio"] == pytest.approx(0.9)  # bounds from the status messages
    assert any("scenario.yaml" in w for w in rep["warnings"])
    assert rep["f_d_N"] is None and rep["f_d_min_N"] is None and rep["f_d_max_N"] is None
    assert any("f_d unknown" in w for w in rep["warnings"])


def test_a_scenario_that_does_not_validate_is_unknown_and_not_safe(tmp_path):
    """scenario.yaml present but not a valid scenario (here: no contact, trajectory, ... sections): the
    analysis reads the scenario only through the typed Scenario, so f_d(t), the force limits and bounds
    are unknown, a warning says why, and the run is UNSAFE (unknown force limits) though every recorded
    value is inside the status bounds."""
    p = tmp_path / "bag"
    partial = {
        "name": "synthetic",
        "duration": 2.0,
        "force": {"f0": 0.45, "f_d": 1.0, "f_min": 0.2, "f_max": 1.8},
    }
    write_synthetic_bag(p, scenario=partial)
    assert analyze.main([str(p), "--no-plots", "--quiet"]) == 0
    rep = json.loads((p / "report.json").read_text())
    assert any("does not validate" in w and "scenario parameters unknown" in w for w in rep["warnings"])
    assert rep["f_min_N"] is None and rep["f_max_N"] is None and rep["f_d_N"] is None
    assert rep["scenario"] == p.name  # no scenario name: the bag's
    assert rep["safe"] is False and rep["unsafe_reasons"] == [
        "force limits f_min/f_max unknown (no valid scenario)"
    ]
    assert rep["max_error_ratio"] == pytest.approx(0.9)  # bounds from the status messages


@pytest.mark.parametrize("f_d,f0,safe", [(1.0, 0.45, True), (1.2, 0.6, False)])
def test_report_judges_against_the_scenario_f_d(tmp_path, f_d, f0, safe):
    """Same recorded run, scenario.yaml = paper.yaml with another constant f_d: the true-force error is
    judged against the file's f_d. With f_d = 1.2 N the sample f = 0.40 N is 0.8 N below it, beyond
    Mlo_f = 0.7 N (ratio 8/7): UNSAFE; with f_d = 1 N the run is SAFE (largest ratio 0.9, from e_y)."""
    p = tmp_path / "bag"
    s = write_synthetic_bag(p, scenario=synthetic_scenario("paper", f_d=f_d, f0=f0))
    assert analyze.main([str(p), "--no-plots", "--quiet"]) == 0
    rep = json.loads((p / "report.json").read_text())
    exp = expected_report(s, f_d=f_d)
    assert rep["max_error_ratio"] == pytest.approx(exp["max_error_ratio"], rel=1e-12)
    assert rep["max_error_ratio"] == pytest.approx(0.9 if safe else 0.8 / 0.7, rel=1e-12)
    assert rep["f_d_N"] == rep["f_d_min_N"] == rep["f_d_max_N"] == f_d
    assert rep["scenario"] == "paper" and rep["safe"] is safe
    assert any("max_error_ratio" in r for r in rep["unsafe_reasons"]) is not safe
    assert not any("does not validate" in w for w in rep["warnings"]), rep["warnings"]


def test_time_varying_f_d_at_absolute_sim_time(tmp_path, monkeypatch):
    """f_d(t) of the scenario (uvms_scenario.reference.desired_force, here a ramp patched in) is evaluated
    at the samples' absolute sim-time stamps: the synthetic run's stamps start at 100 s, and the ramp
    starts at 100.5 s, so reading the stamps relative to the first one would see f_d = 1 N throughout."""
    from uvms_scenario import reference

    def ramp_t(t):
        return 1.0 + 0.4 * max(t - 100.5, 0.0)

    def ramp(scenario, t):
        return 1.0 + 0.4 * np.clip(np.asarray(t, dtype=float) - 100.5, 0.0, None)

    monkeypatch.setattr(reference, "desired_force", ramp)
    p = tmp_path / "bag"
    s = write_synthetic_bag(p, scenario=synthetic_scenario("paper"))
    assert analyze.main([str(p), "--quiet"]) == 0
    rep = json.loads((p / "report.json").read_text())
    exp = expected_report(s, f_d=ramp_t)
    assert exp["max_error_ratio"] > 1.0  # by construction (late samples far below the ramped f_d)
    assert rep["max_error_ratio"] == pytest.approx(exp["max_error_ratio"], rel=1e-12)
    assert rep["safe"] is False and any("max_error_ratio" in r for r in rep["unsafe_reasons"])
    assert rep["f_d_N"] == 1.0  # at the scenario's t = 0
    assert rep["f_d_min_N"] == 1.0
    assert rep["f_d_max_N"] == pytest.approx(ramp_t(int(s["stamp"][-1]) / 1e9), rel=1e-12)
    # fig2_force draws f_d(t) and f_d(t) - Mlo_f, f_d(t) + Mhi_f at the status stamps
    arrays, params, _ = load_run(p)
    fig, ax = plots.plt.subplots()
    plots.fig_force(ax, arrays, params)
    lines = {ln.get_label(): np.asarray(ln.get_ydata(), dtype=float) for ln in ax.get_lines()}
    plots.plt.close(fig)
    want = np.array([ramp_t(int(x) / 1e9) for x in s["stamp"]])  # ks stamps = the synthetic stamps
    assert np.allclose(lines["f_d(t)"], want, rtol=0, atol=1e-12)
    assert np.allclose(lines["f_d(t) - Mlo_f"], want - M_LO[0], rtol=0, atol=1e-12)
    assert np.allclose(lines["f_d(t) + Mhi_f"], want + M_HI[0], rtol=0, atol=1e-12)
    assert (p / "fig2_force.png").stat().st_size > 1000


def test_out_dir_and_no_plots(good_bag, tmp_path):
    p, _ = good_bag
    before = dir_listing(p)
    out = tmp_path / "new" / "out"
    assert analyze.main([str(p), "--out", str(out), "--no-plots", "--quiet"]) == 0
    assert dir_listing(out) == ["report.json"]
    assert dir_listing(p) == before


def _expect_bag_error(path, capsys, *needles):
    before = dir_listing(path) if Path(path).is_dir() else None
    with pytest.raises(BagError) as ei:
        open_bag(path, required=REQUIRED_TOPICS)
    for nd in needles:
        assert nd in str(ei.value), (nd, str(ei.value))
    assert analyze.main([str(path)]) == 1
    err = capsys.readouterr().err
    assert "Traceback" not in err and needles[0] in err
    if before is not None:
        assert dir_listing(path) == before, "analyze wrote something for a bad bag"


def test_wrong_directory(tmp_path, capsys):
    d = tmp_path / "not_a_bag"
    d.mkdir()
    (d / "notes.txt").write_text("x")
    _expect_bag_error(d, capsys, "not a rosbag2 directory")
    _expect_bag_error(tmp_path / "does_not_exist", capsys, "no such file")


def test_truncated_mcap(good_bag, tmp_path, capsys):
    p, _ = good_bag
    q = tmp_path / "cut"
    shutil.copytree(p, q)
    mcap = next(q.glob("*.mcap"))
    with open(mcap, "r+b") as fh:
        fh.truncate(mcap.stat().st_size // 2)
    _expect_bag_error(q, capsys, "truncated or corrupt")


def test_metadata_missing(good_bag, tmp_path, capsys):
    p, _ = good_bag
    q = tmp_path / "nometa"
    shutil.copytree(p, q)
    (q / "metadata.yaml").unlink()
    _expect_bag_error(q, capsys, "metadata.yaml is missing")


def test_zero_messages(tmp_path, capsys):
    from rosbags.rosbag2 import StoragePlugin, Writer

    ts = make_typestore()
    p = tmp_path / "empty"
    with Writer(p, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        w.add_connection("/uvms/tau", "uvms_msgs/msg/GeneralizedForce", typestore=ts)
    _expect_bag_error(p, capsys, "zero messages")


def test_missing_topics_all_named(tmp_path, capsys):
    p = tmp_path / "partial"
    write_synthetic_bag(p, skip_topics=("/uvms/tau", "/uvms/wrench", "/uvms/controller_status"))
    _expect_bag_error(
        p, capsys, "missing required topic", "/uvms/tau", "/uvms/wrench", "/uvms/controller_status"
    )
    with pytest.raises(BagError) as ei:
        open_bag(p, required=REQUIRED_TOPICS)
    assert "/uvms/contact_true" not in str(ei.value).split("present:")[0]


def test_failure_during_write_leaves_nothing(good_bag, monkeypatch):
    p, _ = good_bag
    before = dir_listing(p)

    def boom(out_dir, *a, **k):
        (Path(out_dir) / "fig2_force.png").write_bytes(b"half")
        raise RuntimeError("plot failed")

    monkeypatch.setattr(plots, "write_run_figures", boom)
    with pytest.raises(RuntimeError):
        analyze.main([str(p), "--quiet"])
    assert dir_listing(p) == before


def test_cli_help_and_usage_errors():
    env = dict(os.environ)
    src = str(Path(__file__).resolve().parents[1])
    env["PYTHONPATH"] = src + os.pathsep + env.get("PYTHONPATH", "")
    r = subprocess.run(
        [sys.executable, "-m", "uvms_analysis.analyze", "--help"], capture_output=True, text=True, env=env
    )
    assert r.returncode == 0 and "examples" in r.stdout and "--no-plots" in r.stdout
    r = subprocess.run(
        [sys.executable, "-m", "uvms_analysis.analyze"], capture_output=True, text=True, env=env
    )
    assert r.returncode == 2
    r = subprocess.run(
        [sys.executable, "-m", "uvms_analysis.analyze", "/nonexistent/bag"],
        capture_output=True,
        text=True,
        env=env,
    )
    assert r.returncode == 1 and "no such file" in r.stderr and "Traceback" not in r.stderr


def test_help_example_echo_safe_is_true(tmp_path):
    """The --help example `analyze bags/run --quiet ... && echo safe`, run as written in a shell (with the
    bag path put in), prints safe for a SAFE bag and nothing for an UNSAFE one; the exit codes are listed."""
    env = dict(os.environ)
    env["PYTHONPATH"] = str(Path(__file__).resolve().parents[1]) + os.pathsep + env.get("PYTHONPATH", "")
    help_text = analyze.build_parser().format_help()
    example = next(ln.strip() for ln in help_text.splitlines() if "&& echo safe" in ln).split("#")[0]
    assert example.startswith("analyze bags/run ")
    for code, meaning in (("0", "analysed"), ("3", "UNSAFE"), ("1", "unreadable"), ("2", "usage")):
        assert re.search(rf"^  {code}  .*{meaning}", help_text, re.M), (code, help_text)
    for name, kw, safe in (("safe", {}, True), ("unsafe", dict(force_max=1.85), False)):
        bag = tmp_path / name
        write_synthetic_bag(bag, **kw)
        cmd = example.replace(
            "analyze bags/run", f"{shlex.quote(sys.executable)} -m uvms_analysis.analyze {bag}"
        )
        r = subprocess.run(["bash", "-c", cmd], capture_output=True, text=True, env=env)
        assert r.stdout.strip() == ("safe" if safe else ""), (name, cmd, r.stdout, r.stderr)
        assert json.loads((bag / "report.json").read_text())["safe"] is safe


def test_a_bag_recorded_under_another_namespace_gives_the_same_report(good_bag, tmp_path):
    p, s = good_bag
    other = tmp_path / "robot2"
    write_synthetic_bag(other, s, namespaces=("/robot2",))
    assert analyze.main([str(p), "--no-plots", "--quiet"]) == 0
    assert analyze.main([str(other), "--no-plots", "--quiet"]) == 0
    rep, rep2 = (json.loads((d / "report.json").read_text()) for d in (p, other))
    assert rep["namespace"] == "/uvms" and rep2["namespace"] == "/robot2"
    assert rep2["message_counts"]["/robot2/tau"] == s["n"] and "/uvms/tau" not in rep2["message_counts"]
    for key in expected_report(s):
        assert rep2[key] == rep[key], key


def test_a_bag_of_two_graphs_needs_the_namespace(good_bag, tmp_path, capsys):
    _, s = good_bag
    both = tmp_path / "both"
    write_synthetic_bag(both, s, namespaces=("/a", "/b"))
    _expect_bag_error(both, capsys, "several namespaces", "/a", "/b", "--namespace")
    assert analyze.main([str(both), "--namespace", "b", "--no-plots", "--quiet"]) == 0
    rep = json.loads((both / "report.json").read_text())
    assert rep["namespace"] == "/b" and rep["safe"] is True
