"""Campaign spec, sampler and single-run task (uvms_campaign.spec / sampler / task).

Pure parts are checked exactly; the run task on 1 s headless runs."""

import json
import textwrap

import numpy as np
import pytest

from uvms_campaign.rows import RunStatus
from uvms_campaign.runner import base_source_of, plan
from uvms_campaign.sampler import OverrideError, apply_overrides, run_overrides, sample, samples
from uvms_campaign.spec import CampaignError, Law, load_campaign_spec
from uvms_campaign.task import RunTask, execute, metrics_row
from uvms_headless.loop import run_headless
from uvms_scenario.scenario import load_scenario, resolve_scenario_path

PAPER = resolve_scenario_path("paper")

# The issue's example spec, key for key (the base path points at this installation's paper scenario).
ISSUE_EXAMPLE = f"""\
base: {PAPER}   # scenario file, relative to this spec
runs: 1000            # random samples (per grid cell when a grid is present)
seed: 1
set: {{duration: 60.0}} # fixed overrides of dotted scenario keys
vary:                 # dotted scenario key -> distribution
  current.amplitude: {{uniform: [0.0, 0.4], size: 3, same: true}}   # one draw broadcast to 3 entries
  current.omega: {{uniform: [0.1, 0.6]}}
  contact.k: {{loguniform: [150.0, 600.0]}}
  sensor.noise_rel: {{normal: [0.05, 0.02], clip: [0.0, 0.1]}}
  force.f_d.amplitude: {{choice: [0.0, 0.1, 0.3]}}
  trajectory.period: {{grid: [20.0, 40.0]}}       # grid keys form a cartesian product
pair:                 # switch sets run on the same sample and seed
  cbf: {{}}
  off: {{kinematic_cbf: false, velocity_cbf: false, energy_cbf: false}}
"""


def _spec(tmp_path, text, name="spec.yaml", **kw):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return load_campaign_spec(p, **kw)


def test_issue_example_spec_parses_with_its_off_label_and_grid(tmp_path):
    spec = _spec(tmp_path, ISSUE_EXAMPLE)
    assert spec.labels == ("cbf", "off")  # `off:` is a word here, not YAML 1.1's False
    assert dict(spec.pairs["off"]) == {
        "kinematic.cbf_enabled": False,
        "dynamic.velocity_cbf.enabled": False,
        "dynamic.energy_cbf.enabled": False,
    }
    assert [d.law for d in spec.vary] == [
        Law.UNIFORM,
        Law.UNIFORM,
        Law.LOGUNIFORM,
        Law.NORMAL,
        Law.CHOICE,
        Law.GRID,
    ]
    assert spec.cells == 2 and spec.samples == 2000
    assert dict(spec.set) == {"duration": 60.0}


@pytest.mark.parametrize(
    "body, line, words",
    [
        ("vary:\n  a.b: {uniform: [1, 2], normal: [0, 1]}\n", 5, "exactly one of"),
        ("vary:\n  a.b: {gauss: [0, 1]}\n", 5, "unknown field(s) ['gauss']"),
        ("vary:\n  a.b: {loguniform: [0.0, 2.0]}\n", 5, "0 < lo <= hi"),
        ("vary:\n  a.b: {choice: [1, 2], clip: [0, 1]}\n", 5, "clip [lo <= hi] applies to"),
        ("vary:\n  a.b: {uniform: [0, 1], same: true}\n", 5, "same: true needs a size"),
        ("vary:\n  a.b: {uniform: [0, 1], size: 0}\n", 5, "size must be an integer >= 1"),
        ("vary:\n  duration: {uniform: [1, 2]}\n", 5, "also fixed in set"),
        ("pair:\n  cbf: {kinematic_cbf: 0}\n", 5, "switch kinematic_cbf must be true or false"),
        ("repeat: 3\n", 4, "repeat: unknown top-level key"),
        ("vary:\n  seed: {choice: [1, 2]}\n", 5, "vary.seed: every sample draws its own"),
    ],
)
def test_malformed_specs_give_one_line_errors_with_their_line(tmp_path, body, line, words):
    text = f"base: {PAPER}\nruns: 2\nset: {{duration: 1.0}}\n" + body
    with pytest.raises(CampaignError) as exc:
        _spec(tmp_path, text)
    msg = str(exc.value)
    assert "\n" not in msg and words in msg, msg
    assert msg.startswith(f"{tmp_path / 'spec.yaml'}:{line}: "), msg


