"""The repository stands alone: nothing points outside it, and every citation of the derivation note
names a section that exists."""

import re
import subprocess

from testenv import REPO_ROOT

TEXT_SUFFIXES = (".py", ".md", ".yaml", ".msg", ".txt", ".cfg", ".toml", ".xml")


def _tracked_text_files():
    out = subprocess.run(
        ["git", "ls-files"], cwd=REPO_ROOT, capture_output=True, text=True, check=True
    ).stdout
    return [
        REPO_ROOT / p for p in out.splitlines() if p.endswith(TEXT_SUFFIXES) and (REPO_ROOT / p).is_file()
    ]


# Spelled in parts so that this file, which is scanned too, does not name what it forbids.
FORBIDDEN = ("../" + "shared", "design" + ".md")  # the material outside the repository
LABEL = re.compile(r"\beq\.\s+(?!\()[A-Za-z_][\w:]*")  # a LaTeX label instead of a printed number


def test_nothing_points_outside_the_repository():
    example = "paper eq" + ". SetKnew"
    assert LABEL.search(example) and not LABEL.search("paper eq. (26)")  # the check can fail
    hits = []
    for path in _tracked_text_files():
        for n, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
            if any(word in line for word in FORBIDDEN) or LABEL.search(line):
                hits.append(f"{path.relative_to(REPO_ROOT)}:{n}: {line.strip()[:100]}")
    assert not hits, "\n".join(hits[:20])


def test_every_cited_derivation_section_exists():
    note = (REPO_ROOT / "docs" / "derivation.md").read_text()
    sections = set(re.findall(r"^## (D\d+)\b", note, re.M))
    assert sections, "no D sections in docs/derivation.md"
    cited = {}
    for path in _tracked_text_files():
        for m in re.finditer(r"derivation note ((?:D\d+(?:, |-| and )?)+)", path.read_text(errors="replace")):
            for d in re.findall(r"D\d+", m.group(1)):
                cited.setdefault(d, str(path.relative_to(REPO_ROOT)))
    missing = {d: f for d, f in cited.items() if d not in sections}
    assert cited and not missing, missing
