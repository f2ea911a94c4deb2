"""campaign report (uvms_campaign.summary / report) on synthetic campaign stores whose rows are written by
hand, so that every count is known.

The spec is a real CampaignSpec (load_campaign_spec on a file written here) and the rows go through the real
CampaignStore (initialise, start_session, add), as uvms_campaign.runner writes them. The main campaign:
runs 3 x grid trajectory.period [20, 40] = 6 samples (cell 0: samples 0-2, cell 1: samples 3-5), pairs
cbf / off (off switches all three CBFs off: the reference). Per sample (ratio = max_error_ratio):

  sample  cbf                                   off
  0       ok, safe, ratio 0.5                   ok, violates e_f + f_max, ratio 3.0
  1       ok, safe, ratio 0.4                   ok, safe, ratio 0.9
  2       ok, violates e_f, ratio 1.7           ok, safe, ratio 0.8          <- cbf worse than off
  3       rejected (validator)                  rejected (validator)
  4       error (RuntimeError)                  diverged, contact + e_f + e_z + xi, no ratio
  5       ok, unsafe by slack only, ratio 0.6   not stored (campaign incomplete)

The store records a physical current limit of LIMIT_MPS (m/s), which the summary's within_limit uses.
"""

import json
import math

import pytest

from uvms_analysis.verdict import BOUNDS
from uvms_campaign import cli as campaign_cli
from uvms_campaign.report import json_safe, write_report
from uvms_campaign.sampler import sample
from uvms_campaign.spec import load_campaign_spec
from uvms_campaign.store import CampaignStore, StoreError
from uvms_campaign.summary import current_peak_mps, summarize, within_limit

ALL_BOUNDS = [c.value for c in BOUNDS]
LIMIT_MPS = 0.5
REJECT_REASON = "force.f_max: must exceed f_min"
ERROR_REASON = "RuntimeError: boom"

SPEC_TEXT = """\
base: base.yaml
runs: 3
seed: 7
vary:
  trajectory.period: {grid: [20.0, 40.0]}
  current.amplitude: {uniform: [0.0, 0.4]}
  force.f_d: {choice: [1.0, {type: sine, mean: 1.1, amplitude: 0.15, omega: 0.3}]}
  contact.k: {loguniform: [0.5, 2.0], size: 3}
pair:
  cbf: {}
  off: {kinematic_cbf: false, velocity_cbf: false, energy_cbf: false}
"""
# hand-made draws in the shapes the sampler records: grid value, float, choice index (non-numeric
# options), a list of 3 independent draws
AMPLITUDE = [0.05, 0.10, 0.30, 0.20, 0.35, 0.15]
F_D_INDEX = [0, 1, 0, 1, 1, 0]
CONTACT_K = [
    [0.6, 1.5, 0.9],
    [1.2, 0.7, 0.55],
    [1.9, 1.0, 0.8],
    [0.52, 0.53, 0.54],
    [0.5, 0.6, 0.7],
    [1.1, 1.3, 0.9],
]


def load_spec(tmp_path, text):
    (tmp_path / "base.yaml").write_text("name: dummy\n")
    path = tmp_path / "spec.yaml"
    path.write_text(text)
    return load_campaign_spec(path)


def make_row(sid, label, status, ratio=None, violations=(), safe=None, slack=0.0, reason=None, **extra):
    """A row as uvms_campaign.task.execute returns it (metrics None unless the run ran)."""
    row = {
        "run_id": f"{sid:05d}-{label}",
        "sample_id": sid,
        "cell": sid // 3,
        "label": label,
        "seed": 1000 + sid,
        "status": status,
        "reason": reason,
        "wall_s": 1.0,
    }
    if status in ("ok", "diverged"):
        row.update(
            force_min_N=0.3,
            force_max_N=1.2,
            max_error_ratio=ratio,
            ratio_f=ratio,
            max_xi=0.5,
            min_barrier=0.1,
            slack_max=slack,
            slack_cycles=int(slack > 0),
            qp_failures=0,
            contact_lost="contact" in (violations or ()),
            k_outside_range=False,
            safe=bool(safe),
            violations=None if violations is None else json.dumps(sorted(violations)),
            unsafe_reasons=json.dumps([] if safe else ["unsafe"]),
            sim_s=10.0,
        )
    elif status == "error":
        row["safe"] = False
    row.update(extra)
    return row


