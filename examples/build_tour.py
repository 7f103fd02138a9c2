"""Build ``tour.ipynb`` from the percent script ``tour.py`` (run: python examples/build_tour.py).

Cells start at ``# %%`` lines (``# %% [markdown]`` for text, whose lines drop their leading
``# ``); the header block before the first cell is jupytext's and is dropped. The notebook is
written without outputs: the test suite executes it (tests/test_notebook.py).
"""

from __future__ import annotations

import sys
from pathlib import Path

import nbformat

HERE = Path(__file__).resolve().parent


def cells(text: str) -> list:
    """The notebook cells of a percent script."""
    out, kind, lines = [], None, []

    def flush():
        if kind is None:
            return
        body = "\n".join(lines).strip("\n")
        if kind == "markdown":
            body = "\n".join(ln[2:] if ln.startswith("# ") else ln.lstrip("#") for ln in body.splitlines())
            out.append(nbformat.v4.new_markdown_cell(body))
        else:
            out.append(nbformat.v4.new_code_cell(body))

    for line in text.splitlines():
        if line.startswith("# %%"):
            flush()
            kind, lines = ("markdown" if "[markdown]" in line else "code"), []
        elif kind is not None:
            lines.append(line)
    flush()
    return out


def build(source: Path = HERE / "tour.py") -> nbformat.NotebookNode:
    nb = nbformat.v4.new_notebook()
    nb.cells = cells(source.read_text(encoding="utf-8"))
    for k, cell in enumerate(nb.cells):  # stable ids: the file changes only when the script does
        cell["id"] = f"cell-{k}"
    nb.metadata = {
        "kernelspec": {"display_name": "Python 3", "language": "python", "name": "python3"},
        "language_info": {"name": "python"},
    }
    return nb


def main(argv=None) -> int:
    target = HERE / "tour.ipynb"
    nbformat.write(build(), str(target))
    print(target)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
