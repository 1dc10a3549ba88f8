"""The scripts' and tools' table writer: CSV read back by the csv module, Markdown by hand."""

import csv

import pytest

from exo.tools import tables


def test_a_csv_table_reads_back_exactly(tmp_path):
    rows = [
        {"case": 'a, quoted "b"', "delay_s": 0.1, "rms": 1 / 3, "diverged": False, "extra": 1},
        {"case": "c", "delay_s": 1.5, "rms": None, "diverged": True},
    ]
    path = tmp_path / "deep" / "table.csv"
    tables.write_table(rows, ("case", "delay_s", "rms", "diverged"), path)
    with open(path, newline="") as handle:
        read = list(csv.DictReader(handle))
    assert [list(row) for row in read] == [["case", "delay_s", "rms", "diverged"]] * 2
    assert read[0]["case"] == 'a, quoted "b"'
    assert float(read[0]["rms"]) == 1 / 3  # every digit kept
    assert float(read[1]["delay_s"]) == 1.5
    assert read[1]["rms"] == ""  # None: an empty cell
    assert [row["diverged"] for row in read] == ["False", "True"]
    assert [p.name for p in path.parent.iterdir()] == ["table.csv"]  # no temporary left


def test_a_markdown_table_has_a_header_a_rule_and_a_line_per_row():
    text = tables.markdown([["observer-smc", "0.028 / 0.09"], ["smc", "71 / 135"]],
                           ["delay (s)", "0.5"])  # fmt: skip
    lines = text.splitlines()
    assert lines[1] == "| --- | --- |"
    cells = [[cell.strip() for cell in line.strip("|").split("|")] for line in lines]
    assert cells == [["delay (s)", "0.5"], ["---", "---"], ["observer-smc", "0.028 / 0.09"],
                     ["smc", "71 / 135"]]  # fmt: skip


def test_an_empty_cell_is_one_space_as_in_the_readme():
    header = tables.markdown([["smc", "1"]], ["", "delay 0.5 s"]).splitlines()[0]
    assert header == "| | delay 0.5 s |"


def test_a_row_of_the_wrong_width_is_refused():
    with pytest.raises(ValueError, match="a row of 1 cells under a header of 2"):
        tables.markdown([["only one"]], ["a", "b"])
