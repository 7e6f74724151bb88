"""The generated tables of docs/ equal what their docs/data files give (uvms_opt.doc_tables)."""

import json
import shutil
from pathlib import Path

import pytest
from analysis_scripts import analysis_module

from uvms_opt.doc_tables import GENERATORS, check, doc_files, find_blocks, render, update
from uvms_opt.doc_tables.fmt import fixed, pct, pvalue, signed
from uvms_opt.exceptions import ParameterError

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = "docs/data/campaign_example"


def _command():
    return analysis_module("doc_tables").main


def test_every_generated_block_of_docs_equals_its_data():
    blocks = [b for p in doc_files(ROOT) for b in find_blocks(p)]
    names = {b.name for b in blocks}
    assert len(blocks) >= 10 and {"campaign_findings", "comparison_metrics"} <= names
    stale = check(ROOT)
    assert not stale, "run `python analysis/doc_tables.py`: " + ", ".join(b.where for b in stale)


def _repo(tmp_path: Path, body: str) -> Path:
    """A repository of one doc page and the example campaign's summary and table."""
    (tmp_path / "docs").mkdir()
    shutil.copytree(ROOT / EXAMPLE, tmp_path / EXAMPLE, ignore=shutil.ignore_patterns("figures"))
    (tmp_path / "docs" / "page.md").write_text(body, encoding="utf-8")
    return tmp_path


PAGE = f"""# A page

Before.

<!-- generated: campaign_overview data={EXAMPLE} -->
stale text
<!-- end -->

After.
"""


def test_a_changed_data_file_makes_its_block_stale_and_the_rewrite_fixes_it(tmp_path):
    root = _repo(tmp_path, PAGE)
    main = _command()
    assert [b.name for b in check(root)] == ["campaign_overview"]
    assert main(["--check", "--root", str(root)]) == 1
    assert main(["--root", str(root)]) == 0
    text = (root / "docs" / "page.md").read_text(encoding="utf-8")
    assert text.startswith("# A page\n\nBefore.\n\n<!-- generated:") and text.endswith("After.\n")
    assert "| proposed_c1 | 0 / 20 | 35 % | 0.761 [0.143] |" in text
    assert check(root) == [] and main(["--check", "--root", str(root)]) == 0
    path = root / EXAMPLE / "summary.json"
    s = json.loads(path.read_text())
    s["methods"]["proposed_c1"]["metrics"]["iae_pos"]["median"] = 0.5
    path.write_text(json.dumps(s))
    stale = check(root)
    assert [b.name for b in stale] == ["campaign_overview"] and stale[0].line == 5
    assert update(root) and "| proposed_c1 | 0 / 20 | 35 % | 0.500 [0.143] |" in (
        root / "docs" / "page.md"
    ).read_text(encoding="utf-8")


@pytest.mark.parametrize(
    ("body", "words"),
    [
        ("<!-- generated: campaign_overview -->\nx\n", "no '<!-- end -->' after"),
        ("x\n<!-- end -->\n", "without a marker"),
        ("<!-- generated: a -->\n<!-- generated: b -->\n<!-- end -->\n", "before line 2"),
        ("<!-- generated: campaign_overview data -->\n<!-- end -->\n", "expected key=value"),
        ("<!-- generated: no_such_table -->\n<!-- end -->\n", "unknown generator"),
        ("<!-- generated: campaign_overview data=docs/data/none -->\n<!-- end -->\n", "not a file"),
        ("<!-- generated: campaign_overview color=red -->\n<!-- end -->\n", "color"),
    ],
)
def test_a_bad_marker_is_one_error_naming_file_and_line(tmp_path, body, words):
    root = _repo(tmp_path, body)
    with pytest.raises(ParameterError, match=r"page\.md:\d") as info:
        for b in find_blocks(root / "docs" / "page.md"):
            render(b, GENERATORS, root)
    assert words in str(info.value) and "\n" not in str(info.value)
    assert _command()(["--check", "--root", str(root)]) == 2


def test_number_formats():
    assert fixed(15966.49, 0) == "15 966" and fixed(-0.24211, 3) == "−0.242"
    assert fixed(-0.0001, 3) == "0.000" and fixed(None, 1) == fixed(float("nan"), 1) == "—"
    assert (
        signed(1097.2, 0) == "+1 097" and signed(-0.176, 3) == "−0.176" and signed(0.0, 1) == "0.0"
    )
    assert pvalue(1.9073486328125e-06) == "1.9e-6" and pvalue(0.1429) == "0.14"
    assert pvalue(0.0014) == "0.0014" and pvalue(None) == "—" and pct(0.35) == "35 %"


