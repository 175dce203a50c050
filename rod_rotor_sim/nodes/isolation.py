"""ROS_DOMAIN_ID allocation for runs that must never see each other on one host.

A domain id is claimed by holding an exclusive ``flock`` on
``<tmp>/rod_rotor_sim_domains/<id>.lock``
for as long as the returned file stays open; a crashed holder releases it automatically.  Tests
take ids 1..100 (test/conftest.py), the demo 101..200, so neither collides with the other.
"""
from __future__ import annotations

import fcntl
import os
import tempfile
from pathlib import Path
from typing import IO

LOCK_DIR = Path(tempfile.gettempdir()) / 'rod_rotor_sim_domains'


def claim_domain_id(first: int, last: int) -> tuple[int, IO]:
    """Lock a free id in ``first..last`` (starting at a pid-dependent offset so that concurrent
    claimers rarely probe the same ids); return ``(id, open lock file)``.  Keep the file open
    while the domain is in use.
    """
    LOCK_DIR.mkdir(exist_ok=True)
    ids = list(range(first, last + 1))
    start = os.getpid() % len(ids)
    for domain in ids[start:] + ids[:start]:
        fh = open(LOCK_DIR / f'{domain}.lock', 'w')
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.close()
            continue
        return domain, fh
    raise RuntimeError(f'no free ROS_DOMAIN_ID in {first}..{last}')


def user_runtime_dir() -> Path | None:
    """``<tmp>/rod_rotor_sim-<uid>`` (mode 0700, created if need be), or None if unwritable."""
    path = Path(tempfile.gettempdir()) / f'rod_rotor_sim-{os.getuid()}'
    try:
        path.mkdir(mode=0o700, exist_ok=True)
    except OSError:
        return None
    return path if os.access(path, os.W_OK) else None


def claim_simulator_namespace(domain_id: int, namespace: str) -> tuple[IO | None, int | None]:
    """The host's lock of "the simulator of ``namespace`` in ROS domain ``domain_id``": an
    exclusive ``flock`` on ``<user runtime dir>/simulator-d<id><namespace>.lock`` held for as
    long as the returned file stays open (a killed holder releases it).  It decides at once,
    without waiting for DDS discovery, which of two simulators of this user on this host is the
    newcomer.  Returns ``(open file, None)`` when claimed, ``(None, pid of the holder)`` when
    another process holds it, ``(None, None)`` when no lock can be taken (no writable
    directory; the caller's discovery check still applies) or this process holds it already
    (two simulator nodes of one process: tests, tools).
    """
    base = user_runtime_dir()
    if base is None:
        return None, None
    name = f'simulator-d{int(domain_id)}{namespace.rstrip("/") or "/"}'.replace('/', '~')
    path = base / f'{name}.lock'
    try:
        fh = open(path, 'a+')
    except OSError:
        return None, None
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        fh.seek(0)
        text = fh.read().strip()
        fh.close()
        holder = int(text) if text.isdigit() else -1
        return None, (None if holder == os.getpid() else holder)
    fh.seek(0)
    fh.truncate()
    fh.write(f'{os.getpid()}\n')
    fh.flush()
    return fh, None