def main_draws(spec, sid):
    return {
        "trajectory.period": 20.0 if sid < 3 else 40.0,
        "current.amplitude": AMPLITUDE[sid],
        "force.f_d": F_D_INDEX[sid],
        "contact.k": CONTACT_K[sid],
    }


MAIN_ROWS = [
    make_row(0, "cbf", "ok", 0.5, [], True),
    make_row(0, "off", "ok", 3.0, ["e_f", "f_max"], False),
    make_row(1, "cbf", "ok", 0.4, [], True),
    make_row(1, "off", "ok", 0.9, [], True),
    make_row(2, "cbf", "ok", 1.7, ["e_f"], False),
    make_row(2, "off", "ok", 0.8, [], True),
    make_row(3, "cbf", "rejected", reason=REJECT_REASON),
    make_row(3, "off", "rejected", reason=REJECT_REASON),
    make_row(4, "cbf", "error", reason=ERROR_REASON),
    make_row(4, "off", "diverged", None, ["contact", "e_f", "e_z", "xi"], False, reason="state not finite"),
    # violations as the task records them: the verdict's conditions, slack included (not a bound)
    make_row(5, "cbf", "ok", 0.6, ["slack"], False, slack=0.3),
]


def build_store(out, spec, rows, draws_of, wall=(1000.0, 8200.0), limit=LIMIT_MPS):
    with CampaignStore(out) as store:
        store.initialise(
            spec.canonical(), spec.digest(), {"name": "dummy"}, [d.key for d in spec.vary], limit
        )
        session = store.start_session(2, None)
        for r in rows:
            store.add(r, session, {"seed": r["seed"]}, draws_of(spec, r["sample_id"]))
        store.finish_session(session)
        with store.db:  # a known wall time: 7200 s
            store.db.execute("UPDATE sessions SET started = ?, finished = ?", wall)


def store_limit(out):
    with CampaignStore(out, create=False) as store:
        return store.meta("current_limit_mps")


@pytest.fixture
def campaign(tmp_path):
    spec = load_spec(tmp_path, SPEC_TEXT)
    out = tmp_path / "camp"
    build_store(out, spec, MAIN_ROWS, main_draws)
    with CampaignStore(out, create=False) as store:
        rows, meta_spec, varied, wall = store.rows(), store.meta("spec"), store.meta("varied"), store.wall_s()
    return out, spec, summarize(rows, meta_spec, varied, wall, store_limit(out))


def test_summary_counts_runs_by_status_against_the_plan(campaign):
    _, _, s = campaign
    assert s["planned"] == 12 and s["samples_planned"] == 6
    assert s["runs"] == 11 and s["missing"] == 1
    assert (s["completed"], s["ok"], s["rejected"], s["errors"], s["diverged"]) == (8, 7, 2, 1, 1)
    assert s["labels"] == ["cbf", "off"]
    assert s["varied"] == ["trajectory.period", "current.amplitude", "force.f_d", "contact.k"]
    assert "1 of 12 planned runs not stored (campaign incomplete)" in s["notes"]


