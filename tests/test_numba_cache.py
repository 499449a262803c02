"""No compilation in anyone's wait: the compiled kernels are cached (numba ``cache=True``) where
the user can write, a second fresh process loads them instead of compiling, and a cache folder
that cannot be written falls back cleanly (the match still runs)."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "stereomatch"
# bm-sad, sgm-census with its refinement chain, and MGM's column-line kernel: the path steps, the
# selection and census compile by their arrays' types (a kernel taking a compiled function as an
# argument was compiled again in every fresh process: numba's cache cannot key on it), and MGM's
# column-line kernel holds a hand-made intrinsic (stereomatch.prefetch); its tile kernel's first
# direction is chosen by a tuple's type (one compiled loop each)
RUN = ("import numpy as np\nfrom stereomatch import match\nr = np.random.default_rng(0).uniform(0, 255, (24, 40))\n"
       "d = match(np.roll(r, 2, 1), r, method='bm', cost='sad', ndisp=4, window=5)\n"
       "match(np.roll(r, 2, 1), r, method='sgm', cost='census', ndisp=4)\n"
       "from stereomatch.methods import more_global as mg\nC = np.ones((9, 5, 3), np.uint16)\n"
       "mg._path_diamonds(C, np.ones((9, 5), np.float32), C.copy(), C.copy(), -1, 1, -1, 0, 1, 1, np.int32(1),\n"
       "                  np.int32(4), np.float32(16), True)\n"
       "mg._path_tiles(C, np.ones((9, 5), np.float32), C.copy(), C.copy(), 1, 0, 1, 1, True, 1, 1, 2, 2, np.int32(1),\n"
       "               np.int32(4), np.float32(16), True, (True,))\n"
       "print(int(np.median(d[:, 8:])))\n")  # fmt: skip


def test_every_kernel_asks_for_the_cache():
    missing = []
    for path in SRC.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Call) and getattr(node.func, "attr", "") == "njit":
                if not any(k.arg == "cache" and getattr(k.value, "value", None) is True for k in node.keywords):
                    missing.append(f"{path.name}:{node.lineno}")
    assert not missing, missing


def _run(cache: Path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), NUMBA_DEBUG_CACHE="1",
               PYTHONPATH=str(SRC.parent))  # fmt: skip
    return subprocess.run([sys.executable, "-c", RUN], capture_output=True, text=True, env=env, timeout=600)


def test_a_second_fresh_process_loads_instead_of_compiling(tmp_path):
    first = _run(tmp_path / "cache")
    assert first.returncode == 0 and first.stdout.strip().endswith("2"), first.stderr[-2000:]
    assert "data saved" in first.stdout + first.stderr
    second = _run(tmp_path / "cache")
    out = second.stdout + second.stderr
    assert second.returncode == 0 and "data loaded" in out
    assert "data saved" not in out, "a kernel was compiled again in the second process"
    # a kernel that cannot be cached saves and loads nothing (and is compiled in every process)
    for what, p in (("data saved to", first), ("data loaded from", second)):
        for kernel in ("_path_diamonds", "_path_tiles"):
            assert any(kernel in f for f in _files(p, what)), (kernel, what)


def _files(p, what: str) -> set[str]:
    """The cache files that NUMBA_DEBUG_CACHE's lines say were saved or loaded."""
    return {line.rsplit("'", 2)[-2] for line in (p.stdout + p.stderr).splitlines() if what in line}


def test_a_cache_folder_that_cannot_be_written_falls_back(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        if os.access(ro, os.W_OK):  # root writes anywhere: make it a file, which no one can write into
            ro.chmod(0o755)
            ro.rmdir()
            ro.write_text("not a folder")
        p = _run(ro)
        assert p.returncode == 0 and p.stdout.strip().endswith("2"), p.stderr[-2000:]
    finally:
        if ro.is_dir():
            ro.chmod(0o755)
