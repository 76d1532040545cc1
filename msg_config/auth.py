"""Lockstep authentication: per-pair secrets and message MACs (pure Python, no ROS import).

Anyone on the DDS domain can publish on a worker's topics and call its
services.  The manager therefore gives each worker pair a secret when it
spawns it (in the child's environment, never over a topic or a parameter),
and every lockstep message, settings change and summary carries an
HMAC-SHA256 (truncated to 128 bits) over a canonical encoding: each field
length-prefixed, floats struct-packed as big-endian float64s, so the MAC
never changes a payload value.  External workers read the secret from a file
that the user gives both sides (mode 0600; anything more open is refused).
No secret configured means no authentication: the ROS user's path
(``ros2 run biped_sim sim`` and a brain by hand) works as it always did.
"""

from __future__ import annotations

import hashlib
import hmac
import os
import secrets
import stat
import struct
import sys
from pathlib import Path
from typing import Iterable, Mapping

SECRET_ENV = "BIPED_LOCKSTEP_SECRET"   # hex; set by the manager for the pairs it spawns
MAC_BYTES = 16
MAC_LABEL = "hmac:"                    # how a MAC is written into a message label
MIN_SECRET_BYTES = 16

# What a MAC is about: a MAC made for one kind never verifies as another.
OBSERVATION = "observation"
TARGETS = "targets"
PARAMETERS = "parameters"
SUMMARY = "summary"
STATUS = "status"


class SecretError(ValueError):
    """A secret file that is missing, empty or readable by others."""


def new_secret() -> bytes:
    """Return a fresh random secret (one per worker pair and start)."""
    return secrets.token_bytes(32)


def secret_to_text(secret: bytes) -> str:
    return secret.hex()


def read_secret_file(path: str | os.PathLike) -> bytes:
    """Read a secret file: its stripped text is the key; refuse one that others can read."""
    path = Path(path).expanduser()
    try:
        mode = path.stat().st_mode
        text = path.read_text().strip()
    except OSError as exc:
        raise SecretError(f"secret file {path}: {exc.strerror or exc}") from None
    if mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise SecretError(
            f"secret file {path} has mode {stat.S_IMODE(mode):04o}: group or others can read "
            f"or write it; it must be readable by its owner only (chmod 600 {path})")
    if len(text) < MIN_SECRET_BYTES:
        raise SecretError(f"secret file {path}: the secret must be at least "
                          f"{MIN_SECRET_BYTES} characters (write one with "
                          f"python -m msg_config.auth {path})")
    return text.encode()


def write_secret_file(path: str | os.PathLike) -> Path:
    """Create a secret file with mode 0600 (it must not exist yet)."""
    path = Path(path)
    descriptor = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(descriptor, "w") as handle:
        handle.write(secret_to_text(new_secret()) + "\n")
    return path


def load_secret(secret_file: str = "", env: Mapping[str, str] | None = None) -> bytes | None:
    """Return the secret of this process: the file if named, else the manager's, else None."""
    if secret_file:
        return read_secret_file(secret_file)
    text = (os.environ if env is None else env).get(SECRET_ENV, "")
    return bytes.fromhex(text) if text else None


def _field(data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + data


def encode_floats(values: Iterable[float]) -> bytes:
    """Canonical bytes of an array of floats: big-endian float64s."""
    values = [float(v) for v in values]
    return struct.pack(f">{len(values)}d", *values)


def encode_pairs(pairs: Iterable[tuple[str, str]]) -> bytes:
    """Canonical bytes of (key, value) strings, in the order given."""
    return b"".join(_field(k.encode()) + _field(v.encode()) for k, v in pairs)


def mac(secret: bytes, kind: str, tag: str, payload: bytes) -> str:
    """Return the hex MAC of one message: its kind, its tag and its payload bytes."""
    message = _field(kind.encode()) + _field(tag.encode()) + _field(payload)
    return hmac.digest(secret, message, hashlib.sha256)[:MAC_BYTES].hex()


def verify(secret: bytes, given: str, kind: str, tag: str, payload: bytes) -> bool:
    """Whether ``given`` is the MAC of this message (constant-time comparison)."""
    return hmac.compare_digest(given.encode(), mac(secret, kind, tag, payload).encode())


def main(argv: list[str] | None = None) -> int:
    """Write a new secret file for external workers: ``python -m msg_config.auth FILE``."""
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print("usage: python -m msg_config.auth SECRET_FILE  (creates it, mode 0600)",
              file=sys.stderr)
        return 2
    try:
        print(f"wrote {write_secret_file(argv[0])} (mode 0600): give it to the manager "
              "(graph.secret_file) and to every external sim and brain (-p secret_file:=...)")
    except OSError as exc:
        print(f"error: {argv[0]}: {exc.strerror or exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
