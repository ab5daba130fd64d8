"""Shared test helpers."""

import shutil
import subprocess
from pathlib import Path

import nbformat
import numpy as np
import pytest
from nbclient import NotebookClient

from design.export import c_header

NOTEBOOKS = Path(__file__).resolve().parent.parent / "notebooks"
C_DIR = Path(__file__).resolve().parent.parent / "design" / "c"


@pytest.fixture
def execute_notebook(monkeypatch, tmp_path):
    """Return ``run(name, timeout_s=120, env=None) -> executed notebook``.

    The notebook must be committed without outputs; it runs top to bottom in a fresh kernel
    with matplotlib on Agg, its working directory ``tmp_path`` and ``env`` added to the
    kernel's environment.
    """

    def run(name: str, timeout_s: int = 120, env: dict | None = None):
        notebook = nbformat.read(NOTEBOOKS / name, as_version=4)
        committed = [i for i, cell in enumerate(notebook.cells)
                     if cell.cell_type == "code" and cell.get("outputs")]
        assert not committed, f"{name}: outputs committed in code cells {committed}"
        monkeypatch.setenv("MPLBACKEND", "Agg")
        for key, value in (env or {}).items():
            monkeypatch.setenv(key, value)
        NotebookClient(notebook, timeout=timeout_s, kernel_name="python3",
                       resources={"metadata": {"path": str(tmp_path)}}).execute()
        return notebook

    return run


@pytest.fixture
def c_replay(tmp_path_factory):
    """Return ``replay(controller, errors, references=None, frequencies_hz=None) -> (commands,
    watchdog events)``: the C99 runtime of ``design/c`` (one source for every kind) driven
    through its (1, 1) entry ``as_step`` (``replay_main.c``), built with the controller's header
    and fed one sample a line (a missing column: nan).
    Skips the test without gcc."""
    if shutil.which("gcc") is None:
        pytest.skip("gcc is not installed")

    def replay(controller, errors, references=None, frequencies_hz=None):
        folder = tmp_path_factory.mktemp("cbuild")
        (folder / "controller.h").write_text(c_header(controller))
        exe = folder / "replay"
        subprocess.run(
            ["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", f"-I{C_DIR}",
             f"-I{folder}", str(C_DIR / "replay_main.c"), str(C_DIR / "activeseat_runtime.c"),
             "-o", str(exe), "-lm"],
            check=True, capture_output=True, text=True,
        )
        nan = np.full(len(errors), np.nan)
        columns = (errors, nan if references is None else references,
                   nan if frequencies_hz is None else frequencies_hz)
        lines = "".join(" ".join(float(v).hex() for v in row) + "\n"
                        for row in zip(*columns, strict=True))
        done = subprocess.run([str(exe)], input=lines, check=True, capture_output=True,
                              text=True)
        return np.array([float.fromhex(v) for v in done.stdout.split()]), int(done.stderr.strip())

    return replay
