"""The style gate: ruff (pinned in requirements.txt, rules stated in ruff.toml) passes on the whole
repository, both the lint rules and the formatter's check."""

import subprocess
import sys

from testenv import REPO_ROOT


def _ruff(*args):
    return subprocess.run(
        [sys.executable, "-m", "ruff", *args], cwd=REPO_ROOT, capture_output=True, text=True
    )


def test_ruff_lint_passes():
    r = _ruff("check", "--no-cache", ".")
    assert r.returncode == 0, r.stdout + r.stderr


def test_ruff_format_is_applied():
    r = _ruff("format", "--check", "--no-cache", ".")
    assert r.returncode == 0, r.stdout + r.stderr


def test_gate_can_fail(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("import os\nx = 'a'; y = 2\n")
    r = _ruff("check", "--no-cache", "--config", str(REPO_ROOT / "ruff.toml"), str(bad))
    assert r.returncode != 0 and "F401" in r.stdout and "E702" in r.stdout
