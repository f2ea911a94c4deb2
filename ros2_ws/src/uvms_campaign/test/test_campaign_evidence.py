"""The evidence campaign's pieces, pure and fast (issue 22, item 5): the along_limit law and the twins section
of the spec (and their one-line errors), the sampler's current along a random direction, the store's new
columns on an old store, the summary's envelope classes, counts and paired-worse split, the twins'
agreement, and the tau comparison of a twin."""

import json
import math
import sqlite3
import textwrap

import numpy as np
import pytest

from uvms_campaign.sampler import resolve, run_overrides, sample
from uvms_campaign.spec import ALONG_LIMIT_RECORDED, CampaignError, Law, load_campaign_spec
from uvms_campaign.store import FIXED_COLUMNS, CampaignStore
from uvms_campaign.summary import (
    clopper_pearson,
    envelope_class,
    evidence,
    twin_agrees,
    twins_summary,
    vary_entries,
)
from uvms_campaign.twins import compare_tau
from uvms_scenario.scenario import resolve_scenario_path

PAPER = resolve_scenario_path("paper")
SPEC = f"""\
base: {PAPER}
runs: 40
seed: 3
set: {{duration: 1.0}}
vary:
  current:
    along_limit:
      fraction: {{uniform: [0.0, 1.2]}}
      omega: {{uniform: [0.1, 0.6]}}
  contact.k: {{loguniform: [0.75, 1.6], times: 270.0}}
pair:
  robust: {{}}
  nofilter: {{kinematic_cbf: false, velocity_cbf: false, energy_cbf: false}}
twins: {{every: 10, labels: [robust]}}
"""


def _spec(tmp_path, text=SPEC):
    p = tmp_path / "spec.yaml"
    p.write_text(textwrap.dedent(text))
    return load_campaign_spec(p)


def test_along_limit_parses_into_its_recorded_keys_and_twins(tmp_path):
    spec = _spec(tmp_path)
    d = spec.along_limit
    assert d.law is Law.ALONG_LIMIT and d.key == "current"
    assert spec.recorded_keys == (*ALONG_LIMIT_RECORDED, "contact.k")
    phase = d.args["phase"]  # the default: one uniform phase over a period
    assert phase.law is Law.UNIFORM and phase.args == (0.0, 2.0 * math.pi)
    assert d.args["direction"] == "sphere"
    assert spec.twins.every == 10 and spec.twins.labels == ("robust",)
    assert [i for i in range(spec.samples) if spec.twins.chosen(i)] == [0, 10, 20, 30]
    canon = spec.canonical()
    assert canon["twins"]["every"] == 10 and canon["vary"][0]["args"]["fraction"]["law"] == "uniform"
    json.dumps(canon)  # plain JSON
    assert set(vary_entries(canon)) == {*ALONG_LIMIT_RECORDED, "contact.k"}
    # a spec without the new sections has the canonical keys (and so the digest) it had before them
    old = _spec(
        tmp_path,
        SPEC.replace("twins: {every: 10, labels: [robust]}\n", "").replace(
            "  current:\n    along_limit:\n      fraction: {uniform: [0.0, 1.2]}\n"
            "      omega: {uniform: [0.1, 0.6]}\n",
            "",
        ),
    )
    assert set(old.canonical()) == {"base", "runs", "seed", "set", "vary", "pair"}


OMEGA = "omega: {uniform: [0.1, 0.6]}"


def _al(fields: str, key: str = "current") -> str:
    return f"  {key}:\n    along_limit: {{{fields}}}"


@pytest.mark.parametrize(
    "entry, message",
    [
        (
            _al(f"fraction: {{uniform: [0, 1]}}, {OMEGA}", "current.amplitude"),
            "vary.current.amplitude: along_limit draws the whole current; give it on the key 'current'",
        ),
        (_al("fraction: {uniform: [0, 1]}"), "along_limit needs omega"),
        (_al(f"fraction: {{uniform: [0, 1]}}, {OMEGA}, tilt: 1"), "unknown field(s) ['tilt']"),
        (_al(f"fraction: {{uniform: [-0.1, 1]}}, {OMEGA}"), "along_limit.fraction must be >= 0"),
        (_al(f"fraction: {{normal: [0.5, 0.1]}}, {OMEGA}"), "along_limit.fraction must be >= 0"),
        (_al(f"fraction: {{uniform: [0, 1], size: 3}}, {OMEGA}"), "must be one scalar draw"),
        (_al(f"fraction: {{grid: [0.5]}}, {OMEGA}"), "must be one scalar draw"),
        (
            _al(f"fraction: {{uniform: [0, 1]}}, {OMEGA}, direction: half"),
            "along_limit.direction must be one of ['sphere']",
        ),
        ("  current:\n    along_limit: 0.5", "along_limit needs a mapping"),
        (
            _al(f"fraction: {{uniform: [0, 1]}}, {OMEGA}") + "\n  current.bias: {uniform: [0, 0.1], size: 3}",
            "vary.current.bias: vary.current (along_limit) sets",
        ),
    ],
)
def test_a_malformed_along_limit_entry_is_one_located_line(tmp_path, entry, message):
    text = f"base: {PAPER}\nruns: 2\nvary:\n{entry}\n"
    with pytest.raises(CampaignError) as err:
        _spec(tmp_path, text)
    msg = str(err.value)
    assert "\n" not in msg and message in msg, msg
    line = 6 if "current.bias" in message else 4  # the line of the vary entry the message is about
    assert msg.startswith(f"{tmp_path / 'spec.yaml'}:{line}: "), msg