def test_summary_pairs_safe_rate_and_violation_counts(campaign):
    _, _, s = campaign
    cbf, off = s["pairs"]["cbf"], s["pairs"]["off"]
    assert (cbf["runs"], cbf["safe"], cbf["safe_rate"]) == (4, 2, 0.5)
    assert (off["runs"], off["safe"], off["safe_rate"]) == (4, 2, 0.5)
    assert cbf["violations"] == {b: (1 if b == "e_f" else 0) for b in ALL_BOUNDS}
    expected_off = {b: 0 for b in ALL_BOUNDS} | {"e_f": 2, "f_max": 1, "contact": 1, "e_z": 1, "xi": 1}
    assert off["violations"] == expected_off
    assert (cbf["stored"], cbf["rejected"], cbf["errors"], cbf["diverged"]) == (6, 1, 1, 0)
    assert (off["stored"], off["rejected"], off["errors"], off["diverged"]) == (5, 1, 0, 1)
    assert cbf["max_error_ratio"] == pytest.approx({"median": 0.55, "p90": 0.6 + 0.7 * 1.1, "max": 1.7})
    assert off["max_error_ratio"] == pytest.approx({"median": 0.9, "p90": 0.9 + 0.8 * 2.1, "max": 3.0})


def test_paired_worse_counts_samples_where_cbf_violates_a_bound_off_keeps(campaign):
    _, _, s = campaign
    assert s["paired_reference"] == "off"
    assert s["paired_samples"] == 3  # samples 0, 1, 2 (4: cbf error, 5: off missing)
    assert s["paired_worse"] == 1
    assert s["paired_worse_by_label"] == {"cbf": 1}
    assert s["paired_better_by_label"] == {"cbf": 1}  # sample 0: off violates e_f, f_max; cbf keeps them
    assert s["paired_samples_by_label"] == {"cbf": 3}
    assert s["paired_worse_bounds"] == {"cbf": {"e_f": 1}}
    assert s["paired_worse_examples"] == [
        {
            "sample_id": 2,
            "label": "cbf",
            "run_id": "00002-cbf",
            "reference_run_id": "00002-off",
            "bounds": ["e_f"],
        }
    ]


def test_worst_runs_put_diverged_first_then_rank_by_ratio(campaign):
    _, _, s = campaign
    assert [w["run_id"] for w in s["worst"]] == [
        "00004-off",
        "00000-off",
        "00002-cbf",
        "00001-off",
        "00002-off",
        "00005-cbf",
        "00000-cbf",
        "00001-cbf",
    ]
    first = s["worst"][0]
    assert first["status"] == "diverged" and first["max_error_ratio"] is None
    assert first["violations"] == ["contact", "e_f", "e_z", "xi"]
    assert first["draws"] == main_draws(None, 4)
    w5 = next(w for w in s["worst"] if w["run_id"] == "00005-cbf")
    assert (w5["label"], w5["sample_id"], w5["slack_max"], w5["safe"], w5["violations"]) == (
        "cbf",
        5,
        0.3,
        False,
        [],
    )
    assert (w5["force_min_N"], w5["force_max_N"], w5["max_error_ratio"]) == (0.3, 1.2, 0.6)


def test_rejected_and_error_reasons_are_counted(campaign):
    _, _, s = campaign
    assert s["rejected_reasons"] == [{"reason": REJECT_REASON, "count": 2}]
    assert s["error_reasons"] == [{"reason": ERROR_REASON, "count": 1}]


def test_runs_per_hour_uses_session_wall_time_and_digest_matches_the_spec(campaign):
    _, spec, s = campaign
    assert s["wall_s"] == 7200.0
    assert s["runs_per_hour"] == pytest.approx(4.0)  # 8 completed runs in 2 h
    assert s["spec_digest"] == spec.digest()  # computed from the stored canonical spec


