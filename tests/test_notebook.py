"""``examples/tour.ipynb`` is built from ``examples/tour.py`` and runs from top to bottom (nbclient)."""

from __future__ import annotations

import importlib.util
import time
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _builder():
    spec = importlib.util.spec_from_file_location("build_tour", EXAMPLES / "build_tour.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_notebook_is_built_from_the_script():
    built = _builder().build()
    shipped = nbformat.read(str(EXAMPLES / "tour.ipynb"), as_version=4)
    assert [(c.cell_type, c.source) for c in shipped.cells] == [
        (c.cell_type, c.source) for c in built.cells
    ], "examples/tour.ipynb is stale: run python examples/build_tour.py"
    assert all(
        not c.get("outputs") for c in shipped.cells if c.cell_type == "code"
    )  # shipped without outputs
    nbformat.validate(shipped)


def test_notebook_runs(tmp_path):  # ~10 s: not marked slow
    nb = nbformat.read(str(EXAMPLES / "tour.ipynb"), as_version=4)
    tic = time.perf_counter()
    client = nbclient.NotebookClient(
        nb, timeout=240, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
    )
    client.execute()
    seconds = time.perf_counter() - tic
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    text = "".join(o.get("text", "") for o in outputs if o.output_type == "stream")
    assert "singular platform angles phi (deg): [128.53 356.55]" in text
    assert "269, 328" in text and "full turn possible: True" in text
    images = [o for o in outputs if o.output_type == "display_data" and "image/png" in o.data]
    assert len(images) >= 3  # the figures inline
    try:
        import mujoco  # noqa: F401
    except ImportError:
        assert "MuJoCo is not installed" in text
    else:
        assert "crossings made: True" in text and len(images) == 4
    assert seconds < 120, seconds
