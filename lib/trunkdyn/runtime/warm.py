"""Warm runner: DVC's per-trial stage commands run in a process that has already started.

A ``trunkdyn trials`` stage spends most of its time starting: importing numpy,
scipy.signal, xarray and the library, and loading the compiled kernels from their
cache, not analysing its two trials (measured: benchmarks/README.md, "The pipeline"). With
80 such stages a pipeline run pays the start-up 80 times. The warm runner pays it once:

- The first eligible command starts a **server** process (``trunkdyn _warm-server``)
  for its command's **profile** (:data:`COMMANDS`), which does that profile's start-up
  once (:func:`trunkdyn.cli.warmup.warm_up`) and listens on a UNIX socket private to
  the user (mode 0700 directory). ``stability``: import the library and analyse one small
  SYNTHETIC trial, loading every compiled kernel. ``model``: import sympy, Pyomo and
  CasADi and derive the equations of motion, their common sub-expressions and their NumPy
  functions (cached per process), which the model stages (rest lengths, muscle forces
  and spine stability of five subjects) would otherwise each derive again. ``notebook``: import
  papermill, nbclient, jupyter_client and nbconvert and load the HTML exporter's templates
  (the seven chapter stages' own start-up; each still starts its own Jupyter kernel).
- Each eligible command is then a small **client**: it sends its arguments, working
  directory and environment, and passes its own standard input, output and error (file
  descriptors, over the socket). The server **forks** a child that runs the command
  exactly as :func:`trunkdyn.cli.main` would, writing straight to the client's terminal
  or files; the client exits with the child's status. A client that is interrupted
  takes its child with it (the child's process group is killed).
- The socket's name is a fingerprint of the interpreter, the environment's packages,
  every source file of trunkdyn (size and modification time) and the variables that
  choose numerical code at process start (:data:`DISPATCH_ENV`): after an edit, or under
  another CPU dispatch setting, a client starts a fresh server, and the old one exits
  when idle (:data:`IDLE_S`).

Results are byte-identical to a command run on its own (the same code computes them;
tested). Eligible: the commands of :data:`COMMANDS`, when the command runs as a DVC stage
(``DVC_STAGE`` set by ``dvc repro``) or ``TRUNKDYN_WARM=1``; ``TRUNKDYN_WARM=0`` turns it
off. Whenever the server cannot be reached or started, the command runs in its own
process as before.
"""

from __future__ import annotations

import array
import hashlib
import json
import os
import selectors
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

__all__ = ["COMMANDS", "DISPATCH_ENV", "ENV_WARM", "IDLE_S", "enabled", "fingerprint",
           "socket_path", "run", "serve"]

#: Commands run warm → the profile of their server: the per-subject × condition stage
#: (80 in the study), the per-subject model stages (5 + 5) and the spine-stability stages
#: (5 fresh cycles analysed, 10 weaker-muscle cycles solved), which build the same model.
COMMANDS = {"trials": "stability", "rest-lengths": "model", "muscle-forces": "model",
            "spine-stability": "model", "notebook": "notebook"}
#: Environment variable: "1" forces the warm runner on, "0" off (default: on for
#: :data:`COMMANDS` run by ``dvc repro``, which sets ``DVC_STAGE``).
ENV_WARM = "TRUNKDYN_WARM"
#: Seconds the server waits for a request before it exits.
IDLE_S = 20.0
#: Seconds a client waits for a server it started to accept connections.
START_S = 60.0

#: The hidden command of the command line that runs the server.
SERVER_COMMAND = "_warm-server"

_PACKAGE = Path(__file__).resolve().parent.parent     # the trunkdyn package
_HEADER = struct.Struct("!I")


def enabled(command: str, environ=None) -> bool:
    """Whether ``command`` should run on the warm server."""
    env = os.environ if environ is None else environ
    flag = env.get(ENV_WARM, "").strip()
    if flag == "0" or command not in COMMANDS:
        return False
    return flag == "1" or bool(env.get("DVC_STAGE"))


