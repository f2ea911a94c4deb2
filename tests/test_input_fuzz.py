"""Every bad input file ends in ONE line, never a traceback (property-based, hypothesis).

Each scenario of the library (ros2_ws/src/uvms_scenario/scenarios/*.yaml) and each campaign spec
(campaigns/*.yaml) is mutated: wrong types, non-finite numbers, wrong shapes and nested lists, missing
and unknown keys, a section given a value, geometry that cannot hold (zero or parallel plane vectors, a
misspelt parameter-file name), broken YAML, bytes that are not UTF-8, truncation. The mutated file goes
through the command line's main function in this process (check_scenario FILE, campaign check SPEC),
and the outcome must be either exit 0 with its OK line, or exit 2 with exactly one line on stderr that
starts with 'FILE:LINE: ' (or 'FILE: ' where no line exists); never an exception, never a warning.

The examples are derandomized (the same cases on every run and in CI) and bounded in number to keep
the test near a minute on a 2-core machine; a failing case is shrunk to a small mutation by hypothesis.
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import io
import math
import os
import re
import tempfile
import warnings

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from testenv import REPO_ROOT

from uvms_campaign import cli as campaign_cli
from uvms_campaign.spec import SpecLoader
from uvms_headless import check_scenario

SCENARIOS = sorted((REPO_ROOT / "ros2_ws" / "src" / "uvms_scenario" / "scenarios").glob("*.yaml"))
SPECS = sorted((REPO_ROOT / "campaigns").glob("*.yaml"))
SCENARIO_EXAMPLES = 500  # ~0.03-0.15 s each (load + assemble)
SPEC_EXAMPLES = 150  # ~0.05-0.3 s each (spec, base scenario, set and pairs validated)
FUZZ = settings(
    max_examples=SCENARIO_EXAMPLES,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)


# ------------------------------------------------------------------------------------------------ values
FINITE = st.floats(allow_nan=False, allow_infinity=False, width=32)
BAD_SCALARS = st.one_of(
    st.just(math.nan),
    st.just(math.inf),
    st.just(-math.inf),
    st.just(0.0),
    st.just(-1.0),
    st.just(1e300),
    st.just(5e-324),
    st.integers(min_value=-(10**20), max_value=10**20),
    FINITE,
    st.booleans(),
    st.none(),
    st.text(max_size=6),
    st.just("auto"),
    st.just("5e-1"),
)
BAD_VALUES = st.recursive(
    BAD_SCALARS,
    lambda inner: st.one_of(
        st.lists(inner, max_size=12),
        st.dictionaries(st.sampled_from(["type", "value", "a", "k", "x"]), inner, max_size=3),
    ),
    max_leaves=14,
)


@dataclasses.dataclass(frozen=True)
class Leaf:
    path: tuple  # keys and list indices from the top of the document


def leaves(node, path=()):
    """Every position of a parsed YAML document: mapping entries, list entries, their containers."""
    out = [Leaf(path)] if path else []
    if isinstance(node, dict):
        for k, v in node.items():
            out += leaves(v, (*path, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += leaves(v, (*path, i))
    return out


def get_at(doc, path):
    for p in path:
        doc = doc[p]
    return doc


def set_at(doc, path, value):
    get_at(doc, path[:-1])[path[-1]] = value


def delete_at(doc, path):
    del get_at(doc, path[:-1])[path[-1]]


def misspelt(word: str, draw) -> str:
    if not word:
        return "x"
    i = draw(st.integers(0, len(word) - 1))
    how = draw(st.sampled_from(["drop", "double", "swap", "suffix"]))
    if how == "drop":
        return word[:i] + word[i + 1 :] or "x"
    if how == "double":
        return word[:i] + word[i] + word[i:]
    if how == "swap" and i + 1 < len(word):
        return word[:i] + word[i + 1] + word[i] + word[i + 2 :]
    return word + "_x"


# ------------------------------------------------------------------------------------ structured mutations
def geometry(doc, draw):
    """A plane that cannot be built, or a model parameter file that does not exist."""
    contact = doc.setdefault("contact", {})
    plane = contact.setdefault("plane", {}) if isinstance(contact, dict) else {}
    n = plane.get("n_s_I", [1.0, 0.0, 0.0])
    choice = draw(st.sampled_from(["zero_normal", "t1_parallel", "t1_zero", "t2_in_plane", "params_file"]))
    if choice == "zero_normal":
        plane["n_s_I"] = [0.0, 0.0, 0.0]
    elif choice == "t1_parallel":
        plane["t1_I"] = [draw(st.sampled_from([2.0, -1.0, 1e-3])) * float(x) for x in n]
    elif choice == "t1_zero":
        plane["t1_I"] = [0.0, 0.0, 0.0]
    elif choice == "t2_in_plane":
        plane["t2_I"] = list(plane.get("t1_I", [0.0, 1.0, 0.0]))
    else:
        plant = doc.setdefault("plant", {})
        which = draw(st.sampled_from(["nominal_params_file", "true_params_file"]))
        plant[which] = draw(st.sampled_from(["defualt", "perturbd", "no/such/file.yaml", ""]))
    return doc


@st.composite
def structured_mutation(draw, doc):
    """A parsed document changed at one or a few positions; returned as YAML text."""
    doc = copy.deepcopy(doc)
    for _ in range(draw(st.integers(1, 2))):
        positions = leaves(doc)
        kind = draw(st.sampled_from(["value", "value", "value", "delete", "unknown", "geometry", "section"]))
        if kind == "geometry" and isinstance(doc, dict):
            doc = geometry(doc, draw)
            continue
        if not positions:
            break
        leaf = draw(st.sampled_from(positions))
        parent = get_at(doc, leaf.path[:-1])
        if kind == "value":
            set_at(doc, leaf.path, draw(BAD_VALUES))
        elif kind == "delete":
            delete_at(doc, leaf.path)
        elif kind == "unknown" and isinstance(parent, dict) and isinstance(leaf.path[-1], str):
            parent[misspelt(leaf.path[-1], draw)] = get_at(doc, leaf.path)
        elif kind == "section" and isinstance(get_at(doc, leaf.path), dict):
            set_at(doc, leaf.path, draw(BAD_SCALARS))  # `dynamic: x`
        else:
            set_at(doc, leaf.path, draw(BAD_VALUES))
    return yaml.safe_dump(doc, sort_keys=False, allow_unicode=True).encode()


@st.composite
def text_mutation(draw, text: bytes):
    """The file's bytes broken: truncated, a non-UTF-8 byte, broken YAML syntax."""
    kind = draw(st.sampled_from(["truncate", "bytes", "syntax"]))
    at = draw(st.integers(0, len(text)))
    if kind == "truncate":
        return text[:at]
    if kind == "bytes":
        return text[:at] + draw(st.sampled_from([b"\xff", b"\xc3\x28", b"\x80abc", b"\xe2\x82"])) + text[at:]
    junk = draw(st.sampled_from([b": [", b"\t", b"]]", b"{", b"- - :", b"&a *b", b"? [x]: y\n", b"\n  :\n"]))
    return text[:at] + junk + text[at:]


