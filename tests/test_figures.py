"""The README's tables stay their scripts': figure blocks, cell-by-cell comparison, reruns."""

import pathlib
import subprocess
import sys

from exo.tools import tables

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "scripts"))
import figures  # noqa: E402

SHOWN = tables.markdown([["a", "1.0 / 2"], ["b", "x \\| y"]], ["case", "value"])


def test_figure_blocks_read_back_and_cells_keep_escaped_bars():
    text = "intro\n" + tables.figure("study.one", SHOWN) + "\nmore\n"
    assert tables.read_figures(text) == {"study.one": SHOWN}
    assert tables.cells(SHOWN) == [["case", "value"], ["a", "1.0 / 2"], ["b", "x \\| y"]]


def test_a_new_figures_empty_block_reads_as_empty_and_keeps_the_text_after_it():
    """A block added empty for ``--update`` to fill ends at its own marker, not the next's."""
    text = (
        "intro\n" + tables.figure("study.new", "") + "\nkept\n" + tables.figure("study.one", SHOWN)
    )
    assert tables.read_figures(text) == {"study.new": "", "study.one": SHOWN}
    filled = text.replace(tables.figure("study.new", ""), tables.figure("study.new", SHOWN))
    assert tables.read_figures(filled) == {"study.new": SHOWN, "study.one": SHOWN}
    assert "\nkept\n" in filled


def test_a_moved_cell_is_named_by_its_row_and_column_and_nothing_else_is():
    now = tables.markdown([["a", "1.1 / 2"], ["b", "x \\| y"]], ["case", "value"])
    assert figures.moved_cells("study.one", SHOWN, now) == [
        "study.one: row 'a', column 'value': README '1.0 / 2', now '1.1 / 2'"
    ]
    assert figures.moved_cells("study.one", SHOWN, SHOWN) == []
    longer = tables.markdown([["a", "1.0 / 2"], ["b", "x"], ["c", "3"]], ["case", "value"])
    assert "shape changed" in figures.moved_cells("study.one", SHOWN, longer)[0]


def test_every_readme_table_names_a_script_that_exists():
    for script in figures.figures_in_readme():
        assert (ROOT / "scripts" / f"{script}.py").is_file(), script


def test_the_cheap_figures_rerun_into_a_run_folder_and_match_the_readme(tmp_path):
    before = (ROOT / "README.md").read_text(encoding="utf-8")
    result = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "figures.py"), "--cheap", "--out", str(tmp_path)],
        capture_output=True, text=True,
    )  # fmt: skip
    assert result.returncode == 0, result.stdout + result.stderr
    assert result.stdout.strip().endswith("nothing moved (key_table)")
    assert (tmp_path / "key_table" / "figures.md").is_file()
    assert (ROOT / "README.md").read_text(encoding="utf-8") == before
