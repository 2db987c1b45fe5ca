"""The environment: the hashed lock is complete, and it installs with the project's installer.

`tools/setup.sh` installs `environment.lock` with a pinned uv (`tools/installer.txt`), with
`uv pip sync --require-hashes`. These tests catch the two ways that set-up can break:
a requirement of a locked package (an extra such as ``urllib3[socks]`` included) that the
lock does not pin, so an installer would have to ask the index for it; and a lock that the
project's own installer refuses in an empty environment.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import pytest
from packaging.markers import default_environment
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name
from packaging.version import Version

from .conftest import ROOT

LOCK = ROOT / "environment.lock"
_PIN = re.compile(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==([^\s;\\]+)\s*(?:;\s*([^\\]*?))?\s*\\?$")


def parse_lock(text: str) -> list[tuple[str, Version, str | None, int]]:
    """[(canonical name, version, marker or None, number of hashes)] of a uv-compiled lock
    (a universal lock may pin one name twice, under exclusive markers)."""
    pins: list[tuple[str, Version, str | None, int]] = []
    for line in text.splitlines():
        m = _PIN.match(line)
        if m:
            pins.append((canonicalize_name(m.group(1)), Version(m.group(2)), m.group(3), 0))
        elif pins and line.strip().startswith("--hash=sha256:"):
            name, v, marker, n = pins[-1]
            pins[-1] = (name, v, marker, n + 1)
        elif line and not line.startswith((" ", "#")):
            raise AssertionError(f"unexpected lock line: {line!r}")
    return pins


def pins_here(pins) -> dict[str, tuple[Version, int]]:
    """The pins whose marker holds on this machine: {name: (version, number of hashes)}."""
    here: dict[str, tuple[Version, int]] = {}
    for name, version, marker, n in pins:
        if marker is None or _applies(Requirement(f"x; {marker}").marker):
            assert name not in here, f"{name} is pinned twice for this machine"
            here[name] = (version, n)
    return here


def top_level_requirements() -> list[Requirement]:
    reqs = []
    for line in (ROOT / "requirements.in").read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            reqs.append(Requirement(line))
    return reqs


def _applies(marker, extra: str = "") -> bool:
    if marker is None:
        return True
    env = default_environment()
    env["extra"] = extra
    return marker.evaluate(env)


def test_parse_lock_reads_pins_markers_and_hashes():
    text = ("a-b==1.0 \\\n    --hash=sha256:00\\\n    --hash=sha256:11\n    # via x\n"
            "c==2.0 ; sys_platform == 'win32' \\\n    --hash=sha256:22\n")
    pins = parse_lock(text)
    assert pins == [("a-b", Version("1.0"), None, 2),
                    ("c", Version("2.0"), "sys_platform == 'win32'", 1)]
    assert pins_here(pins) == ({"a-b": (Version("1.0"), 2)} if sys.platform != "win32" else
                               {"a-b": (Version("1.0"), 2), "c": (Version("2.0"), 1)})


def test_lock_pins_every_requirement_of_every_locked_package():
    """Walk the requirement graph from requirements.in with the installed metadata, extras
    included: every requirement that applies on this machine is pinned by the lock, at a
    version that satisfies it, with hashes, and is installed at exactly that version."""
    here = pins_here(parse_lock(LOCK.read_text()))
    problems: list[str] = []
    seen: set[tuple[str, str]] = set()
    todo = [(r, "requirements.in") for r in top_level_requirements()]
    reached: set[str] = set()
    while todo:
        req, by = todo.pop()
        name = canonicalize_name(req.name)
        if name not in here:
            problems.append(f"{req} (required by {by}) is not pinned by the lock")
            continue
        version, n_hashes = here[name]
        if not req.specifier.contains(version, prereleases=True):
            problems.append(f"{req} (required by {by}): the lock pins {version}")
        if n_hashes == 0:
            problems.append(f"{name}=={version} has no hash in the lock")
        reached.add(name)
        try:
            dist = metadata.distribution(name)
        except metadata.PackageNotFoundError:
            problems.append(f"{name}=={version} is locked but not installed")
            continue
        if Version(dist.version) != version:
            problems.append(f"{name} is installed at {dist.version}, the lock pins {version}")
        for extra in ("", *sorted(req.extras)):
            if (name, extra) in seen:
                continue
            seen.add((name, extra))
            for spec in dist.requires or []:
                sub = Requirement(spec)
                if sub.marker is None and extra:
                    continue                      # unconditional: walked with extra ""
                if _applies(sub.marker, extra):
                    todo.append((sub, f"{name}[{extra}]" if extra else name))
    assert not problems, "\n".join(problems)
    assert "pysocks" in reached, "selenium's urllib3[socks] extra was not walked"
    unused = sorted(set(here) - reached)
    assert not unused, f"pinned but required by nothing: {unused}"


def test_lock_installs_into_an_empty_environment_with_the_projects_installer(tmp_path):
    """`uv pip sync --require-hashes environment.lock` (tools/setup.sh's command) into an
    empty virtual environment succeeds, and pip finds no broken requirement there."""
    uv = Path(sys.prefix) / "installer" / "bin" / "uv"
    if not uv.exists():
        pytest.skip("the environment was not built by tools/setup.sh (no .venv/installer/bin/uv)")
    want = re.search(r"^uv==(\S+)", (ROOT / "tools" / "installer.txt").read_text(), re.M).group(1)
    assert subprocess.run([str(uv), "--version"], capture_output=True, text=True,
                          check=True).stdout.split()[1] == want
    venv = tmp_path / "venv"
    try:
        subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
        sync = subprocess.run([str(uv), "pip", "sync", "--quiet", "--require-hashes",
                               "--python", str(venv / "bin" / "python"), str(LOCK)],
                              capture_output=True, text=True, timeout=600)
        assert sync.returncode == 0, sync.stderr[-3000:]
        check = subprocess.run([str(venv / "bin" / "python"), "-m", "pip", "check"],
                               capture_output=True, text=True, timeout=120)
        assert check.returncode == 0, check.stdout + check.stderr
    finally:
        # the environment is 1.7 GB where the installer cannot link from its cache;
        # pytest keeps the temporary directories of its last three runs
        shutil.rmtree(venv, ignore_errors=True)


def test_setup_installs_with_the_pinned_installer_and_sync():
    """The set-up never installs the lock with the Python's own pip."""
    setup = (ROOT / "tools" / "setup.sh").read_text()
    assert re.search(r'"\$UV" pip sync .*--require-hashes environment\.lock', setup)
    assert "-r environment.lock" not in setup
