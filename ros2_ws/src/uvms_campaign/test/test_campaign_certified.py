"""The CI version of campaigns/certified.yaml (issue 22, item 5): three of its samples (0, 1, 2; 1 and 2 are
inside the design envelope, 0 is outside: its k leaves k_range) x its two labels, 6 s each, through the
real `campaign` executable, and the graph twin the spec chooses among them (sample 0, robust) for 3 s:

- every robust run inside the envelope is certified in >= 99 % of its cycles and keeps every bound;
- the filter never leaves a bound the unfiltered run keeps (paired_worse 0);
- the twin's graph tau equals its headless twin's to 1e-6 in every period, and their verdicts are equal;
  `campaign twins --explain` on it finds no departure beyond 1e-6, and names an unknown run in one line;
- summary.json carries the Clopper-Pearson 95 % interval of every count; the interval function itself
  against known values;
- each run's current is fraction x the physical limit along its own direction: the stored limit is
  uvms_scenario.physical_limit.limit_amplitude along that direction, recomputed here.

About a minute on 2 cores."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from testenv import REPO_ROOT

from uvms_campaign.current_limit import limit_scenario_source
from uvms_campaign.runner import base_source_of
from uvms_campaign.spec import load_campaign_spec
from uvms_campaign.store import CampaignStore
from uvms_campaign.summary import TWIN_TOL, clopper_pearson, envelope_class
from uvms_scenario.assembly import assemble
from uvms_scenario.physical_limit import limit_amplitude
from uvms_scenario.scenario import scenario_from_dict

CERTIFIED = REPO_ROOT / "campaigns" / "certified.yaml"
SAMPLES = "0-2"
DURATION_S = 6.0
TWIN_S = 3.0


def campaign(*args, timeout=600):
    return subprocess.run(
        [sys.executable, "-m", "uvms_campaign.cli", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def test_clopper_pearson_against_known_values():
    # k = 0 and k = n have closed forms: 1 - (a/2)^(1/n) and (a/2)^(1/n)
    lo, hi = clopper_pearson(0, 10)
    assert (
        lo == 0.0
        and hi == pytest.approx(1.0 - 0.025**0.1, abs=1e-12)
        and hi == pytest.approx(0.30850, abs=5e-6)
    )
    lo, hi = clopper_pearson(10, 10)
    assert hi == 1.0 and lo == pytest.approx(0.025**0.1, abs=1e-12) and lo == pytest.approx(0.69150, abs=5e-6)
    assert clopper_pearson(5, 10) == pytest.approx((0.187086, 0.812914), abs=1e-6)  # the textbook 5/10
    # the campaign's target: 150 of 150 inside runs SAFE bound the rate from below by 97.6 %
    lo150 = clopper_pearson(150, 150)[0]
    assert lo150 == pytest.approx(0.025 ** (1 / 150), abs=1e-12) and lo150 > 0.97
    assert clopper_pearson(121, 121)[0] < 0.97 < clopper_pearson(122, 122)[0]
    assert clopper_pearson(0, 0) is None
    with pytest.raises(ValueError):
        clopper_pearson(3, 2)


def test_ci_version_of_the_certified_campaign(tmp_path):
    out = tmp_path / "certified"
    r = campaign(
        "run", CERTIFIED, "--out", out, "--samples", SAMPLES, "--set", f"duration={DURATION_S}", "--quiet"
    )
    assert r.returncode == 0, r.stdout + r.stderr
    t = campaign("twins", out, "--duration", TWIN_S, "--quiet", "--keep-bags")
    assert t.returncode == 0, t.stdout + t.stderr
    # where the twin departs from its headless run (its kept bag): nowhere beyond the tolerance
    ex = campaign("twins", out, "--explain", "00000-robust")
    assert ex.returncode == 0, ex.stdout + ex.stderr
    assert f"> {TWIN_TOL:g} never" in ex.stdout and "> 1 never" in ex.stdout, ex.stdout
    assert len([ln for ln in ex.stdout.splitlines() if ln.lstrip().startswith("0-5 ")]) == 1, ex.stdout
    bad = campaign("twins", out, "--explain", "09999-robust")
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1, bad.stderr
    assert "no completed run '09999-robust'" in bad.stderr, bad.stderr
    rep = campaign("report", out)
    assert rep.returncode == 0, rep.stdout + rep.stderr
    summary = json.loads((out / "summary.json").read_text())
    with CampaignStore(out, create=False) as store:
        rows = store.rows()
        twins = store.twins()
        base = store.meta("base_source")
    assert len(rows) == 6 and all(r["status"] == "ok" for r in rows), [
        (r["run_id"], r["reason"]) for r in rows
    ]

    # inside / outside: samples 1 and 2 inside, 0 outside (so that neither check below is empty)
    robust = {r["sample_id"]: r for r in rows if r["label"] == "robust"}
    classes = {sid: envelope_class(r) for sid, r in robust.items()}
    assert classes == {0: "outside", 1: "inside", 2: "inside"}, classes
    for sid, r in robust.items():
        if classes[sid] == "inside":
            assert r["certified_fraction"] >= 0.99, (r["run_id"], r["uncertified_s_by_reason"])
            assert r["bounds_kept"] == 1 and r["safe"] == 1, (r["run_id"], r["unsafe_reasons"])
    ev = summary["evidence"]
    assert ev["labels"]["robust"]["inside"]["runs"] == 2 and ev["labels"]["robust"]["outside"]["runs"] == 1
    assert summary["paired_reference"] == "nofilter"
    assert summary["paired_worse"] == 0, summary["paired_worse_examples"]
    assert (
        ev["paired_worse"]["robust"]["all"]["count"] == 0 and ev["paired_worse"]["robust"]["all"]["of"] == 3
    )

    # every count carries its Clopper-Pearson 95 % interval
    for lab, entry in ev["labels"].items():
        for g in ("all", "inside", "outside"):
            for key in ("safe", "bounds_kept", "certified"):
                p = entry[g][key]
                assert p["ci95"] == pytest.approx(list(clopper_pearson(p["count"], p["of"]))), (lab, g, key)
    for g, p in ev["paired_worse"]["robust"].items():
        assert p["ci95"] == pytest.approx(list(clopper_pearson(p["count"], p["of"]))), g
    assert ev["labels"]["robust"]["inside"]["certified_fraction_cycles"] >= 0.99
    assert (
        ev["labels"]["nofilter"]["all"]["certified"]["count"] == 0
    )  # no filter: no certificate (NOT_ROBUST)

    # the graph twin: sample 0's robust run, 3 s, every period, to 1e-6, equal verdicts
    assert [x["run_id"] for x in twins] == ["00000-robust"]
    tw = twins[0]
    assert tw["status"] == "ok", tw["reason"]
    assert tw["periods"] == tw["periods_compared"] == round(TWIN_S * 100)
    assert tw["max_abs_diff"] <= TWIN_TOL and tw["lockstep_timeouts"] == 0, tw
    assert summary["twins"]["agree"]["count"] == 1 and summary["twins"]["verdicts_equal"]["count"] == 1
    assert summary["twins"]["agree"]["ci95"] == pytest.approx(list(clopper_pearson(1, 1)))

    # the current of each run: A sin(omega t + phase) u with A = fraction x limit along u at omega
    spec = load_campaign_spec(CERTIFIED, set_overrides={"duration": DURATION_S})
    assembly = assemble(scenario_from_dict(limit_scenario_source(base_source_of(spec), spec.set), spec.base))
    for r in robust.values():
        ov, draws = json.loads(r["overrides"]), json.loads(r["draws"])
        u = np.array(draws["current.direction"])
        assert np.linalg.norm(u) == pytest.approx(1.0, abs=1e-12)
        a = r["limit_fraction"] * r["limit_mps"]
        assert r["limit_fraction"] == draws["current.fraction"]
        assert ov["current.amplitude"] == pytest.approx(list(a * u), abs=1e-15)
        assert (
            ov["current.phase"] == [draws["current.phase"]] * 3
            and ov["current.omega"] == draws["current.omega"]
        )
        assert ov["current.bias"] == [0.0] * 3 and ov["current.gusts.std"] == [0.0] * 3
    r = robust[1]
    u = np.array(json.loads(r["draws"])["current.direction"])
    assert r["limit_mps"] == limit_amplitude(assembly, u, json.loads(r["draws"])["current.omega"])
    diagonal = limit_amplitude(assembly, np.ones(3) / math.sqrt(3.0), json.loads(r["draws"])["current.omega"])
    assert abs(r["limit_mps"] - diagonal) > 1e-3  # along its own direction, not the diagonal figure
    assert base["name"] == "paper"
    for name in ("evidence.md", "certificate.png", "envelope.png"):
        assert (out / name).is_file(), name
    assert "| robust | inside | 2 |" in (out / "evidence.md").read_text()