def test_missing_base_and_bad_runs_are_named(tmp_path):
    with pytest.raises(CampaignError, match="base: scenario file .*nope.yaml does not exist"):
        _spec(tmp_path, "base: nope.yaml\nruns: 2\n")
    with pytest.raises(CampaignError, match="runs: must be an integer >= 1, got 0"):
        _spec(tmp_path, f"base: {PAPER}\nruns: 0\n")


def test_a_sample_depends_only_on_seed_and_id_not_on_the_number_of_runs(tmp_path):
    text = f"base: {PAPER}\nruns: RUNS\nseed: 3\nvary:\n  current.omega: {{uniform: [0.1, 0.6]}}\n"
    small = _spec(tmp_path, text.replace("RUNS", "5"))
    large = _spec(tmp_path, text.replace("RUNS", "50"))
    for i in range(5):
        assert sample(small, i) == sample(large, i)
    assert len({sample(large, i).seed for i in range(50)}) == 50  # every sample its own scenario seed
    other = _spec(tmp_path, text.replace("RUNS", "5").replace("seed: 3", "seed: 4"))
    assert sample(other, 0).draws != sample(small, 0).draws


def test_each_law_draws_what_it_says(tmp_path):
    spec = _spec(
        tmp_path,
        f"""\
        base: {PAPER}
        runs: 4000
        vary:
          a.u: {{uniform: [2.0, 3.0]}}
          a.l: {{loguniform: [0.5, 2.0], times: 270.0}}
          a.n: {{normal: [0.05, 0.02], clip: [0.0, 0.06]}}
          a.c: {{choice: [1.0, {{type: sine}}, 3.0]}}
          a.b: {{uniform: [0.0, 0.4], size: 3, same: true}}
          a.i: {{uniform: [-0.1, 0.1], size: 3}}
          a.t: {{uniform: [0.8, 1.2], times: [10.0, 20.0]}}
        """,
    )
    ss = samples(spec)
    u = np.array([s.draws["a.u"] for s in ss])
    assert u.min() >= 2.0 and u.max() <= 3.0 and abs(u.mean() - 2.5) < 0.02
    lg = np.array([s.draws["a.l"] for s in ss])
    assert lg.min() >= 0.5 and lg.max() <= 2.0 and abs(np.median(np.log(lg))) < 0.05  # log-uniform: median 1
    assert all(s.values["a.l"] == pytest.approx(270.0 * s.draws["a.l"], rel=1e-15) for s in ss)
    n = np.array([s.draws["a.n"] for s in ss])
    assert n.min() >= 0.0 and n.max() == 0.06  # clipped (P(x > 0.06) = 0.31, so the clip is hit)
    c = [s.draws["a.c"] for s in ss]  # non-numeric options: the draw is the index
    assert set(c) == {0, 1, 2}
    assert all(s.values["a.c"] == {"type": "sine"} for s in ss if s.draws["a.c"] == 1)
    b = [s.values["a.b"] for s in ss]
    assert all(len(v) == 3 and v[0] == v[1] == v[2] for v in b)
    i = [s.values["a.i"] for s in ss]
    assert all(len(v) == 3 and len(set(v)) == 3 for v in i) and all(len(s.draws["a.i"]) == 3 for s in ss)
    t = ss[0]
    assert t.values["a.t"] == pytest.approx([10.0 * t.draws["a.t"], 20.0 * t.draws["a.t"]], rel=1e-15)


def test_grid_keys_form_a_cartesian_product_of_cells(tmp_path):
    spec = _spec(
        tmp_path,
        f"""\
        base: {PAPER}
        runs: 3
        vary:
          trajectory.period: {{grid: [20.0, 40.0]}}
          current.omega: {{uniform: [0.1, 0.6]}}
          force.f_d: {{grid: [1.0, 1.1, 1.2]}}
        """,
    )
    assert spec.cells == 6 and spec.samples == 18
    cells = {}
    for s in samples(spec):
        cells.setdefault(s.cell, set()).add((s.values["trajectory.period"], s.values["force.f_d"]))
    assert all(len(v) == 1 for v in cells.values())  # one combination per cell
    assert {next(iter(v)) for v in cells.values()} == {(p, f) for p in (20.0, 40.0) for f in (1.0, 1.1, 1.2)}