#: Environment variables read once, at process start, that choose which numerical code
#: runs (SIMD loops, libm variants, BLAS kernels, threads): a forked child keeps the
#: server's, so a client with other values needs its own server (ARCHITECTURE.md,
#: "Verifying a run": rerunning under another CPU dispatch setting).
DISPATCH_ENV = ("NPY_DISABLE_CPU_FEATURES", "NPY_ENABLE_CPU_FEATURES", "GLIBC_TUNABLES",
                "OPENBLAS_CORETYPE", "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS",
                "MKL_NUM_THREADS", "NUMBA_CPU_NAME", "NUMBA_CPU_FEATURES", "NUMBA_OPT",
                "LD_PRELOAD", "LD_LIBRARY_PATH", "TRUNKDYN_THREADS")


def fingerprint() -> str:
    """Hash of the interpreter, its installed packages, trunkdyn's source files (path,
    size, modification time) and the :data:`DISPATCH_ENV` variables: a server serves only
    the code it has loaded, with the numerical code paths it started with."""
    h = hashlib.sha256()
    h.update(sys.executable.encode())
    h.update(sys.version.encode())
    for name in DISPATCH_ENV:
        h.update(f"{name}={os.environ.get(name)}\0".encode())
    for p in sorted({Path(sys.prefix) / "pyvenv.cfg", *map(Path, sys.path)}):
        try:
            st = p.stat()
        except OSError:
            continue
        h.update(f"{p}\0{st.st_mtime_ns}\0".encode())
    for p in sorted(_PACKAGE.rglob("*.py")):
        st = p.stat()
        h.update(f"{p.relative_to(_PACKAGE)}\0{st.st_size}\0{st.st_mtime_ns}\n".encode())
    return h.hexdigest()[:20]


def socket_path(fp: str | None = None, profile: str = "stability") -> Path:
    """The socket of ``profile``'s server for the current code, in a directory only the
    user can enter."""
    base = Path(os.environ.get("XDG_RUNTIME_DIR") or tempfile.gettempdir())
    d = base / f"trunkdyn-warm-{os.getuid()}"
    d.mkdir(mode=0o700, exist_ok=True)
    if d.stat().st_uid != os.getuid() or (d.stat().st_mode & 0o077):
        raise OSError(f"{d} is not private to this user")
    return d / f"{fp or fingerprint()}-{profile}.sock"


# --------------------------------------------------------------------------- client

def _connect(path: Path) -> socket.socket | None:
    s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        s.connect(str(path))
        return s
    except OSError:
        s.close()
        return None


#: Environment of a profile's server where it differs from its client's (``setdefault``):
#: the model stages' Ipopt runs on one BLAS thread (``trunkdyn muscle-forces``), and a
#: BLAS's threads are fixed when the server loads it.
SERVER_ENV = {"model": {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}}


def _start_server(path: Path, profile: str) -> socket.socket | None:
    env = dict(os.environ)
    for key, value in SERVER_ENV.get(profile, {}).items():
        env.setdefault(key, value)
    subprocess.Popen([sys.executable, "-m", "trunkdyn.cli", SERVER_COMMAND, str(path), profile],
                     env=env,
                     stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                     stderr=subprocess.DEVNULL, start_new_session=True, cwd="/",
                     close_fds=True)
    deadline = time.monotonic() + START_S
    while time.monotonic() < deadline:
        s = _connect(path)
        if s is not None:
            return s
        time.sleep(0.05)
    return None


def run(argv: list[str]) -> int | None:
    """Run ``trunkdyn argv`` on the warm server; its exit status, or None when no server
    could be reached (the caller then runs the command itself)."""
    command = next((a for a in argv if not a.startswith("-")), None)
    profile = COMMANDS.get(command, "stability")
    try:
        path = socket_path(profile=profile)
        conn = _connect(path) or _start_server(path, profile)
    except OSError:
        return None
    if conn is None:
        return None
    with conn:
        body = json.dumps({"argv": list(argv), "cwd": os.getcwd(),
                           "env": dict(os.environ)}).encode()
        fds = array.array("i", [0, 1, 2])
        try:
            conn.sendmsg([_HEADER.pack(len(body)), body],
                         [(socket.SOL_SOCKET, socket.SCM_RIGHTS, fds.tobytes())])
            reply = b""
            while len(reply) < 4:
                chunk = conn.recv(4 - len(reply))
                if not chunk:
                    return None
                reply += chunk
        except OSError:
            return None
    return _HEADER.unpack(reply)[0]


