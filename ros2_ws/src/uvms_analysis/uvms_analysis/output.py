"""Writing a run's outputs: a directory of files at once (nothing left behind on an error), report.json."""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path


def atomic_write(out_dir: Path, writer) -> list:
    """Call writer(tmp_dir) to create files, then move them into out_dir; nothing is left on error.

    If out_dir does not exist the whole temp dir is renamed to it; otherwise each file is moved with
    os.replace (atomic per file), after all of them were written successfully.
    """
    out_dir = Path(out_dir)
    parent = out_dir.parent if not out_dir.exists() else out_dir
    parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".uvms-analysis-", dir=parent))
    try:
        writer(tmp)
        names = sorted(p.name for p in tmp.iterdir())
        if not out_dir.exists():
            os.rename(tmp, out_dir)
        else:
            for n in names:
                os.replace(tmp / n, out_dir / n)
            tmp.rmdir()
        return [out_dir / n for n in names]
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def write_report_json(path: Path, report: dict) -> None:
    path.write_text(json.dumps(report, indent=2, sort_keys=False, allow_nan=False) + "\n")
