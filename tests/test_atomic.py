"""Atomic outputs under SIGKILL: the target is never partial, and a dead writer's
temporary file is removed by the next write of the same target (a live one's is kept)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys

from trunkdyn.io.atomic import write_text_atomic

from .conftest import ROOT

WRITER = """
import sys, time
from trunkdyn.io.atomic import atomic_path
with atomic_path(sys.argv[1]) as tmp:
    tmp.write_text("half")
    print(tmp, flush=True)
    time.sleep(60)
"""


def _writer(target):
    env = dict(os.environ, PYTHONPATH=str(ROOT / "lib"))
    proc = subprocess.Popen([sys.executable, "-c", WRITER, str(target)], env=env,
                            stdout=subprocess.PIPE, text=True)
    tmp = proc.stdout.readline().strip()
    assert tmp, "writer did not start"
    return proc, tmp


def test_killed_writer_leaves_no_partial_target_and_its_temp_is_cleaned(tmp_path):
    target = tmp_path / "out.json"
    write_text_atomic(target, "old\n")
    dead, dead_tmp = _writer(target)
    dead.send_signal(signal.SIGKILL)
    dead.wait()
    assert target.read_text() == "old\n"                  # untouched by the killed write
    assert os.path.exists(dead_tmp)
    assert os.path.basename(dead_tmp).startswith(".out.json.")
    write_text_atomic(tmp_path / "other.json", "x")        # another target: not touched
    assert os.path.exists(dead_tmp)
    alive, alive_tmp = _writer(target)                     # the next writer of out.json
    try:
        assert not os.path.exists(dead_tmp)                # removes the dead one's
        write_text_atomic(target, "new\n")
        assert target.read_text() == "new\n"
        assert os.path.exists(alive_tmp)                   # a running writer's is kept
    finally:
        alive.kill()
        alive.wait()
    leftovers = sorted(p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp"))
    assert leftovers == [os.path.basename(alive_tmp)]
