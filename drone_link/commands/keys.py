"""``hapteleop keys``: make a CURVE key pair for the drone link (docs/protocol.md §Security)."""

from __future__ import annotations

import argparse
from pathlib import Path

from drone_link.cli.arguments import output_dir

NAME = "keys"
HELP = "make a CURVE key pair (NAME.key public, NAME.key_secret private) for the drone link"
ORDER = 80


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``--out DIR`` (required), ``--name NAME``, ``--force``."""
    parser.add_argument("--out", type=Path, required=True, metavar="DIR", help="output directory")
    parser.add_argument(
        "--name",
        default="station",
        help="key name, e.g. 'drone' on the vehicle, 'station' or 'recorder' (default: station)",
    )
    parser.add_argument("--force", action="store_true", help="overwrite an existing key pair")


def run(args: argparse.Namespace) -> int:
    """Write the pair and say where each half goes."""
    from drone_link.link.security import generate_keypair

    public, secret = generate_keypair(output_dir(args.out), args.name, overwrite=args.force)
    print(f"public key: {public}  (copy to the other side)")
    print(f"secret key: {secret}  (keep here, mode 0600)")
    return 0
