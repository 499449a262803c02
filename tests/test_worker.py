"""workflow/scripts/worker.py: the client hands a job to a warm worker or runs it itself."""

import importlib.util
import json
import os
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
WORKER = REPO / "workflow" / "scripts" / "worker.py"
CLIENT = WORKER.with_name("job_client.py")  # what the rules' shell commands start
spec = importlib.util.spec_from_file_location("stereomatch_worker_test", WORKER)
worker = importlib.util.module_from_spec(spec)
spec.loader.exec_module(worker)


def _fetch_job(dest: Path):
    params = {"fetch": {"dataset": "synthetic", "scene": "slanted", "kwargs": {"width": 40, "height": 30, "ndisp": 8}}}
    files = {"input": {"items": [], "names": {}}, "output": {"items": [str(dest)], "names": {"scene": str(dest)}},
             "wildcards": {"dataset": "synthetic", "scene": "slanted"}}  # fmt: skip
    return ["run", "fetch_scene", "fetch_scene", "1", str(dest) + ".log", json.dumps(params), json.dumps(files)]


def test_job_object_is_what_scripts_use():
    files = {"input": {"items": ["a", "b", "c"], "names": {"pair": "a", "maps": ["b", "c"]}},
             "output": {"items": ["o"], "names": {}}, "wildcards": {"scene": "s"}}  # fmt: skip
    job = worker.Job("r", 2, "l.log", {"method": "bp"}, files)
    assert job.input.pair == "a" and job.input.maps == ["b", "c"] and list(job.input) == ["a", "b", "c"]
    assert job.output[0] == "o" and job.log[0] == "l.log" and job.params.method == "bp"
    assert dict(job.wildcards.items()) == {"scene": "s"} and job.threads == 2 and job.rule == "r"


def test_only_descendants_of_the_owner_use_the_worker():
    assert worker.job_client.local_job(str(os.getppid()))  # the parent of this process (pytest's launcher)
    assert not worker.job_client.local_job("999999999")


def _command(entry, args):
    """``worker.py run ...`` or the rules' ``python -S job_client.py ...`` (no site-packages:
    without a worker it re-executes itself as ``worker.py here ...``)."""
    return (
        [sys.executable, str(WORKER), *args] if entry == "worker.py" else [sys.executable, "-S", str(CLIENT), *args[1:]]
    )


@pytest.mark.parametrize("entry", ["job_client.py", "worker.py"])
@pytest.mark.parametrize("with_worker", [True, False], ids=["worker", "own-process"])
def test_client_runs_a_job(tmp_path, with_worker, entry):
    env = dict(os.environ)
    proc = None
    folder = Path(tempfile.mkdtemp(prefix="smw-"))  # short: socket paths are <= 107 bytes
    if with_worker:
        sock = folder / "sock"
        proc = subprocess.Popen([sys.executable, str(WORKER), "serve", str(sock), str(os.getpid())])
        (folder / "pid").write_text(str(proc.pid))
        env.update({worker.ENV: str(sock), worker.OWNER: str(os.getpid())})
    try:
        if with_worker:  # a connection that is not a job request is dropped; the worker serves on
            assert worker.job_client._ready(str(sock))
            with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as junk:
                junk.connect(str(sock))
                junk.sendall(b"not a request\n")
        dest = tmp_path / "scene"
        p = subprocess.run(_command(entry, _fetch_job(dest)), env=env, capture_output=True, text=True)
        assert p.returncode == 0, p.stderr
        assert (dest / "im0.png").exists() and (dest / "disp0.pfm").exists()
        if with_worker:
            assert sock.exists()  # it served (the socket appears once the worker is ready)
            # a failing job: one line on the client's stderr, exit 1, through the worker too
            bad = _fetch_job(tmp_path / "scene")  # the folder exists now and is complete: fine
            bad[5] = json.dumps({"fetch": {"dataset": "synthetic", "scene": "nope", "kwargs": {}}})
            p = subprocess.run(_command(entry, bad), env=env, capture_output=True, text=True)
            assert p.returncode == 1 and p.stderr.strip().startswith("fetch_scene synthetic/slanted:"), p.stderr
    finally:
        if proc is not None:
            proc.terminate()
            proc.wait(10)
            time.sleep(0.1)
            assert not (folder / "sock").exists()  # removed when the worker ends


def test_a_job_that_compiles_in_the_forked_child(tmp_path):
    """With an empty numba cache the forked job compiles kernels itself; numba re-reads its
    settings then, which must still be the worker's (a job's own NUMBA_NUM_THREADS made numba
    refuse to compile once the thread pool had started)."""
    from stereomatch import datasets, io, preprocess

    datasets.fetch("synthetic", "slanted", tmp_path / "scene", width=40, height=30, ndisp=8)
    pair = tmp_path / "pair.npz"
    io.write_preprocessed(pair, **preprocess.preprocess_folder(tmp_path / "scene"))
    folder = Path(tempfile.mkdtemp(prefix="smw-"))
    sock = folder / "sock"
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba-cache"), NUMBA_NUM_THREADS="2")
    proc = subprocess.Popen([sys.executable, str(WORKER), "serve", str(sock), str(os.getpid())], env=env)
    (folder / "pid").write_text(str(proc.pid))
    try:
        files = {"input": {"items": [], "names": {"pair": str(pair)}},
                 "output": {"items": [], "names": {"disparity": str(tmp_path / "d.pfm"),
                                                   "runtime": str(tmp_path / "d.json")}},
                 "wildcards": {"dataset": "synthetic", "scene": "slanted", "cost": "sad"}}  # fmt: skip
        client_env = dict(os.environ, NUMBA_NUM_THREADS="1", **{worker.ENV: str(sock), worker.OWNER: str(os.getpid())})
        args = [
            "run",
            "match_pair",
            "match_bm",
            "1",
            str(tmp_path / "m.log"),
            json.dumps({"method": "bm", "options": {}}),
        ]
        p = subprocess.run([sys.executable, str(WORKER), *args, json.dumps(files)], env=client_env, capture_output=True,
                           text=True, timeout=300)  # fmt: skip
        assert p.returncode == 0, p.stderr + (tmp_path / "m.log").read_text()
        assert io.read_pfm(tmp_path / "d.pfm").shape == (30, 40)
    finally:
        proc.terminate()
        proc.wait(10)
