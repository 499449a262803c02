"""Run a workflow script as a Snakemake job, in a process forked from a warm worker.

A job of a ``script:`` rule starts a fresh Python that imports Snakemake, numpy, OpenCV, numba
and stereomatch and initialises numba's compiler before it does any work: about 0.9 s per job,
more than most quarter-size matches take. Here the rules are ``shell:`` rules that call

    python worker.py run SCRIPT RULE THREADS LOG PARAMS_JSON FILES_JSON

(this module's client: standard library only, about 20 ms to start). When the workflow's ``onstart``
started a worker (``python worker.py serve SOCKET``, which imports all of that once), the client
hands it the job over a Unix socket, together with its own stdout and stderr; the worker forks,
and the child runs the script with a ``snakemake`` object like the one of ``script:`` rules
(input, output, params, wildcards, log, threads, rule), then sends back the exit status. Every
job is still its own process (a fork: nothing carries over from one job to the next, its memory
is returned when it exits, a crash kills only it) and Snakemake still schedules, caches and
reruns each job as before. On a cluster the Snakemake process starts a worker for its local
rules only: a cluster job inherits the environment but is never handed to it (the client must
descend from that Snakemake process). Without a worker (``worker: false`` in the config, a
cluster job, or a worker that is gone) the client runs the script itself, in its own process.

While no job is waiting the worker loads the run's method x cost kernels (numba's workqueue
threading layer, which a child forked after it has run can use again), then forks a second
worker that imports the plotting stack for the tables and figures. With an empty numba cache
that first load compiles, and jobs wait for it instead of each compiling the same kernels.

SIGINT/SIGTERM to the client are passed to the child, which exits through Python's normal
unwinding (so ``atomic_write`` removes its temporary files). The worker exits when the
Snakemake process that started it is gone.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import sys
import time

ENV = "STEREOMATCH_WORKER"
OWNER = "STEREOMATCH_WORKER_OWNER"  # the Snakemake process whose local jobs may use the worker
TRACE = "STEREOMATCH_JOB_TRACE"
SCRIPTS = os.path.dirname(os.path.abspath(__file__))


class Named(list):
    """A list whose named entries are also attributes (Snakemake's Namedlist, as scripts use it)."""

    def __init__(self, items=(), names=None):
        super().__init__(items)
        self._names = dict(names or {})
        for key, value in self._names.items():
            setattr(self, key, value)

    def items(self):
        return self._names.items()

    def keys(self):
        return self._names.keys()


class Job:
    """The ``snakemake`` object a script sees: built from the JSON a rule's params carry."""

    def __init__(self, rule: str, threads: int, log: str, params: dict, files: dict):
        self.rule = rule
        self.threads = threads
        self.log = Named([log] if log else [])
        self.input = Named(files["input"]["items"], files["input"]["names"])
        self.output = Named(files["output"]["items"], files["output"]["names"])
        self.params = Named(list(params.values()), params)
        self.wildcards = Named(list(files["wildcards"].values()), files["wildcards"])


def job_files(wildcards, input, output) -> str:
    """The JSON of a rule's ``params.files``: its input, output and wildcards."""

    def named(nl):
        return {"items": list(nl), "names": {k: v for k, v in nl.items()}}

    return json.dumps({"input": named(input), "output": named(output), "wildcards": dict(wildcards.items())})


def _job(request: dict) -> Job:
    return Job(request["rule"], request["threads"], request["log"], request["params"], request["files"])


# ----------------------------------------------------------------------------------------------
# running a script (in the forked child, or in the client's own process)
# ----------------------------------------------------------------------------------------------
def _execute(script: str, job: Job) -> int:
    """Run workflow/scripts/SCRIPT.py with ``snakemake`` = ``job``; its exit status."""
    import runpy
    import traceback

    if SCRIPTS not in sys.path:
        sys.path.insert(0, SCRIPTS)
    numba = sys.modules.get("numba")
    if numba is not None:  # imported by the worker: cap its pool at the job's threads
        numba.set_num_threads(max(1, min(job.threads, numba.config.NUMBA_NUM_THREADS)))
    else:  # read when numba is imported (by the script)
        os.environ["NUMBA_NUM_THREADS"] = str(job.threads)
    try:
        runpy.run_path(os.path.join(SCRIPTS, script + ".py"), init_globals={"snakemake": job}, run_name="__main__")
    except SystemExit as exc:
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    except BaseException:
        traceback.print_exc()
        sys.stderr.flush()
        return 1
    finally:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):
                pass
    return 0


