"""Optional ZeroMQ CURVE authentication and encryption of the link.

Key files are ZeroMQ's own certificate format (``zmq.auth``): ``NAME.key`` holds the public key
(safe to copy), ``NAME.key_secret`` the key pair (mode 0600). The drone needs its own secret
file and a directory of the public keys of the stations allowed to connect; a station needs its
own secret file and the drone's public file. Binding anything but loopback requires CURVE
unless ``allow_insecure`` is given explicitly (:func:`check_bind_policy`).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import zmq
import zmq.auth
from zmq.auth.thread import ThreadAuthenticator

from drone_link.link.endpoints import Endpoints
from drone_link.link.errors import LinkSecurityError


@dataclass(frozen=True)
class KeyPair:
    """Z85-encoded CURVE keys (40 bytes each); ``secret`` is ``None`` for a public-only file."""

    public: bytes
    secret: bytes | None = None


@dataclass(frozen=True)
class ServerSecurity:
    """Drone side: its key pair and the directory of authorised station public keys."""

    keypair: KeyPair
    authorized_dir: Path


@dataclass(frozen=True)
class ClientSecurity:
    """Station side: its key pair and the drone's public key."""

    keypair: KeyPair
    server_public: bytes


def generate_keypair(out_dir: Path, name: str, *, overwrite: bool = False) -> tuple[Path, Path]:
    """Write ``NAME.key`` and ``NAME.key_secret`` (0600) into ``out_dir``; returns both paths."""
    if not name or any(c in name for c in "/\\") or name.startswith("."):
        raise LinkSecurityError(f"bad key name {name!r}")
    out_dir = Path(out_dir)
    public, secret = out_dir / f"{name}.key", out_dir / f"{name}.key_secret"
    if not overwrite and (public.exists() or secret.exists()):
        raise LinkSecurityError(f"{public} or {secret} exists (--force replaces them)")
    out_dir.mkdir(parents=True, exist_ok=True)
    old_umask = os.umask(0o077)
    try:
        zmq.auth.create_certificates(str(out_dir), name)
    finally:
        os.umask(old_umask)
    secret.chmod(0o600)
    public.chmod(0o644)
    return public, secret


def load_keypair(path: Path) -> KeyPair:
    """Read a certificate file (``.key_secret`` for a pair, ``.key`` for a public key)."""
    try:
        public, secret = zmq.auth.load_certificate(str(path))
    except (OSError, ValueError) as exc:
        raise LinkSecurityError(f"cannot read CURVE key file {path}: {exc}") from exc
    return KeyPair(public=public, secret=secret)


def load_server_security(secret_file: Path, authorized_dir: Path) -> ServerSecurity:
    """Drone key pair from ``secret_file``; station public keys ``*.key`` in ``authorized_dir``."""
    pair = load_keypair(secret_file)
    if pair.secret is None:
        raise LinkSecurityError(f"{secret_file} holds no secret key")
    if not Path(authorized_dir).is_dir() or not any(Path(authorized_dir).glob("*.key")):
        raise LinkSecurityError(f"no authorised public keys (*.key) in {authorized_dir}")
    return ServerSecurity(keypair=pair, authorized_dir=Path(authorized_dir))


def load_client_security(secret_file: Path, server_public_file: Path) -> ClientSecurity:
    """Station key pair from ``secret_file`` and the drone's public key file."""
    pair = load_keypair(secret_file)
    if pair.secret is None:
        raise LinkSecurityError(f"{secret_file} holds no secret key")
    return ClientSecurity(keypair=pair, server_public=load_keypair(server_public_file).public)


def check_bind_policy(
    endpoints: Endpoints, security: ServerSecurity | None, *, allow_insecure: bool
) -> None:
    """Refuse to bind a non-loopback interface without CURVE unless ``allow_insecure``."""
    if security is None and not endpoints.is_loopback and not allow_insecure:
        raise LinkSecurityError(
            f"binding {endpoints.host} (not loopback) without CURVE keys would let anyone on the "
            "network fly the drone: give keys (hapteleop keys) or allow insecure explicitly"
        )


def apply_server(sock: zmq.Socket, security: ServerSecurity) -> None:
    """Make ``sock`` (before bind) a CURVE server with the drone's key pair."""
    sock.curve_secretkey = security.keypair.secret
    sock.curve_publickey = security.keypair.public
    sock.curve_server = True


def apply_client(sock: zmq.Socket, security: ClientSecurity) -> None:
    """Make ``sock`` (before connect) a CURVE client of the drone."""
    sock.curve_secretkey = security.keypair.secret
    sock.curve_publickey = security.keypair.public
    sock.curve_serverkey = security.server_public


def start_authenticator(context: zmq.Context, security: ServerSecurity) -> ThreadAuthenticator:
    """ZAP handler that admits only the public keys in ``security.authorized_dir``; stop() it."""
    auth = ThreadAuthenticator(context)
    auth.start()
    auth.configure_curve(domain="*", location=str(security.authorized_dir))
    return auth