def test_envelope_bins_categorical_continuous_and_list_draws(campaign):
    _, _, s = campaign
    env = s["envelope"]
    assert list(env) == s["varied"]

    def per_label(key, label, field):
        return [b["labels"][label][field] for b in env[key]["bins"]]

    period = env["trajectory.period"]
    assert period["kind"] == "categorical" and [b["label"] for b in period["bins"]] == ["20", "40"]
    assert [b["runs"] for b in period["bins"]] == [6, 2]
    assert per_label("trajectory.period", "cbf", "runs") == [3, 1]
    assert per_label("trajectory.period", "cbf", "safe") == [2, 0]
    assert per_label("trajectory.period", "off", "safe_rate") == pytest.approx([2 / 3, 0.0])

    fd = env["force.f_d"]
    assert fd["kind"] == "categorical"
    assert [b["label"] for b in fd["bins"]] == ["choice 0: 1.0", "choice 1"]
    assert per_label("force.f_d", "cbf", "runs") == [3, 1]
    assert per_label("force.f_d", "cbf", "safe") == [1, 1]
    assert per_label("force.f_d", "off", "runs") == [2, 2]
    assert per_label("force.f_d", "off", "safe") == [1, 1]

    amp = env["current.amplitude"]  # 5 completed samples, 5 distinct draws: one sample per bin
    assert amp["kind"] == "continuous" and len(amp["bins"]) == 5 and not amp["log_x"]
    assert amp["edges"][0] == 0.05 and amp["edges"][-1] == 0.35
    assert per_label("current.amplitude", "cbf", "runs") == [1, 1, 1, 1, 0]  # 0.05 0.10 0.15 0.30 0.35
    assert per_label("current.amplitude", "cbf", "safe_rate") == [1.0, 1.0, 0.0, 0.0, None]
    assert per_label("current.amplitude", "off", "safe_rate") == [0.0, 1.0, None, 1.0, 0.0]

    k = env["contact.k"]  # x = max |entry| of the three draws: 1.5, 1.2, 1.9, 0.7, 1.3 (sample 3 rejected)
    assert k["kind"] == "continuous" and k["log_x"] and k["x_label"] == "max |entry| of the draws"
    assert k["edges"][0] == 0.7 and k["edges"][-1] == 1.9
    assert per_label("contact.k", "off", "runs") == [1, 1, 0, 1, 1]  # 0.7 1.2 1.3 1.5 1.9
    assert per_label("contact.k", "cbf", "runs") == [0, 1, 1, 1, 1]


def test_envelope_reads_the_varied_column_when_draws_json_lacks_the_key():
    spec = {
        "runs": 2,
        "vary": [{"key": "a.b", "law": "uniform", "args": [0.0, 1.0], "size": 2, "same": False}],
        "pair": {"run": {}},
    }
    common = {"label": "run", "status": "ok", "violations": "[]"}
    rows = [
        {**common, "run_id": "00000-run", "sample_id": 0, "safe": 1, "draws": "{}", "a.b": "[0.25, -0.75]"},
        {**common, "run_id": "00001-run", "sample_id": 1, "safe": 0, "draws": None, "a.b": "[0.5, 0.1]"},
    ]
    s = summarize(rows, spec, ["a.b"], 0.0, None)
    assert s["envelope"]["a.b"]["edges"] == [0.5, 0.625, 0.75]  # max |entry|: 0.75 and 0.5
    assert [b["labels"]["run"]["safe"] for b in s["envelope"]["a.b"]["bins"]] == [0, 1]
    assert s["runs_per_hour"] is None  # no wall time
    assert s["worst"][0]["draws"] == {"a.b": [0.25, -0.75]}


def test_write_report_writes_summary_pngs_and_table_atomically(campaign):
    out, _, expected = campaign
    summary, files = write_report(out)
    names = ["summary.json", "envelope.png", "worst_ratio.png", "worst10.md", "evidence.md"]
    assert files == [str(out / n) for n in names]
    for n in ("envelope.png", "worst_ratio.png"):
        data = (out / n).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000, n
    assert not [p.name for p in out.iterdir() if p.name.endswith(".tmp")]

    def no_constants(name):
        raise ValueError(f"non-standard JSON constant {name}")

    doc = json.loads((out / "summary.json").read_text(), parse_constant=no_constants)
    assert doc == summary
    assert summary["sessions"] == 1
    assert {k: v for k, v in summary.items() if k != "sessions"} == json.loads(json.dumps(expected))


