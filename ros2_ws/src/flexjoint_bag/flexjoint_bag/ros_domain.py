"""ROS_DOMAIN_IDs leased with a lock file, so that test sessions, demos and benchmarks on one machine never
share one.

A lease is an exclusive `flock` on `<lock dir>/<id>.lock` (default lock dir `/tmp/flexjoint-ros-domains`, or
FLEXJOINT_DOMAIN_LOCK_DIR), held by an open file descriptor for as long as the lease lives: the kernel
releases it when the process exits, even on SIGKILL, so a crashed run never blocks an id.
`scripts/run_demo.sh` takes its domains the same way with flock(1) (the same flock(2) locks), so a demo and
a test session exclude each other too.

Ids come from 1..101: 0 is the default domain everyone else uses, and with Fast DDS's port mapping (7400 +
250 id + ...) ids above 101 put the participants' unicast ports into Linux's ephemeral port range
(32768-60999), where another socket may already hold them. A released id is passed over for COOLDOWN_S while
others are free: a participant killed on it stays in its peers' graphs for its lease duration (20 s by
default).
"""

from __future__ import annotations

import fcntl
import os
import time
from pathlib import Path

__all__ = ["COOLDOWN_S", "DOMAIN_IDS", "DomainLease", "lease_domains", "lock_dir"]

DOMAIN_IDS = range(1, 102)
COOLDOWN_S = 25.0


def lock_dir() -> Path:
    """The lock directory (created on first use, writable by everyone)."""
    path = Path(os.environ.get("FLEXJOINT_DOMAIN_LOCK_DIR", "/tmp/flexjoint-ros-domains"))
    path.mkdir(mode=0o1777, parents=True, exist_ok=True)
    return path


class DomainLease:
    """Domain ids held until `release()` (or process exit). `ids[0]` is the first."""

    def __init__(self, ids: list[int], fds: list[int], directory: Path) -> None:
        self.ids = ids
        self._fds = fds
        self._dir = directory

    @property
    def id(self) -> int:
        return self.ids[0]

    def release(self) -> None:
        """Give the ids back; each is then passed over for COOLDOWN_S by other leases."""
        for domain, fd in zip(self.ids, self._fds, strict=True):
            try:
                os.utime(self._dir / f"{domain}.lock")  # the release time starts the cool-down
            except OSError:
                pass
            os.close(fd)
        self._fds = []
        self.ids = []

    def __enter__(self) -> DomainLease:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.release()


def _try_lock(path: Path) -> int | None:
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return None
    return fd


def _cooled(directory: Path, domain: int, now: float) -> bool:
    """True if the id was never used or released (or taken) at least COOLDOWN_S ago."""
    try:
        return now - (directory / f"{domain}.lock").stat().st_mtime >= COOLDOWN_S
    except FileNotFoundError:
        return True


def lease_domains(count: int = 1, *, timeout_s: float = 60.0) -> DomainLease:
    """Lease `count` free domain ids (not necessarily consecutive).

    Ids released less than COOLDOWN_S ago are taken only when no other id is free. Raises RuntimeError naming
    the lock directory when fewer than `count` ids are free for `timeout_s`. A lease that is never released is
    held until the process exits (the descriptors stay open).
    """
    if count < 1 or count > len(DOMAIN_IDS):
        raise ValueError(f"count: got {count}; accepted: 1..{len(DOMAIN_IDS)}")
    directory = lock_dir()
    start = os.getpid() % len(DOMAIN_IDS)  # spread concurrent callers over the range
    order = [DOMAIN_IDS[(start + i) % len(DOMAIN_IDS)] for i in range(len(DOMAIN_IDS))]
    deadline = time.monotonic() + timeout_s
    while True:
        now = time.time()
        ids: list[int] = []
        fds: list[int] = []
        for pass_cooled in (True, False):
            for domain in order:
                if len(ids) == count:
                    break
                if domain in ids or _cooled(directory, domain, now) != pass_cooled:
                    continue
                fd = _try_lock(directory / f"{domain}.lock")
                if fd is not None:
                    ids.append(domain)
                    fds.append(fd)
        if len(ids) == count:
            for fd in fds:
                os.ftruncate(fd, 0)
                os.write(fd, f"{os.getpid()}\n".encode())
            return DomainLease(ids, fds, directory)
        for fd in fds:
            os.close(fd)
        if time.monotonic() >= deadline:
            raise RuntimeError(
                f"no {count} free ROS domain ids in {DOMAIN_IDS.start}..{DOMAIN_IDS.stop - 1} "
                f"for {timeout_s:g} s (locks in {directory})"
            )
        time.sleep(0.2)
