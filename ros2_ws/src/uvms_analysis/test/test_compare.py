"""compare on two synthetic bags (a safe one and one that leaves the error bound and loses contact)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))  # pytest may use importlib mode
from synthetic_bag import write_synthetic_bag
from test_analyze import dir_listing, expected_report

from uvms_analysis import compare


@pytest.fixture
def two_bags(tmp_path):
    a, b = tmp_path / "cbf_on", tmp_path / "cbf_off"
    sa = write_synthetic_bag(a)
    sb = write_synthetic_bag(b, error_peak=(2, 0.15), contact_lost_at=50, seed=2)
    return a, sa, b, sb


def test_compare_table_json_and_plots(two_bags, tmp_path, capsys):
    a, sa, b, sb = two_bags
    before_a, before_b = dir_listing(a), dir_listing(b)
    out = tmp_path / "cmp"
    assert compare.main([str(a), str(b), "--out", str(out), "--labels", "CBF on", "CBF off"]) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "compare.json",
        "compare_error_ratio.png",
        "compare_errors.png",
        "compare_force.png",
    ]
    doc = json.loads((out / "compare.json").read_text())
    assert doc["labels"] == ["CBF on", "CBF off"]
    ea, eb = expected_report(sa), expected_report(sb)
    for k in ("max_error_ratio", "force_min_N", "tau_max_gap_ms", "e2e_latency_ms_p99"):
        assert doc["a"][k] == pytest.approx(ea[k]) and doc["b"][k] == pytest.approx(eb[k]), k
    assert eb["max_error_ratio"] == pytest.approx(1.5)  # e_z = 0.15 against Mhi_z = 0.1
    assert doc["a"]["safe"] is True and doc["b"]["safe"] is False
    text = capsys.readouterr().out
    line = next(ln for ln in text.splitlines() if ln.startswith("max_error_ratio "))
    assert "0.9" in line and "1.5" in line and "0.6" in line  # A, B and B - A
    assert "message_counts./uvms/tau" in text
    assert "CBF off: UNSAFE" in text and "CBF on: SAFE" in text
    assert dir_listing(a) == before_a and dir_listing(b) == before_b  # nothing written into the bags


def test_table_rows_pure():
    rows = compare.table_rows(
        {"safe": True, "x": 1.0, "message_counts": {"/t": 3}},
        {"safe": False, "x": 3.5, "message_counts": {"/t": 5}},
    )
    d = {k: (a, b, dl) for k, a, b, dl in rows}
    assert d["safe"] == (True, False, None)
    assert d["x"] == (1.0, 3.5, 2.5)
    assert d["message_counts./t"] == (3, 5, 2)


def test_compare_bad_bag_names_which(two_bags, tmp_path, capsys):
    a, _, _, _ = two_bags
    out = tmp_path / "cmp"
    assert compare.main([str(a), str(tmp_path / "nope"), "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "BAG_B" in err and "no such file" in err and "Traceback" not in err
    assert not out.exists()


def test_compare_cli_usage():
    env = dict(os.environ)
    env["PYTHONPATH"] = str(Path(__file__).resolve().parents[1]) + os.pathsep + env.get("PYTHONPATH", "")
    r = subprocess.run(
        [sys.executable, "-m", "uvms_analysis.compare", "--help"], capture_output=True, text=True, env=env
    )
    assert r.returncode == 0 and "examples" in r.stdout
    r = subprocess.run(
        [sys.executable, "-m", "uvms_analysis.compare", "only_one"], capture_output=True, text=True, env=env
    )
    assert r.returncode == 2
