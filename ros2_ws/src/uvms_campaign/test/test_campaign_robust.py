"""The robust-safety claim on a small paired campaign (issue "robust safety", tests): over the CI version
of campaigns/robust.yaml (the envelope's distributions, 6 samples, 5 s), the prioritized rows with the
disturbance observer ("full", derivation notes D26, D27) never violate a bound that the unfiltered
controller ("off") keeps (paired_worse == 0), and the same check run on the paper's rows ("paper") finds
such samples, so it can fail."""

import json
import subprocess
import sys

from testenv import REPO_ROOT

ROOT = REPO_ROOT
ROBUST = ROOT / "campaigns" / "robust.yaml"


def test_full_is_never_worse_than_no_filter_and_the_paper_rows_are(tmp_path):
    out = tmp_path / "robust"
    cmd = [sys.executable, "-m", "uvms_campaign.cli", "run", str(ROBUST), "--out", str(out)]
    cmd += ["--runs", "6", "--set", "duration=5.0", "--quiet"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["completed"] == 24, summary  # 6 samples x 4 labels, none rejected or failed
    assert summary["paired_samples_by_label"]["full"] == 6
    assert summary["paired_worse_by_label"]["full"] == 0, summary["paired_worse_examples"]
    assert summary["paired_worse_by_label"]["paper"] >= 1  # the ablation: the check does fail