def test_overrides_address_list_entries_create_sections_and_delete_keys():
    src = {"current": {"amplitude": [0.1, 0.1, 0.1]}, "force": {"f_d": 1.0}, "dynamic": {"delta_bar": [1.0]}}
    out = apply_overrides(src, {"current.amplitude.1": 0.3, "plant.true_overrides.vehicle.mass": 14.0})
    assert out["current"]["amplitude"] == [0.1, 0.3, 0.1] and src["current"]["amplitude"][1] == 0.1
    assert out["plant"] == {"true_overrides": {"vehicle": {"mass": 14.0}}}
    assert "delta_bar" not in apply_overrides(src, {"dynamic.delta_bar": None})["dynamic"]
    with pytest.raises(OverrideError, match="'force.f_d' is a value"):
        apply_overrides(src, {"force.f_d.amplitude": 0.1})
    with pytest.raises(OverrideError, match="entry 3 outside the list of 3"):
        apply_overrides(src, {"current.amplitude.3": 0.1})


def _tasks(tmp_path, vary="", set_="{duration: 1.0}", runs=1):
    spec = _spec(
        tmp_path,
        f"base: {PAPER}\nruns: {runs}\nset: {set_}\n"
        f"vary:\n{vary or '  current.omega: {uniform: [0.1, 0.2]}'}\n"
        "pair:\n  cbf: {}\n  off: {kinematic_cbf: false, velocity_cbf: false, energy_cbf: false}\n",
    )
    return spec, plan(spec, base_source_of(spec))


def test_pairs_share_sample_and_seed_and_differ_only_by_their_switch_keys(tmp_path):
    spec, tasks = _tasks(tmp_path)
    cbf, off = tasks
    assert (cbf.sample_id, cbf.seed) == (off.sample_id, off.seed) and (cbf.label, off.label) == ("cbf", "off")
    diff = {
        k for k in set(cbf.overrides) | set(off.overrides) if cbf.overrides.get(k) != off.overrides.get(k)
    }
    assert diff == {"kinematic.cbf_enabled", "dynamic.velocity_cbf.enabled", "dynamic.energy_cbf.enabled"}
    assert cbf.overrides["seed"] == cbf.seed == cbf.overrides["current.gusts.seed"]
    assert run_overrides(spec, sample(spec, 0), "off") == dict(off.overrides)


def test_switches_written_as_scenario_keys_run_exactly_as_the_core_switches(tmp_path):
    """The pair's switches are applied as scenario keys (so a repro file replays the run); the same run
    with uvms_cbf_control.core.Switches gives the identical torque sequence."""
    sc = load_scenario("paper_hard").with_overrides({"duration": 3.0})  # a CBF row acts from t ~ 2.5 s
    off_keys = sc.with_overrides(
        {
            "kinematic.cbf_enabled": False,
            "dynamic.velocity_cbf.enabled": False,
            "dynamic.energy_cbf.enabled": False,
        }
    )
    by_keys = run_headless(off_keys)
    by_switches = run_headless(
        sc, switches={"kinematic_cbf": False, "velocity_cbf": False, "energy_cbf": False}
    )
    assert np.array_equal(by_keys.tau, by_switches.tau)
    assert not np.array_equal(by_keys.tau, run_headless(sc).tau)  # the switches change the run


def test_a_sample_the_validator_rejects_is_a_row_with_its_reason(tmp_path):
    _, tasks = _tasks(tmp_path, vary="  force.f_d: {choice: [1.5]}")
    row = execute(tasks[0])
    assert row["status"] == RunStatus.REJECTED.value
    assert "f_d + Mhi_f < f_max fails" in row["reason"] and "\n" not in row["reason"]
    assert row["safe"] is None and row["max_error_ratio"] is None


def test_a_model_override_the_parameter_file_lacks_is_a_rejected_row(tmp_path):
    _, tasks = _tasks(tmp_path, vary="  plant.true_overrides.vehicle.no_such_param: {choice: [1.0]}")
    row = execute(tasks[0])
    assert row["status"] == RunStatus.REJECTED.value and row["safe"] is None
    assert "plant.true_overrides" in row["reason"] and "no_such_param" in row["reason"]


def test_a_run_that_raises_is_a_row_with_its_error(tmp_path, monkeypatch):
    from uvms_campaign import task

    def boom(*args, **kwargs):
        raise RuntimeError("the plant exploded")

    monkeypatch.setattr(task, "run_headless", boom)
    _, tasks = _tasks(tmp_path)
    row = execute(tasks[0])
    assert row["status"] == RunStatus.ERROR.value and row["safe"] is False
    assert "RuntimeError" in row["reason"] and "the plant exploded" in row["reason"]


