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
