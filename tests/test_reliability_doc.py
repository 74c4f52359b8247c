"""docs/reliability.md is the output of tools/reliability_report.py for its current cases.

The report itself runs ~60 child processes (minutes), so the suite does not regenerate it; it
checks that the page lists every case of the script and that no row disagreed.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _report():
    spec = importlib.util.spec_from_file_location("reliability_report",
                                                  ROOT / "tools" / "reliability_report.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def test_every_case_of_the_script_is_on_the_page_and_as_expected():
    report = _report()
    text = (ROOT / "docs" / "reliability.md").read_text(encoding="utf-8")
    rows = [line for line in text.splitlines() if line.startswith("| ") and "---" not in line]
    for case in report._cases():
        shown = case.what + (f"<br>`{report._shown(case.argv)}`" if case.argv else "")
        matching = [row for row in rows if row.startswith(f"| {shown} |")]
        assert len(matching) >= 1, f"docs/reliability.md lacks {case.what!r}: rerun the script"
        assert all(row.endswith("| yes |") for row in matching), matching
    assert "**NO**" not in text
