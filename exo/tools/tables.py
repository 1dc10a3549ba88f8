"""Tables of results: as CSV files, and as Markdown (the README's tables)."""

import csv
import re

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


FIGURE = re.compile(r"<!-- figure: (\S+) -->\n(.*?)\n?<!-- /figure -->", re.S)  # or empty


def sig(value, digits=3):
    """``value`` to ``digits`` significant digits, as the README's tables print it; n/a for
    a value a run could not give (None, NaN)."""
    if value is None or value != value:
        return "n/a"
    if abs(value) >= 10**digits:
        return f"{value:.0f}"
    return f"{value:#.{digits}g}".rstrip(".")  # 0.0300, 13.0, 110


def fixed(value, decimals=1):
    """``value`` with ``decimals`` decimals; n/a for a value a run could not give."""
    return "n/a" if value is None or value != value else f"{value:.{decimals}f}"


def figure(name, text):
    """``text`` (a Markdown table) between the markers that name it in the README; a new
    figure's block is empty until ``scripts/figures.py --update`` fills it."""
    body = f"{text.strip()}\n" if text.strip() else ""
    return f"<!-- figure: {name} -->\n{body}<!-- /figure -->"


def read_figures(text):
    """{name: table text} of the figure blocks in ``text`` (the README, a figures.md)."""
    return {name: body.strip() for name, body in FIGURE.findall(text)}


def write_figures(out, blocks):
    """Print each of ``blocks`` ({name: Markdown table}) and write them all to
    ``out/figures.md``, where ``scripts/figures.py`` compares them with the README's."""
    import pathlib

    path = pathlib.Path(out) / "figures.md"
    path.parent.mkdir(parents=True, exist_ok=True)
    text = "\n\n".join(figure(name, table) for name, table in blocks.items()) + "\n"
    for name, table in blocks.items():
        print(f"\n{name}\n\n{table}")
    files.write_text(path, text)
    print(f"\nwrote {path}")
    return path


def cells(table):
    """The rows of a Markdown table as lists of stripped cells, its --- line left out."""
    rows = [[cell.strip() for cell in re.split(r"(?<!\\)\|", line.strip().strip("|"))]
            for line in table.strip().splitlines()]  # fmt: skip
    return [row for row in rows if not all(set(cell) <= set("-: ") for cell in row)]