def mutations(doc, text: bytes):
    return st.one_of(structured_mutation(doc), structured_mutation(doc), text_mutation(text))


# ---------------------------------------------------------------------------------------------- the check
def run_cli(main, argv):
    """(exit code, stdout, stderr, warnings) of a command line run in this process."""
    out, err = io.StringIO(), io.StringIO()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(argv)
    return code, out.getvalue(), err.getvalue(), [str(w.message) for w in caught]


def assert_one_line_outcome(code, out, err, caught, path, ok_pattern, error_prefix=""):
    assert not caught, f"warnings: {caught}"
    if code == 0:
        assert err == "" and re.fullmatch(ok_pattern, out), (out, err)
        return
    assert code == 2, (code, out, err)
    assert err.endswith("\n") and err.count("\n") == 1, f"not one line: {err!r}"
    assert re.match(rf"{re.escape(error_prefix)}{re.escape(str(path))}(:\d+)?: \S", err), err
    assert "Traceback" not in err


def scenario_case(data: bytes):
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "mutated.yaml")
        with open(path, "wb") as fh:
            fh.write(data)
        code, out, err, caught = run_cli(check_scenario.main, [path])
        assert_one_line_outcome(code, out, err, caught, path, r"OK .+\n")


def spec_case(data: bytes):
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "mutated_spec.yaml")
        with open(path, "wb") as fh:
            fh.write(data)
        code, out, err, caught = run_cli(campaign_cli.main, ["check", path])
        assert_one_line_outcome(code, out, err, caught, path, r"OK .+\n", error_prefix="campaign: error: ")


def scenario_inputs():
    cases = []
    for p in SCENARIOS:
        text = p.read_bytes()
        cases.append(mutations(yaml.safe_load(text), text))
    return st.one_of(cases)


def spec_inputs():
    """The specs with their base made absolute (the mutated copy lives in a temporary directory)."""
    cases = []
    for p in SPECS:
        doc = yaml.load(p.read_text(), Loader=SpecLoader)  # noqa: S506 - a SafeLoader (YAML 1.2 booleans)
        base = os.path.normpath(os.path.join(p.parent, doc["base"]))
        text = re.sub(rb"(?m)^base: .*$", f"base: {base}".encode(), p.read_bytes())
        doc["base"] = base
        cases.append(mutations(doc, text))
    return st.one_of(cases)


# ------------------------------------------------------------------------------------------------ tests
@FUZZ
@given(scenario_inputs())
def test_every_mutated_scenario_ends_in_ok_or_one_located_line(data):
    scenario_case(data)


@settings(FUZZ, max_examples=SPEC_EXAMPLES)
@given(spec_inputs())
def test_every_mutated_campaign_spec_ends_in_ok_or_one_located_line(data):
    spec_case(data)


def test_the_library_files_themselves():
    for p in SCENARIOS:
        code, out, err, caught = run_cli(check_scenario.main, [str(p)])
        if p.stem == "paper_printed":  # the paper's printed set, rejected by name (test_scenario.py)
            assert code == 2 and err.startswith(f"{p}:31: condition f_d - Mlo_f > f_min fails"), err
        else:
            assert (code, out, err, caught) == (0, f"OK {p.stem}\n", "", []), p
    for p in SPECS:
        code, out, err, caught = run_cli(campaign_cli.main, ["check", str(p)])
        assert code == 0 and out.startswith("OK ") and err == "" and not caught, (p, out, err)


def test_the_outcome_check_can_fail():
    """A traceback, a second line, an unlocated message or a warning is each refused."""
    path = "/tmp/x.yaml"
    good = (2, "", f"{path}:3: parameter 'duration' must be a number\n", [])
    assert_one_line_outcome(*good, path, r"OK .+\n")
    bad = [
        (1, "", "Traceback (most recent call last):\n  ...\nValueError: x\n", []),
        (2, "", f"{path}:3: first\n{path}:4: second\n", []),
        (2, "", "ValueError: plane normal n_s_I must be a non-zero finite vector\n", []),
        (2, "", f"{path}:3: x\n", ["invalid value encountered in divide"]),
        (0, "OK x\n", "RuntimeWarning: overflow\n", []),
    ]
    for case in bad:
        try:
            assert_one_line_outcome(*case, path, r"OK .+\n")
        except AssertionError:
            continue
        raise AssertionError(f"accepted: {case}")
