"""docs/parameters.md is what tools/gen_parameter_docs.py writes from the nodes' Param declarations, so
the document cannot drift from them; the check can fail."""

import importlib.util

from testenv import REPO_ROOT

from uvms_ros_common.parameter_schema import Param, parameters_markdown


def generator():
    spec = importlib.util.spec_from_file_location(
        "gen_parameter_docs", REPO_ROOT / "tools" / "gen_parameter_docs.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_docs_parameters_md_is_generated_from_the_declarations():
    gen = generator()
    text = (REPO_ROOT / "docs" / "parameters.md").read_text()
    assert text == gen.render(), (
        "docs/parameters.md is stale: run tools/with_env python tools/gen_parameter_docs.py"
    )


def test_every_node_has_a_table_with_every_parameter():
    gen = generator()
    found = dict(gen.nodes())
    assert set(found) == {
        "simulator",
        "kinematic_cbf",
        "dynamic_cbf",
        "recorder",
        "scene_publisher",
        "foxglove_bridge",
    }
    text = gen.render()
    for exe, module in found.items():
        section = text.split(f"## {exe}\n", 1)[1].split("\n## ", 1)[0]
        for p in importlib.import_module(module).PARAMETERS:
            assert f"| `{p.name}` | {p.type_name} |" in section, (exe, p.name)


def test_the_table_shows_range_choices_and_length_and_the_check_can_fail(tmp_path):
    table = parameters_markdown(
        "demo",
        (
            Param("rate", 2.0, "a rate | in Hz", low=1.0, high=10.0),
            Param("mode", "a", "a mode", choices=("a", "b")),
            Param("bias", [0.0, 0.0], "a vector", length=2),
            Param("names", ["x"], "names"),
        ),
    )
    assert "| `rate` | double | `2` | [1, 10] | a rate \\| in Hz |" in table
    assert '| `mode` | string | `"a"` | one of a, b | a mode |' in table
    assert "| `bias` | double[] | `[0.0, 0.0]` | 2 entries | a vector |" in table
    assert "| `names` | string[] | `[x]` | may be empty | names |" in table
    gen = generator()
    stale = tmp_path / "parameters.md"
    stale.write_text(gen.render().replace("stale", "old", 1))
    gen.OUT = stale
    assert gen.main(["--check"]) == 1
    gen.OUT.write_text(gen.render())
    assert gen.main(["--check"]) == 0