# ----------------------------------------------------------------------------------------------
# client
# ----------------------------------------------------------------------------------------------
def _readline(fh) -> str:
    line = fh.readline()
    return line.decode().strip() if line else ""


def _ready(path: str, timeout: float = 120.0) -> bool:
    """Wait for a worker's socket while the worker that will open it is alive."""
    pidfile = os.path.join(os.path.dirname(path), "pid")  # the first worker's
    deadline = time.monotonic() + timeout
    while not os.path.exists(path):
        try:
            with open(pidfile) as fh:
                os.kill(int(fh.read()), 0)
        except (OSError, ValueError):
            return False
        if time.monotonic() > deadline:
            return False
        time.sleep(0.01)
    return True


def _local_job(owner: str) -> bool:
    """Whether this client descends from the Snakemake process ``owner`` (a job of its local
    executor): a cluster job inherits the environment, even on the same host, but must run
    where the cluster put it, not in the worker."""
    pid = os.getppid()
    for _ in range(8):
        if str(pid) == owner:
            return True
        try:
            with open(f"/proc/{pid}/stat") as fh:
                pid = int(fh.read().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            return not os.path.isdir("/proc")  # no /proc to ask (not Linux): trust the environment
        if pid <= 1:
            return False
    return False


def _run_via_worker(path: str, request: dict):
    """Exit status of the job run by the worker at ``path``; None if no worker answers there."""
    if not _ready(path):
        return None
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        sock.connect(path)
    except OSError:
        sock.close()
        return None
    with sock:
        socket.send_fds(sock, [b"J"], [1, 2])
        sock.sendall(json.dumps(request).encode() + b"\n")
        fh = sock.makefile("rb")
        first = _readline(fh)
        if not first.startswith("pid "):
            return None
        child = int(first.split()[1])

        def forward(signum, _frame):
            try:
                os.kill(child, signal.SIGTERM)
            except ProcessLookupError:
                pass

        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, forward)
        last = _readline(fh)
        if last.startswith("rc "):
            return int(last.split()[1])
        print(
            f"{request['rule']}: the worker's process for this job ended without a result "
            f"(killed, e.g. out of memory?); see {request['log'] or 'the log'}",
            file=sys.stderr,
        )
        return 1


