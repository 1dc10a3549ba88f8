"""Tables of results: as CSV files, and as Markdown (the README's tables)."""

import csv

from exo.tools import files


def write_table(rows, columns, path):
    """The dicts ``rows`` as a CSV file with the header ``columns`` (other keys ignored, a
    missing or None value an empty cell), written atomically."""
    with files.atomic_path(path) as temporary, open(temporary, "w", newline="") as handle:
        writer = csv.DictWriter(handle, columns, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)


def markdown(rows, header):
    """A Markdown table: the ``header`` cells, then one line per row of cells (strings)."""
    lines = [header, ["---"] * len(header), *rows]
    for cells in lines:
        if len(cells) != len(header):
            raise ValueError(f"a row of {len(cells)} cells under a header of {len(header)}")
    return "\n".join(
        "|" + "|".join(f" {cell} " if str(cell) else " " for cell in cells) + "|" for cells in lines
    )
