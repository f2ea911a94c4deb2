"""The paper scenario as a real node graph (four processes, isolated domain), 30 s of sim time,
checked from the recorded bag with rosbags (not with the project's own analysis code)."""
import numpy as np
import pytest

from graph_harness import read_bag, series, stamp, start_graph, wait_for_exit
from uvms_bringup.topics import PROJECT_TOPICS

DURATION_S = 30.0
# OSQP returns slack values of the order of 1e-40 when a row is inactive; anything below this is
# a zero slack (the same threshold the analysis uses), anything above is a relaxed CBF row.
SLACK_ZERO = 1e-9


@pytest.fixture(scope='module')
def paper_run(tmp_path_factory):
    from uvms_bringup.domain import exclusive_domain, isolated_env
    workdir = tmp_path_factory.mktemp('paper_graph')
    with exclusive_domain() as domain:
        graph, bag = start_graph(isolated_env(domain), workdir, 'paper', DURATION_S)
        try:
            sim_code = wait_for_exit(graph, 'simulator', timeout=DURATION_S * 3 + 60)
        finally:
            codes = graph.stop_all()
    assert sim_code == 0, f'simulator did not finish cleanly (exit {sim_code}); logs in {workdir}'
    return workdir, bag, codes, read_bag(bag)


def test_every_node_exits_cleanly(paper_run):
    _, _, codes, _ = paper_run
    assert codes == {'recorder': 0, 'kinematic_cbf': 0, 'dynamic_cbf': 0, 'simulator': 0}


def test_bag_holds_every_project_topic(paper_run):
    _, _, _, topics = paper_run
    assert set(PROJECT_TOPICS) <= set(topics), set(PROJECT_TOPICS) - set(topics)
    for topic in PROJECT_TOPICS:
        assert len(topics[topic]) > 0, topic


def test_tau_rate_is_100_hz_without_gaps(paper_run):
    _, _, _, topics = paper_run
    t = series(topics['/uvms/tau'], lambda m: stamp(m.header.stamp))
    assert np.all(np.diff(t) > 0), 'tau stamps must increase'
    rate = (len(t) - 1) / (t[-1] - t[0])
    assert abs(rate - 100.0) / 100.0 < 0.02, f'tau rate {rate:.2f} Hz'
    assert np.max(np.diff(t)) <= 0.050, f'largest tau gap {np.max(np.diff(t)) * 1e3:.1f} ms'
    assert t[-1] - t[0] > DURATION_S - 1.0


def test_contact_kept_and_true_force_within_limits(paper_run):
    _, _, _, topics = paper_run
    contact = topics['/uvms/contact_true']
    f = series(contact, lambda m: m.f)
    in_contact = series(contact, lambda m: m.in_contact)
    assert np.all(in_contact == 1.0), 'contact lost'
    assert f.min() >= 0.2 and f.max() <= 1.8, (f.min(), f.max())
    # the paper's refined band f_d - Mlo_f < f < f_d + Mhi_f (paper eq. eq:11 for e_f)
    assert f.min() > 1.0 - 0.7 and f.max() < 1.0 + 0.5


def test_every_error_within_its_bounds_and_no_slack(paper_run):
    _, _, _, topics = paper_run
    status = [m for _, m in topics['/uvms/controller_status']]
    used = [m for m in status if m.qp_ok and m.inputs_ok]
    assert len(used) > 0.95 * len(status), f'{len(status) - len(used)} cycles not ok'
    e = np.array([m.e for m in used])
    lo = np.array([m.e_lower for m in used])
    hi = np.array([m.e_upper for m in used])
    assert np.all(e > -lo) and np.all(e < hi), 'an error left its bounds'
    slack = np.array([m.slack for m in used])
    assert np.all(slack <= SLACK_ZERO), f'slack max {slack.max()}'
    xi = np.array([m.xi for m in used])
    assert np.max(np.abs(xi)) < 1.0
