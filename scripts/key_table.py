"""Write the README's table of every scenario key from the schema (``exo.sim.scenario``).

    python scripts/key_table.py          # rewrite the table in README.md
    python scripts/key_table.py --check  # exit 1 if README.md's table is not the schema's

The table sits between the BEGIN and END lines; tests/test_scenario.py checks it too.
"""

import pathlib
import sys

from exo.sim import scenario

README = pathlib.Path(__file__).resolve().parent.parent / "README.md"
BEGIN = "<!-- scenario keys: written by scripts/key_table.py from the schema -->\n"
END = "<!-- end of scenario keys -->\n"


def table_in(text):
    """The key table between BEGIN and END in the README's ``text``."""
    return text.partition(BEGIN)[2].partition(END)[0]


def main(argv):
    text = README.read_text(encoding="utf-8")
    table = scenario.key_table()
    if "--check" in argv:
        return 0 if table_in(text) == table else 1
    before, _, rest = text.partition(BEGIN)
    README.write_text(before + BEGIN + table + END + rest.partition(END)[2], encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
