"""Claim a private ROS_DOMAIN_ID, so that concurrent cells and tests never cross-talk.

A domain is claimed by holding an exclusive ``flock`` on ``<lock_dir>/<id>.lock``. The lock
belongs to the open file, which the launcher hands to every node it starts (``fileno``): the
kernel releases it when the last process of the cell has closed it, so a crashed run never
leaves a domain blocked and no cell claims a domain that processes of an earlier one still use.
"""

from __future__ import annotations

import fcntl
import os
import tempfile
from pathlib import Path
from typing import IO

#: Domain ids 0-101 map to valid DDS ports on every OS; 0 is the default everyone shares.
FIRST_PRIVATE_DOMAIN = 10
LAST_PRIVATE_DOMAIN = 101
DEFAULT_LOCK_DIR = Path(tempfile.gettempdir()) / "vamat-domains"


class DomainUnavailableError(RuntimeError):
    """Every private domain id is taken by another running cell or test."""


class DomainClaim:
    """A claimed domain id; call ``release()`` (or use as a context manager) when done."""

    def __init__(self, domain_id: int, handle: IO[str] | None) -> None:
        self.domain_id = domain_id
        self._handle = handle

    def fileno(self) -> int | None:
        """Return the lock's file descriptor (None when the domain is used without a claim)."""
        return None if self._handle is None else self._handle.fileno()

    def release(self) -> None:
        """Close this process's handle; the lock ends when no process of the cell holds it open."""
        if self._handle is not None:
            self._handle.close()  # not LOCK_UN: that would unlock it for the nodes holding it too
            self._handle = None

    def __enter__(self) -> DomainClaim:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.release()


def claim_domain(domain_id: int | None = None, lock_dir: Path = DEFAULT_LOCK_DIR) -> DomainClaim:
    """Claim ``domain_id``, or the first free private id when it is None.

    A fixed id is claimed when free, and used without a claim when another vamat process
    holds it (the user asked for it explicitly, e.g. to join a running cell).
    """
    lock_dir.mkdir(parents=True, exist_ok=True)
    candidates = (
        [domain_id] if domain_id is not None
        else _rotated(range(FIRST_PRIVATE_DOMAIN, LAST_PRIVATE_DOMAIN + 1), os.getpid())
    )
    for candidate in candidates:
        handle = (lock_dir / f"{candidate}.lock").open("w")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.close()
            continue
        return DomainClaim(candidate, handle)
    if domain_id is not None:
        return DomainClaim(domain_id, None)
    raise DomainUnavailableError(
        f"all ROS domain ids {FIRST_PRIVATE_DOMAIN}-{LAST_PRIVATE_DOMAIN} are in use (locks in {lock_dir})"
    )


#: Where Fast DDS 2 (Jazzy) and Fast DDS 3 look for their default XML profile.
DDS_PROFILE_VARIABLES = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")


def isolated_environment(domain_id: int, base: dict[str, str] | None = None,
                         dds_profile: Path | None = None) -> dict[str, str]:
    """Return an environment whose ROS processes see only each other, on this host.

    ``dds_profile``, a Fast DDS XML profile, applies unless the environment already names one.
    """
    env = dict(os.environ if base is None else base)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.pop("ROS_STATIC_PEERS", None)
    env["PYTHONUNBUFFERED"] = "1"
    if dds_profile is not None and not any(env.get(name) for name in DDS_PROFILE_VARIABLES):
        env.update(dict.fromkeys(DDS_PROFILE_VARIABLES, str(dds_profile)))
    return env


def _rotated(ids: range, offset: int) -> list[int]:
    """Start the search at a pid-dependent id, so concurrent claimers rarely contend."""
    values = list(ids)
    start = offset % len(values)
    return values[start:] + values[:start]