def test_worst10_markdown_lists_the_worst_runs_and_the_repro_command(campaign):
    out, _, _ = campaign
    write_report(out)
    text = (out / "worst10.md").read_text()
    table = [ln for ln in text.splitlines() if ln.startswith("| ") and not ln.startswith("| #")]
    assert [ln.split(" | ")[1] for ln in table] == [
        "00004-off",
        "00000-off",
        "00002-cbf",
        "00001-off",
        "00002-off",
        "00005-cbf",
        "00000-cbf",
        "00001-cbf",
    ]
    assert table[0].split(" | ")[2:9] == ["off", "diverged", "-", "0.3", "1.2", "0", "contact, e_f, e_z, xi"]
    assert "force.f_d=choice 1; contact.k=[0.5, 0.6, 0.7]" in table[0]
    assert f"`campaign repro {out} RUN_ID`" in text
    assert f"`campaign repro {out} 00004-off`" in text


def test_cli_report_prints_the_summary_line(campaign, capsys):
    out, _, _ = campaign
    assert campaign_cli.main(["report", str(out)]) == 0
    text = capsys.readouterr().out
    assert (
        "campaign report: 8/11 runs completed, 2 rejected, 1 errors; cbf: 2/4 safe (50.0 %), "
        "off: 2/4 safe (50.0 %); paired_worse 1"
    ) in text
    assert f"wrote {out / 'summary.json'}" in text


NO_REF_SPEC = """\
base: base.yaml
runs: 12
seed: 3
vary:
  current.amplitude: {uniform: [0.0, 0.4]}
  contact.k: {loguniform: [0.5, 2.0], size: 3}
pair:
  cbf: {}
  nokin: {kinematic_cbf: false}
"""


def test_no_reference_pair_gives_paired_worse_none_and_caps_worst_at_ten(tmp_path):
    spec = load_spec(tmp_path, NO_REF_SPEC)
    rows = []
    for i in range(12):
        cbf_ratio = 50.0 if i == 1 else (i + 1) / 10
        extra = {"force_max_N": math.inf} if i == 2 else {}
        rows.append(make_row(i, "cbf", "ok", cbf_ratio, [], True, **extra))
        if i == 0:  # diverged with a ratio and no recorded violations
            rows.append(make_row(i, "nokin", "diverged", 0.2, None, False))
        else:
            rows.append(make_row(i, "nokin", "ok", (i + 1) / 20 + 0.001, [], True))
    out = tmp_path / "camp"
    build_store(out, spec, rows, lambda sp, sid: dict(sample(sp, sid).draws))
    summary, files = write_report(out)

    assert summary["paired_reference"] is None and summary["paired_worse"] is None
    assert summary["paired_worse_by_label"] is None and summary["paired_better_by_label"] is None
    assert any(n.startswith("no pair sets kinematic.cbf_enabled") for n in summary["notes"])
    assert "1 completed run(s) without recorded violations count as violating every bound" in summary["notes"]
    assert summary["pairs"]["nokin"]["violations"] == dict.fromkeys(ALL_BOUNDS, 1)
    assert (summary["completed"], summary["planned"], summary["missing"]) == (24, 24, 0)
    assert [w["run_id"] for w in summary["worst"]] == [
        "00000-nokin",  # diverged (ratio 0.2) ranks before the ok run with ratio 50
        "00001-cbf",
        "00011-cbf",
        "00010-cbf",
        "00009-cbf",
        "00008-cbf",
        "00007-cbf",
        "00006-cbf",
        "00011-nokin",  # 0.601
        "00005-cbf",  # 0.6
    ]
    assert summary["worst"][0]["violations"] == ALL_BOUNDS and summary["worst"][0]["max_error_ratio"] == 0.2
    doc = json.loads((out / "summary.json").read_text())
    assert [w["run_id"] for w in doc["worst"]] == [w["run_id"] for w in summary["worst"]]
    with CampaignStore(out, create=False) as store:
        assert store.row("00002-cbf")["force_max_N"] == math.inf  # stored as inf, reported as null
    assert "00002-cbf" not in [w["run_id"] for w in summary["worst"]]
    # envelope from the sampler's own draws: list draws binned by max |entry|
    xs = sorted(max(abs(v) for v in sample(spec, i).draws["contact.k"]) for i in range(12))
    k = summary["envelope"]["contact.k"]
    assert k["edges"][0] == pytest.approx(xs[0]) and k["edges"][-1] == pytest.approx(xs[-1])
    assert len(k["bins"]) == 8 and sum(b["labels"]["cbf"]["runs"] for b in k["bins"]) == 12
    amp = summary["envelope"]["current.amplitude"]
    assert len(amp["bins"]) == 8 and sum(b["runs"] for b in amp["bins"]) == 24
    assert [f.rsplit("/", 1)[1] for f in files] == [
        "summary.json",
        "envelope.png",
        "worst_ratio.png",
        "worst10.md",
        "evidence.md",
    ]


