"""The `physical_limit` executable (uvms_campaign.physical_limit_cli): the markdown table and the JSON
numbers of derivation note D23, --help, and one-line errors with exit code 2 on bad input."""

import json
import subprocess
import sys

import pytest

from uvms_campaign import physical_limit_cli as cli
from uvms_scenario import physical_limit as pl
from uvms_scenario.assembly import assemble
from uvms_scenario.scenario import load_scenario


def test_table_and_json_hold_the_library_numbers(tmp_path, capsys):
    out = tmp_path / "limit.json"
    assert cli.main(["--omega", "0.5", "--tol", "1e-3", "--json", str(out)]) == 0
    table = capsys.readouterr().out
    assert "| steady +x | 0 |" in table and "| A sin(wt) (1,1,1), w = 0.5 | 0.5 |" in table
    data = json.loads(out.read_text())
    assert data["scenario"] == "paper" and data["f_d"] == 1.0
    assert [r["omega"] for r in data["rows"]] == [0.0] * 8 + [0.5]
    problem = pl.problem_of(assemble(load_scenario("paper")))
    row = data["rows"][0]
    assert row["direction_I"] == [1.0, 0.0, 0.0]
    assert row["amplitude"] == pl.limit(problem, (1.0, 0.0, 0.0), 0.0, tol=1e-3).amplitude
    assert row["binding"] == "thrusters" and set(row["parts_above_limit"]) == {
        "drag",
        "munk",
        "inertia",
        "restoring",
        "contact",
    }
    assert data["zero_current"]["thrust_margin"] > 0.0


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--scenario", "no_such_scenario"], "no_such_scenario"),
        (["--omega", "-1"], "--omega"),
        (["--omega", "abc"], "invalid float value"),
        (["--f-d", "nan"], "--f-d"),
        (["--phases", "3"], "--phases"),
        (["--tol", "0"], "--tol"),
        (["--json", "/no/such/dir/x.json"], "--json"),
        (["--bogus"], "unrecognized arguments"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(argv, needle, capsys):
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err and err.startswith("physical_limit: ")


def test_help_of_the_module():
    r = subprocess.run(
        [sys.executable, "-m", "uvms_campaign.physical_limit_cli", "--help"], capture_output=True, text=True
    )
    assert r.returncode == 0
    for word in ("--scenario", "--omega", "--json", "derivation note D23", "exit codes"):
        assert word in r.stdout