# --------------------------------------------------------------------------- server

def _recv_request(conn: socket.socket) -> tuple[dict, list[int]]:
    fds = array.array("i")
    msg, anc, _flags, _addr = conn.recvmsg(_HEADER.size, socket.CMSG_LEN(3 * fds.itemsize))
    for level, kind, data in anc:
        if level == socket.SOL_SOCKET and kind == socket.SCM_RIGHTS:
            fds.frombytes(data[:len(data) - len(data) % fds.itemsize])
    (size,) = _HEADER.unpack(msg)
    body = b""
    while len(body) < size:
        chunk = conn.recv(size - len(body))
        if not chunk:
            raise ConnectionError("client went away")
        body += chunk
    return json.loads(body), list(fds)


def _child(request: dict, fds: list[int], listener: socket.socket, main) -> None:
    """In the forked child: become the command ``main(argv)`` (never returns)."""
    code = 70
    try:
        os.setpgid(0, 0)
        listener.close()
        for target, fd in zip((0, 1, 2), fds):
            os.dup2(fd, target)
        for fd in fds:
            os.close(fd)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        signal.signal(signal.SIGINT, signal.default_int_handler)
        sys.stdin = open(0, "r", encoding="utf-8", closefd=False)
        sys.stdout = open(1, "w", encoding="utf-8", closefd=False)
        sys.stderr = open(2, "w", encoding="utf-8", closefd=False)
        os.chdir(request["cwd"])
        os.environ.clear()
        os.environ.update(request["env"])
        os.environ[ENV_WARM] = "0"                       # never recurse
        code = main(request["argv"])
    except SystemExit as exc:                             # argparse usage errors, --help
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    except BaseException:                                 # pragma: no cover - a bug
        import traceback

        traceback.print_exc()
    finally:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):                 # e.g. a closed pipe
                pass
        os._exit(code)


def _handle(conn: socket.socket, listener: socket.socket, busy: list, main) -> None:
    with conn:
        request, fds = _recv_request(conn)
        pid = os.fork()
        if pid == 0:
            conn.close()
            _child(request, fds, listener, main)
        for fd in fds:
            os.close(fd)
        busy.append(pid)
        try:
            pidfd = os.pidfd_open(pid)
            with selectors.DefaultSelector() as sel:
                sel.register(pidfd, selectors.EVENT_READ)
                sel.register(conn, selectors.EVENT_READ)
                while True:
                    ready = {key.fileobj for key, _ in sel.select()}
                    if pidfd in ready:
                        break
                    if conn in ready and not conn.recv(1):   # the client has gone
                        try:
                            os.killpg(pid, signal.SIGTERM)
                        except ProcessLookupError:
                            pass
                        sel.unregister(conn)
            os.close(pidfd)
            status = os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1])
            try:
                conn.sendall(_HEADER.pack(status if status >= 0 else 128 - status))
            except OSError:
                pass
        finally:
            busy.remove(pid)


def serve(path: Path, main, warm_up) -> None:
    """Call ``warm_up()`` (the profile's start-up), then serve requests on ``path`` until
    idle for :data:`IDLE_S`: each is ``main(argv)`` in a forked child (the command line's
    entry point)."""
    warm_up()
    path = Path(path)
    tmp = path.with_suffix(f".{os.getpid()}.tmp")
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    listener.bind(str(tmp))
    listener.listen(16)
    inode = os.stat(tmp).st_ino
    try:
        os.rename(tmp, path)              # atomically replaces a stale socket
        listener.settimeout(1.0)
        busy: list = []
        last = time.monotonic()
        while True:
            try:
                conn, _ = listener.accept()
            except socket.timeout:
                if busy:
                    last = time.monotonic()
                elif time.monotonic() - last > IDLE_S or not path.exists():
                    break
                continue
            conn.settimeout(None)
            last = time.monotonic()
            threading.Thread(target=_handle, args=(conn, listener, busy, main),
                             daemon=True).start()
    finally:
        listener.close()
        try:
            if os.stat(path).st_ino == inode:   # still ours, not a newer server's
                path.unlink()
        except OSError:
            pass
