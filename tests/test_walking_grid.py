"""``scripts/walking_grid.py`` where its walks do not come through: the table and the
arguments (the walks themselves are the README's figure, rerun by scripts/figures.py)."""

import importlib.util
import pathlib
import subprocess
import sys

SCRIPT = pathlib.Path(__file__).resolve().parent.parent / "scripts" / "walking_grid.py"


def walking_grid():
    spec = importlib.util.spec_from_file_location("walking_grid", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_a_grid_where_no_walk_came_through_is_a_table_of_the_reasons():
    """Every condition fell or had no whole stance: a table of why, not a traceback."""
    rows = {"support 0": "diverged: the walker fell", "stride 1.0 s": "no whole stance"}
    lines = walking_grid().table(rows).splitlines()
    assert lines[0] == "| condition | outcome |"
    assert "| support 0 | diverged: the walker fell |" in lines
    assert "| stride 1.0 s | no whole stance |" in lines


def test_too_few_strides_to_score_is_one_line_naming_the_option():
    result = subprocess.run(
        [sys.executable, str(SCRIPT), "--strides", "3"], capture_output=True, text=True
    )
    assert result.returncode == 2
    assert (
        result.stderr.strip()
        .splitlines()[-1]
        .endswith("--strides must be more than 3 (the strides before the scored ones)")
    )
