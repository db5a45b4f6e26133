"""CURVE keys and policy: key files, the non-loopback rule, and that only an authorised
station can fly the drone or read its telemetry."""

from __future__ import annotations

import stat
import time

import pytest
import zmq
from link_test_helpers import running_server, wait_until
from link_vehicle_stub import StubVehicle

from drone_link.link.endpoints import Endpoints
from drone_link.link.errors import LinkSecurityError
from drone_link.link.protocol import Sequencer, encode_message
from drone_link.link.security import (
    ClientSecurity,
    apply_client,
    check_bind_policy,
    generate_keypair,
    load_client_security,
    load_keypair,
    load_server_security,
)
from drone_link.link.server import LinkServer
from drone_link.messages import Command, FlightMode
from station.cli import main as cli_main


def test_generate_writes_a_public_file_and_a_private_secret(tmp_path) -> None:
    public, secret = generate_keypair(tmp_path, "drone")
    assert stat.S_IMODE(secret.stat().st_mode) == 0o600
    pair, pub_only = load_keypair(secret), load_keypair(public)
    assert pair.public == pub_only.public and len(pair.public) == 40
    assert pair.secret is not None and pub_only.secret is None
    assert zmq.curve_public(pair.secret) == pair.public
    with pytest.raises(LinkSecurityError):
        generate_keypair(tmp_path, "drone")
    generate_keypair(tmp_path, "drone", overwrite=True)
    assert load_keypair(public).public != pair.public


def test_keys_command_writes_the_pair_and_refuses_to_overwrite(tmp_path, capsys) -> None:
    assert cli_main(["keys", "--out", str(tmp_path), "--name", "station"]) == 0
    assert (tmp_path / "station.key").is_file() and (tmp_path / "station.key_secret").is_file()
    assert cli_main(["keys", "--out", str(tmp_path), "--name", "station"]) == 1
    err = capsys.readouterr().err
    assert "--force" in err and "Traceback" not in err


def test_loading_bad_or_missing_keys_raises_a_link_error(tmp_path) -> None:
    (tmp_path / "junk.key").write_text("not a certificate")
    with pytest.raises(LinkSecurityError):
        load_keypair(tmp_path / "missing.key_secret")
    public, _ = generate_keypair(tmp_path / "a", "drone")
    with pytest.raises(LinkSecurityError, match="no secret"):
        load_server_security(public, tmp_path / "a")
    with pytest.raises(LinkSecurityError, match="authorised"):
        load_server_security(tmp_path / "a" / "drone.key_secret", tmp_path / "empty")


def test_binding_beyond_loopback_needs_keys_or_an_explicit_opt_out() -> None:
    lan = Endpoints(host="0.0.0.0", port=6000)
    with pytest.raises(LinkSecurityError, match="not loopback"):
        check_bind_policy(lan, None, allow_insecure=False)
    check_bind_policy(lan, None, allow_insecure=True)
    check_bind_policy(Endpoints(), None, allow_insecure=False)
    with pytest.raises(LinkSecurityError):
        LinkServer(StubVehicle(), lan)


def _push(endpoints: Endpoints, context: zmq.Context, security: ClientSecurity | None):
    sock = context.socket(zmq.PUSH)
    sock.linger = 0
    if security is not None:
        apply_client(sock, security)
    sock.connect(endpoints.command_url)
    return sock


def _sub(endpoints: Endpoints, context: zmq.Context, security: ClientSecurity | None):
    sock = context.socket(zmq.SUB)
    sock.linger = 0
    if security is not None:
        apply_client(sock, security)
    sock.setsockopt(zmq.SUBSCRIBE, b"")
    sock.connect(endpoints.telemetry_url)
    return sock


@pytest.mark.integration
def test_only_an_authorised_station_flies_and_listens(tmp_path) -> None:
    generate_keypair(tmp_path / "drone", "drone")
    generate_keypair(tmp_path / "authorized", "station")
    generate_keypair(tmp_path / "intruder", "intruder")
    server_security = load_server_security(
        tmp_path / "drone" / "drone.key_secret", tmp_path / "authorized"
    )
    drone_public = tmp_path / "drone" / "drone.key"
    station = load_client_security(tmp_path / "authorized" / "station.key_secret", drone_public)
    intruder = load_client_security(tmp_path / "intruder" / "intruder.key_secret", drone_public)

    vehicle = StubVehicle()
    vehicle.mode = FlightMode.FLYING
    context = zmq.Context()
    try:
        with running_server(vehicle, security=server_security) as server:
            ep = server.endpoints
            socks = {
                name: (_push(ep, context, sec), _sub(ep, context, sec))
                for name, sec in (("station", station), ("intruder", intruder), ("plain", None))
            }
            for i, (name, (push, _)) in enumerate(socks.items()):
                seq = Sequencer(sender=100 + i)
                for _ in range(5):
                    v = {"station": 0.1, "intruder": 1.0, "plain": 1.5}[name]
                    frames = encode_message(Command(t=0.0, v_des=(v, 0.0, 0.0)), seq.next(0.0))
                    push.send_multipart(frames, zmq.NOBLOCK)
            assert wait_until(lambda: len(vehicle.commands) >= 1)
            time.sleep(0.3)
            received = {name: sub.poll(300) != 0 for name, (_, sub) in socks.items()}
    finally:
        context.destroy(linger=0)
    assert {c.v_des[0] for c in vehicle.commands} == {0.1}
    assert received == {"station": True, "intruder": False, "plain": False}