def test_inf_in_a_row_becomes_null_in_summary_json(tmp_path):
    spec = load_spec(tmp_path, NO_REF_SPEC.replace("runs: 12", "runs: 1"))
    rows = [make_row(0, "cbf", "ok", math.inf, ["e_f"], False, force_max_N=-math.inf)]
    out = tmp_path / "camp"
    build_store(out, spec, rows, lambda sp, sid: dict(sample(sp, sid).draws))
    write_report(out)

    def no_constants(name):
        raise ValueError(f"non-standard JSON constant {name}")

    doc = json.loads((out / "summary.json").read_text(), parse_constant=no_constants)
    w = doc["worst"][0]
    assert w["run_id"] == "00000-cbf" and w["max_error_ratio"] is None and w["force_max_N"] is None
    assert doc["pairs"]["cbf"]["max_error_ratio"] is None  # no finite ratio


def test_zero_completed_runs_write_summary_and_table_without_figures(tmp_path):
    spec = load_spec(tmp_path, SPEC_TEXT)
    out = tmp_path / "camp"
    rows = [make_row(3, "cbf", "rejected", reason=REJECT_REASON), make_row(4, "cbf", "error", reason="X: y")]
    build_store(out, spec, rows, main_draws)
    summary, files = write_report(out)
    assert files == [str(out / "summary.json"), str(out / "worst10.md"), str(out / "evidence.md")]
    assert not (out / "envelope.png").exists() and not (out / "worst_ratio.png").exists()
    assert "no completed runs: envelope.png and worst_ratio.png not written" in summary["notes"]
    assert (summary["runs"], summary["completed"], summary["rejected"], summary["errors"]) == (2, 0, 1, 1)
    assert summary["pairs"]["cbf"] == {
        "runs": 0,
        "safe": 0,
        "safe_rate": None,
        "violations": dict.fromkeys(ALL_BOUNDS, 0),
        "stored": 2,
        "rejected": 1,
        "errors": 1,
        "diverged": 0,
        "max_error_ratio": None,
    }
    assert summary["paired_reference"] == "off" and summary["paired_worse"] == 0
    assert summary["worst"] == [] and summary["runs_per_hour"] == 0.0
    assert "No completed runs." in (out / "worst10.md").read_text()
    assert json.loads((out / "summary.json").read_text()) == summary


def test_write_report_refuses_a_directory_without_a_campaign_store(tmp_path):
    with pytest.raises(StoreError, match="no campaign.sqlite"):
        write_report(tmp_path / "empty")
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "campaign.sqlite").write_bytes(b"this is not a database" * 100)
    with pytest.raises(StoreError, match="not a (readable )?campaign store"):
        write_report(bad)


def test_json_safe_replaces_nan_and_infinities_with_null():
    assert json_safe({"a": math.nan, "b": [math.inf, (1, -math.inf)], "c": {"d": 2.5, "e": None}}) == {
        "a": None,
        "b": [None, [1, None]],
        "c": {"d": 2.5, "e": None},
    }