def _cells(text: str, first: str) -> list[str]:
    """The cells of the table row of ``text`` whose first cell is ``first``."""
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if cells[0] == first:
            return cells
    raise AssertionError(f"no row {first!r} in\n{text}")


def test_bounds_percentages_take_the_decimals_asked_and_refuse_others(tmp_path):
    from uvms_opt.campaign.table import read_table
    from uvms_opt.doc_tables.campaigns import campaign_bounds

    root = _repo(tmp_path, "")
    rows = read_table(root / EXAMPLE / "table.parquet").to_pylist()
    k = sum(bool(r["within_bounds"]) for r in rows if r["method"] == "hinf_ekf_c1")
    n = sum(r["method"] == "hinf_ekf_c1" for r in rows)
    for nd in ("0", "1", "2"):
        cell = _cells(campaign_bounds(root, EXAMPLE, decimals=nd), "hinf_ekf_c1")[2]
        assert cell.startswith(pct(k / n, int(nd)) + " [")
    assert _cells(campaign_bounds(root, EXAMPLE), "hinf_ekf_c1")[2].startswith(pct(k / n) + " [")
    for bad in ("x", "-1", "4"):
        with pytest.raises(ParameterError, match="decimals") as info:
            campaign_bounds(root, EXAMPLE, decimals=bad)
        assert "0, 1, 2 or 3" in str(info.value)


def test_method_table_lists_each_status_most_frequent_first(tmp_path):
    from uvms_opt.doc_tables.campaigns import campaign_methods

    root = _repo(tmp_path, "")
    path = root / EXAMPLE / "summary.json"
    s = json.loads(path.read_text())
    s["methods"]["hinf_ekf_c1"]["statuses"] = {"ok": 4, "degraded": 16}
    path.write_text(json.dumps(s))
    text = campaign_methods(root, EXAMPLE, "iae_pos")
    assert _cells(text, "proposed_c1")[1:3] == ["20", "ok 20"]
    assert _cells(text, "hinf_ekf_c1")[2] == "degraded 16, ok 4"


def test_findings_table_turns_its_verdict_with_the_summarys_pair(tmp_path):
    from uvms_opt.doc_tables.campaigns import campaign_findings

    root = _repo(tmp_path, "")
    shutil.copy(ROOT / "docs" / "data" / "comparison.json", root / "docs" / "data")
    label = "IAE_pos, proposed_c1 below hinf_ekf_c1"
    before = _cells(campaign_findings(root, f"line={EXAMPLE}"), label)
    path = root / EXAMPLE / "summary.json"
    s = json.loads(path.read_text())
    d = s["pairs"]["proposed_c1 - hinf_ekf_c1"]["metrics"]["iae_pos"]
    assert d["ci_high"] < 0.0 and before[-1] == "**holds**"
    d["median"], d["ci_low"], d["ci_high"] = -d["median"], -d["ci_high"], -d["ci_low"]
    path.write_text(json.dumps(s))
    after = _cells(campaign_findings(root, f"line={EXAMPLE}"), label)
    assert after[-1] == "**does not hold**" and after[4] == "+" + before[4][1:]
    d["ci_low"] = -d["ci_high"]
    path.write_text(json.dumps(s))
    assert _cells(campaign_findings(root, f"line={EXAMPLE}"), label)[-1] == "**not significant**"


def test_the_tuning_tables_follow_their_record(tmp_path):
    from uvms_opt.doc_tables.tuning import tuning_report

    rel = "docs/data/tuning/line.json"
    rec = json.loads((ROOT / rel).read_text(encoding="utf-8"))
    text = tuning_report(ROOT, data=rel)
    for family, c in rec["chosen"].items():
        assert f"| {family} | " in text and f"`{c['label']}`" in text
    family = next(iter(rec["chosen"]))
    rec["chosen"][family]["training"]["criterion"] += 1.0
    (tmp_path / "docs/data/tuning").mkdir(parents=True)
    (tmp_path / rel).write_text(json.dumps(rec), encoding="utf-8")
    assert tuning_report(tmp_path, data=rel) != text