def client(argv) -> int:
    t0 = time.time()
    rc = _client(argv)
    trace = os.environ.get(TRACE)
    if trace:  # one line per job (rule, start, end; epoch seconds), for benchmarks/bench_pipeline.py
        fd = os.open(trace, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        os.write(fd, f"{argv[1]}\t{t0:.6f}\t{time.time():.6f}\n".encode())
        os.close(fd)
    return rc


def _client(argv) -> int:
    script, rule, threads, log, params, files = argv
    request = dict(script=script, rule=rule, threads=int(threads), log=log)
    request.update(params=json.loads(params), files=json.loads(files))
    request.update(cwd=os.getcwd(), env=dict(os.environ))
    path = os.environ.get(ENV)
    if path and _local_job(os.environ.get(OWNER, "")):
        rc = _run_via_worker(path if script in LIGHT else path + ".late", request)
        if rc is not None:
            return rc
    return _execute(script, _job(request))


# ----------------------------------------------------------------------------------------------
# server
# ----------------------------------------------------------------------------------------------
def _preload() -> None:
    """Import what the fetch, preprocess, match and score jobs use, before the socket opens.
    numba's compiler starts (~0.4 s) in the first warm-up, once the worker already serves."""
    import cv2
    import numba  # noqa: F401
    import numpy  # noqa: F401

    # OpenCV's thread pool does not survive a fork (a child's cv2.setNumThreads then waits for
    # threads it does not have): the worker runs OpenCV single-threaded, a job sets its own.
    cv2.setNumThreads(1)

    import stereomatch
    from stereomatch import datasets, io, metrics, preprocess, timing  # noqa: F401

    for name in stereomatch.METHODS:  # every registered method's module (plugins included)
        stereomatch.registry.method_spec(name)
    for name in stereomatch.COSTS:
        stereomatch.registry.cost_spec(name)
    sys.path.insert(0, SCRIPTS)
    import job  # noqa: F401


#: Scripts that run in the first worker; the others (tables and figures: pandas, matplotlib,
#: seaborn, ~1 s of imports) run in a second one, forked from the first once it serves.
LIGHT = frozenset({"fetch_scene", "preprocess_scene", "match_pair", "score_disparity", "export_middeval3"})


def _preload_plotting() -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot  # noqa: F401
    import pandas  # noqa: F401
    import save_figure  # noqa: F401

    from stereomatch import figures, tables  # noqa: F401


def _child(conn: socket.socket, fds: list[int], request: dict) -> None:
    signal.signal(signal.SIGCHLD, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    signal.signal(signal.SIGINT, signal.default_int_handler)
    os.dup2(fds[0], 1)
    os.dup2(fds[1], 2)
    for fd in fds:
        os.close(fd)
    # The client's environment, but numba's settings stay the worker's: numba re-reads them when
    # it compiles, and refuses a NUMBA_NUM_THREADS other than the one its pool started with.
    numba_env = {k: v for k, v in os.environ.items() if k.startswith("NUMBA_")}
    os.environ.clear()
    os.environ.update({k: v for k, v in request["env"].items() if not k.startswith("NUMBA_")})
    os.environ.update(numba_env)
    os.chdir(request["cwd"])
    conn.sendall(f"pid {os.getpid()}\n".encode())
    rc = _execute(request["script"], _job(request))
    try:
        conn.sendall(f"rc {rc}\n".encode())
    except OSError:
        pass
    os._exit(rc)


def _listen(path: str) -> socket.socket:
    srv = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    tmp = path + ".tmp"
    if os.path.exists(tmp):
        os.unlink(tmp)
    srv.bind(tmp)
    srv.listen(64)
    os.rename(tmp, path)  # the socket appears only once its server is ready
    return srv


def _accept_loop(srv: socket.socket, path: str, parent: int, idle: list) -> None:
    """Fork a child per job until ``parent`` is gone; run the ``idle`` tasks (short, one at a
    time) while no job is waiting."""
    try:
        while os.getppid() == parent:
            srv.settimeout(0 if idle else 1.0)
            try:
                conn, _ = srv.accept()
            except (TimeoutError, BlockingIOError):
                if idle:
                    idle.pop(0)()
                continue
            conn.settimeout(None)
            try:
                _, fds, _, _ = socket.recv_fds(conn, 1, 2)
                with conn.makefile("rb") as fh:
                    request = json.loads(fh.readline())
            except (OSError, ValueError):
                conn.close()
                continue
            if os.fork() == 0:
                srv.close()
                _child(conn, fds, request)
            conn.close()
            for fd in fds:
                os.close(fd)
    finally:
        srv.close()
        try:
            os.unlink(path)
        except OSError:
            pass


def _warm_up(method: str, cost: str, options: dict):
    """An idle task: load (or compile, the first time) one combination's kernels here, so that
    every job forked later finds them loaded instead of loading them itself (~20-50 ms a job).
    The worker runs numba's workqueue threading layer, the one that is safe to fork after use."""

    def task():
        from stereomatch import timing

        try:
            timing.warm_up(method, cost, **options)
        except Exception as exc:  # a broken plugin must not take the worker down
            print(f"worker: warm-up of {method}-{cost} failed: {exc}", file=sys.stderr)

    return task


def serve(path: str, parent: int, warm: list | None = None) -> int:
    """Serve jobs on the Unix socket ``path`` (and the plotting ones on ``path``.late) until
    the process ``parent`` is gone; ``warm``: the (method, cost, options) the run will match."""
    _preload()
    signal.signal(signal.SIGCHLD, signal.SIG_IGN)  # children are reaped by the kernel
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))  # through the finally: socket removed
    srv = _listen(path)
    me = os.getpid()

    def fork_plotting_server():
        if os.fork() == 0:
            srv.close()
            _preload_plotting()
            _accept_loop(_listen(path + ".late"), path + ".late", me, [])
            os._exit(0)

    _accept_loop(srv, path, parent, [*(_warm_up(*w) for w in warm or ()), fork_plotting_server])
    return 0


def main(argv) -> int:
    if len(argv) == 7 and argv[0] == "run":
        return client(argv[1:])
    if len(argv) in (3, 4) and argv[0] == "serve":
        return serve(argv[1], int(argv[2]), json.loads(argv[3]) if len(argv) == 4 else None)
    usage = (
        "worker.py run SCRIPT RULE THREADS LOG PARAMS_JSON FILES_JSON | worker.py serve SOCKET PARENT_PID [WARM_JSON]"
    )
    print(f"usage: {usage}", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