def test_within_limit_counts_only_runs_inside_the_fraction_of_the_current_limit_and_k_range():
    def row(label, amp, bias, std, viol, safe, k_out=False, status="ok"):
        ov = {"current.amplitude": [amp] * 3, "current.bias": bias, "current.gusts.std": [std] * 3}
        return {
            "label": label,
            "status": status,
            "overrides": json.dumps(ov),
            "violations": json.dumps(viol),
            "safe": safe,
            "k_outside_range": k_out,
        }

    assert current_peak_mps(
        {"current.amplitude": [0.1] * 3, "current.bias": [0.0, -0.05, 0.02]}
    ) == pytest.approx(0.15)
    assert current_peak_mps({"contact.k": 300.0}) is None
    rows = [
        row("full", 0.30, [0.0, 0.05, 0.0], 0.01, [], True),  # peak 0.38 <= 0.8 x 0.5 = 0.4: counted
        row("off", 0.30, [0.0, 0.05, 0.0], 0.01, ["e_f"], False),
        row("full", 0.30, [0.0, 0.08, 0.0], 0.01, ["xi"], False),  # peak 0.41 > 0.4: not counted
        row("full", 0.10, [0.0, 0.0, 0.0], 0.0, ["e_y"], False, k_out=True),  # k outside k_range
        row("full", 0.10, [0.0, 0.0, 0.0], 0.0, ["slack"], False),  # bounds kept, not safe (slack)
        row("full", 0.10, [0.0, 0.0, 0.0], 0.0, [], True, status="rejected"),  # not completed
    ]
    w = within_limit(rows, limit_mps=0.5, fraction=0.8)
    assert w["runs_by_label"] == {
        "full": {"runs": 2, "bounds_kept": 2, "safe": 1},
        "off": {"runs": 1, "bounds_kept": 0, "safe": 0},
    }


def test_the_summary_reads_the_limit_recorded_with_the_campaign(campaign, tmp_path):
    """within_limit is counted against the physical limit the store recorded (no constant): the same rows
    under another recorded limit count other runs; a store without one (made before the limit was
    recorded) gets within_limit null and a note until `campaign run` records it (initialise)."""
    out, spec, s = campaign
    assert s["within_limit"]["limit_mps"] == LIMIT_MPS
    assert s["within_limit"]["runs_by_label"] == {}  # the stored overrides hold no current.amplitude
    # with the amplitude draws as the runs' current (peak = the draw), completed cbf runs: samples 0, 1, 2, 5
    rows = [
        dict(r, overrides=json.dumps({"current.amplitude": AMPLITUDE[r["sample_id"]]})) for r in MAIN_ROWS
    ]
    with CampaignStore(out, create=False) as store:
        meta_spec, varied = store.meta("spec"), store.meta("varied")
    low = summarize(rows, meta_spec, varied, 0.0, 0.15)["within_limit"]  # peak <= 0.12: samples 0, 1
    high = summarize(rows, meta_spec, varied, 0.0, 0.5)["within_limit"]  # peak <= 0.4: samples 0, 1, 2, 5
    assert low["limit_mps"] == 0.15 and high["limit_mps"] == 0.5
    assert low["runs_by_label"]["cbf"]["runs"] == 2 and high["runs_by_label"]["cbf"]["runs"] == 4
    old = tmp_path / "old"
    build_store(old, spec, MAIN_ROWS, main_draws, limit=None)
    summary, _ = write_report(old)
    assert summary["within_limit"] is None
    assert (
        "no physical current limit recorded with the campaign: within_limit not computed" in summary["notes"]
    )
    with CampaignStore(old) as store:
        store.initialise(spec.canonical(), spec.digest(), {"name": "dummy"}, [d.key for d in spec.vary], 0.42)
    assert write_report(old)[0]["within_limit"]["limit_mps"] == 0.42