def test_a_completed_run_row_carries_the_report_metrics(tmp_path):
    _, tasks = _tasks(tmp_path)
    row = execute(tasks[0])
    assert row["status"] == RunStatus.OK.value and row["reason"] is None
    assert row["sim_s"] == pytest.approx(1.0) and row["wall_s"] > 0.0
    assert 0.2 < row["force_min_N"] <= row["force_max_N"] < 1.8
    ratios = [row[f"ratio_{n}"] for n in ("f", "y", "z", "o1", "o2", "o3")]
    assert row["max_error_ratio"] == max(ratios)
    assert row["safe"] is True and row["violations"] == "[]" and row["qp_failures"] == 0


def test_a_row_records_the_verdict_with_the_controllers_conditions():
    """metrics_row takes safe, the violated conditions and the reasons from THE verdict
    (uvms_analysis.verdict), the controller's barrier, slack and QP conditions included: a run that keeps
    every bound but used slack and failed a QP is unsafe with violations ["qp", "slack"]."""
    rep = {
        "contact_lost": False,
        "contact_lost_samples": 0,
        "force_min_N": 0.5,
        "force_max_N": 1.5,
        "f_min_N": 0.2,
        "f_max_N": 1.8,
        "max_error_ratio": 0.5,
        "max_error_ratio_per_coord": dict.fromkeys(("f", "y", "z", "o1", "o2", "o3"), 0.5),
        "max_xi": 0.5,
        "min_barrier": 0.01,
        "slack_max": 0.0,
        "slack_cycles": 0,
        "qp_infeasible": 0,
        "k_outside_range": False,
        "qp_solves": 100,
        "delayed_cycles": 0,
        "late_applications": 0,
    }
    row = metrics_row(rep, 1.0)
    assert row["safe"] is True and row["violations"] == "[]" and row["unsafe_reasons"] == "[]"
    row = metrics_row(dict(rep, slack_max=1e-3, slack_cycles=4, qp_infeasible=1), 1.0)
    assert row["safe"] is False and json.loads(row["violations"]) == ["qp", "slack"]
    assert len(json.loads(row["unsafe_reasons"])) == 2
    bad = dict(rep, force_max_N=2.0, max_xi=1.0, max_error_ratio=1.2)
    bad["max_error_ratio_per_coord"] = dict(rep["max_error_ratio_per_coord"], y=1.2)
    assert json.loads(metrics_row(bad, 1.0)["violations"]) == sorted(["f_max", "xi", "e_y"])


def test_run_task_is_plain_data(tmp_path):
    import pickle

    _, tasks = _tasks(tmp_path)
    assert isinstance(tasks[0], RunTask) and pickle.loads(pickle.dumps(tasks[0])) == tasks[0]


@pytest.mark.parametrize(
    "body, line, words",
    [
        (
            "set: {duration: 1.0, kinematic.gama: 1.0}\n",
            3,
            "set.kinematic.gama: 'kinematic.gama' is not a scenario key",
        ),
        (
            "set: {duration: 1.0}\nvary:\n  current.omga: {uniform: [0.1, 0.2]}\n",
            5,
            "(did you mean 'current.omega'?)",
        ),
        (
            "set: {duration: -1.0}\n",
            3,
            "set.duration: the scenario validator rejects it (parameter 'duration'",
        ),
        (
            "set: {duration: 1.0}\npair:\n  fast: {dynamic.row_set: fastest}\n",
            5,
            "pair.fast: the scenario validator",
        ),
        ("set: {duration: 1.0, current.amplitude.7: 0.1}\n", 3, "entry 7 outside the list of 3"),
        (
            "set: {duration: 1.0}\npair:\n  x: {kinematic_cbf: true, dynamic.rho: [1.0]}\n",
            5,
            "'dynamic.rho' must have 10",
        ),
    ],
)
def test_campaign_check_names_the_spec_line_of_a_key_or_value_that_cannot_run(
    tmp_path, capsys, body, line, words
):
    from uvms_campaign.cli import main

    p = tmp_path / "spec.yaml"
    p.write_text(f"base: {PAPER}\nruns: 2\n" + body)
    assert main(["check", str(p)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"campaign: error: {p}:{line}: ") and words in err, err


def test_campaign_check_accepts_dict_and_list_entry_keys(tmp_path, capsys):
    from uvms_campaign.cli import main

    p = tmp_path / "spec.yaml"
    p.write_text(
        f"base: {PAPER}\nruns: 2\nset: {{duration: 1.0, current.amplitude.1: 0.12}}\n"
        "vary:\n  plant.true_overrides.vehicle.mass: {uniform: [10.0, 12.0]}\n"
    )
    assert main(["check", str(p)]) == 0
    assert capsys.readouterr().out.startswith(f"OK {p}: 2 samples x 1 pair(s) = 2 runs of ")
