"""numba's cache: a second process compiles nothing, and an edited kernel is never served stale."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def _snapshot(folder: Path) -> dict[str, tuple[int, int]]:
    return {str(p.relative_to(folder)): (p.stat().st_size, p.stat().st_mtime_ns)
            for p in folder.rglob("*") if p.is_file()}


def _python(code: str, cache: Path, path: Path = ROOT) -> str:
    env = {**os.environ, "ACTIVESEAT_CACHE_DIR": str(cache), "PYTHONPATH": str(path)}
    env.pop("NUMBA_CACHE_DIR", None)
    done = subprocess.run([sys.executable, "-c", code], env=env, cwd=path, check=True,
                          capture_output=True, text=True, timeout=600)
    return done.stdout


def test_a_second_process_compiles_nothing(tmp_path):
    code = ("from design import benchmark\n"
            "print(benchmark.run('sim-single-6hz', 'fxlms-online', 0)['attenuation_db'])")
    first = _python(code, tmp_path)
    after_first = _snapshot(tmp_path / "numba")
    assert any(name.endswith(".nbc") for name in after_first)
    second = _python(code, tmp_path)
    assert second == first
    assert _snapshot(tmp_path / "numba") == after_first


def test_an_edited_kernel_is_compiled_afresh(tmp_path):
    source = tmp_path / "src"
    for package in ("seatbase", "fitting", "sysid", "design"):
        shutil.copytree(ROOT / package, source / package,
                        ignore=shutil.ignore_patterns("__pycache__"))
    cache = tmp_path / "cache"
    code = ("import numpy as np\n"
            "from design.plants import build_plant, simulate\n"
            "y = simulate(build_plant('thesis-sim'), np.ones(200), np.zeros(200))\n"
            "print(repr(float(y[-1, 0])))")
    before = float(_python(code, cache, source))
    kernel = source / "design" / "plants" / "thesis_sim.py"
    text = kernel.read_text()
    edited = text.replace("    outputs_out[0] = (\n", "    outputs_out[0] = 2.0 * (\n", 1)
    assert edited != text
    kernel.write_text(edited)
    after = float(_python(code, cache, source))
    assert np.isclose(after, 2.0 * before) and before != 0.0
    assert len(list((cache / "numba").iterdir())) == 2  # one folder per source key