@pytest.mark.parametrize(
    "twins, message",
    [
        ("{every: 0}", "twins: every must be an integer >= 1"),
        ("{every: 10, labels: [cbf]}", "twins: labels must be a non-empty list of pair labels"),
        ("{every: 10, offset: 10}", "twins: offset must be an integer in 0 .. every - 1"),
        ("{every: 10, duration: -1}", "twins: duration must be a number > 0"),
        ("{every: 10, when: later}", "twins: unknown field(s) ['when']"),
        ("10", "twins: expected a mapping"),
    ],
)
def test_a_malformed_twins_section_is_one_located_line(tmp_path, twins, message):
    text = SPEC.replace("twins: {every: 10, labels: [robust]}", f"twins: {twins}")
    with pytest.raises(CampaignError) as err:
        _spec(tmp_path, text)
    assert message in str(err.value) and f"spec.yaml:{SPEC.count(chr(10))}: " in str(err.value), str(
        err.value
    )


def test_a_set_key_in_the_current_conflicts_with_along_limit(tmp_path):
    text = SPEC.replace("set: {duration: 1.0}", "set: {duration: 1.0, current.phase: [0, 0, 0]}")
    with pytest.raises(CampaignError, match=r"spec.yaml:4: set.current.phase: vary.current \(along_limit\)"):
        _spec(tmp_path, text)


def test_samples_draw_a_unit_direction_and_resolve_to_fraction_times_the_limit(tmp_path):
    spec = _spec(tmp_path)
    drawn = [sample(spec, i) for i in range(spec.samples)]
    assert all(s.open and s.limit_fraction is None for s in drawn)
    assert sample(spec, 7) == drawn[7]  # its own generator: the same draws every time
    us = np.array([s.current.direction for s in drawn])
    assert np.allclose(np.linalg.norm(us, axis=1), 1.0, atol=1e-12)
    assert np.all(us < 0.0, axis=0).sum() == 0 and np.any(us < 0.0) and np.any(us > 0.0)  # both signs
    assert all(0.0 <= s.current.fraction <= 1.2 and 0.1 <= s.current.omega <= 0.6 for s in drawn)
    assert all(0.0 <= s.current.phase <= 2.0 * math.pi for s in drawn)
    with pytest.raises(ValueError, match="needs the limit"):
        run_overrides(spec, drawn[0], "robust")
    s = resolve(drawn[3], 0.8)
    ov = run_overrides(spec, s, "nofilter")
    c = drawn[3].current
    assert s.limit_mps == 0.8 and s.limit_fraction == c.fraction
    assert ov["current.amplitude"] == pytest.approx([c.fraction * 0.8 * x for x in c.direction], abs=1e-15)
    assert np.linalg.norm(ov["current.amplitude"]) == pytest.approx(c.fraction * 0.8)  # the peak speed
    assert ov["current.omega"] == c.omega and ov["current.phase"] == [c.phase] * 3
    assert ov["current.bias"] == [0.0] * 3 and ov["current.gusts.std"] == [0.0] * 3
    assert ov["kinematic.cbf_enabled"] is False
    assert dict(s.draws) == {**c.recorded(), "contact.k": drawn[3].draws["contact.k"]}


def test_an_old_store_gets_the_new_columns_and_its_rows_read_them_as_null(tmp_path):
    spec = _spec(tmp_path)
    old_cols = [
        c for c in FIXED_COLUMNS if c not in ("certified", "limit_fraction", "uncertified_s_by_reason")
    ]
    with CampaignStore(tmp_path) as store:
        store.initialise(spec.canonical(), spec.digest(), {}, spec.recorded_keys, 0.5)
        store.db.execute("DROP TABLE runs")
        store.db.execute(f"CREATE TABLE runs ({', '.join(old_cols)})")  # the table an older version made
        store.db.execute(
            "INSERT INTO runs (run_id, sample_id, label, status) VALUES ('00000-robust', 0, 'robust', 'ok')"
        )
        store.db.commit()
    with CampaignStore(tmp_path) as store:
        assert store.rows()[0].get("certified", "absent") == "absent"  # read as it is
        store.initialise(spec.canonical(), spec.digest(), {}, spec.recorded_keys, 0.5)
        store.add(
            {
                "run_id": "00000-nofilter",
                "sample_id": 0,
                "label": "nofilter",
                "status": "ok",
                "certified": False,
                "limit_fraction": 0.5,
            },
            1,
            {},
            {},
        )
        rows = {r["run_id"]: r for r in store.rows()}
    assert rows["00000-robust"]["certified"] is None and rows["00000-robust"]["limit_fraction"] is None
    assert rows["00000-nofilter"]["certified"] == 0 and rows["00000-nofilter"]["limit_fraction"] == 0.5
    assert envelope_class(rows["00000-robust"]) is None  # unclassified, not inside
    with sqlite3.connect(tmp_path / "campaign.sqlite") as db:
        assert {r[1] for r in db.execute("PRAGMA table_info(limits)")} >= {"key", "limit_mps"}


def _row(sid, label, *, inside=True, safe=True, kept=True, certified=True, fraction=0.5, cycles=100, unc=0):
    return {
        "run_id": f"{sid:05d}-{label}",
        "sample_id": sid,
        "label": label,
        "status": "ok",
        "safe": safe,
        "bounds_kept": kept,
        "violations": json.dumps([] if kept else ["e_f"]),
        "certified": certified,
        "cycles": cycles,
        "uncertified_cycles": unc,
        "uncertified_s_by_reason": json.dumps({"disturbance": unc * 0.01}),
        "current_outside_design": not inside,
        "k_outside_range": False,
        "limit_fraction": fraction,
    }


def test_envelope_classes_counts_and_the_paired_worse_split():
    assert envelope_class(_row(0, "robust")) == "inside"
    assert envelope_class(_row(0, "robust", fraction=0.8)) == "inside"  # at most 80 % of the limit
    assert envelope_class(_row(0, "robust", fraction=0.81)) == "outside"
    assert envelope_class(_row(0, "robust", inside=False)) == "outside"
    assert envelope_class({**_row(0, "robust"), "k_outside_range": True}) == "outside"
    rows = [
        _row(0, "robust"),
        _row(0, "nofilter", certified=False, unc=100),
        _row(1, "robust", certified=False, unc=2),
        _row(1, "nofilter", certified=False, unc=100),
        _row(2, "robust", inside=False, kept=False, safe=False),
        _row(2, "nofilter", inside=False),
        _row(3, "robust", inside=False, kept=False, safe=False),
        _row(3, "nofilter", inside=False, kept=False),
    ]
    ev = evidence(rows, ["robust", "nofilter"], "nofilter")
    inside, outside = ev["labels"]["robust"]["inside"], ev["labels"]["robust"]["outside"]
    assert (inside["runs"], inside["safe"]["count"], inside["certified"]["count"]) == (2, 2, 1)
    assert inside["certified_fraction_cycles"] == pytest.approx(198 / 200)
    assert inside["uncertified_s_by_reason"] == {"disturbance": pytest.approx(0.02)}
    assert inside["not_certified_runs"] == ["00001-robust"]
    assert (outside["runs"], outside["bounds_kept"]["count"]) == (2, 0)
    worse = ev["paired_worse"]["robust"]
    assert (worse["inside"]["count"], worse["inside"]["of"]) == (0, 2)
    assert (worse["outside"]["count"], worse["outside"]["of"], worse["outside"]["samples"]) == (1, 2, [2])
    assert worse["all"]["ci95"] == list(clopper_pearson(1, 4))
    assert "nofilter" not in ev["paired_worse"]


def test_a_twin_agrees_only_with_every_period_within_the_tolerance():
    good = {
        "run_id": "00000-robust",
        "sample_id": 0,
        "status": "ok",
        "periods": 300,
        "periods_compared": 300,
        "max_abs_diff": 1e-13,
        "graph_safe": 1,
        "headless_safe": 1,
        "graph_violations": "[]",
        "headless_violations": "[]",
    }
    assert twin_agrees(good)
    assert not twin_agrees({**good, "max_abs_diff": 2e-6})
    assert not twin_agrees({**good, "periods_compared": 299})
    assert not twin_agrees({**good, "status": "failed"})
    rows = [_row(0, "robust"), _row(0, "nofilter"), _row(1, "robust")]
    spec = {"pair": {"robust": {}, "nofilter": {}}, "twins": {"every": 10, "offset": 0, "labels": ["robust"]}}
    differ = {**good, "run_id": "00010-robust", "sample_id": 10, "graph_safe": 0}
    tw = twins_summary([good, differ], rows, spec)
    assert tw["chosen"] == 1 and tw["run"] == 2 and tw["agree"]["count"] == 2
    assert tw["verdicts_equal"]["count"] == 1 and tw["verdicts_differ"] == ["00010-robust"]


def test_compare_tau_counts_missing_periods_and_the_largest_difference():
    t = np.arange(5) * 0.01
    tau = np.arange(50, dtype=float).reshape(5, 10)
    rec = {k: tau[k].copy() for k in range(5) if k != 3}
    rec[1][4] += 2.5e-7
    assert compare_tau(rec, t, tau, 100.0) == (5, 4, pytest.approx(2.5e-7))
