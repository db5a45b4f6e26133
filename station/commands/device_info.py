"""``hapteleop device-info``: the first thing to run with a haptic device.

Opens the device (omega.6 through the Force Dimension SDK, or the mock), prints the SDK
version, device type and name, force limits, then runs a loop for ``--duration`` seconds that
reads the handle and sends zero force every cycle (gravity compensation only), printing the
live position in D, and reports the loop rate achieved. Exit 0 when the device works; 1 with a
one-line reason and fix when it does not (no SDK, no device, permission, wrong device,
disconnect); 2 when the loop runs below ``--min-rate``.
"""

from __future__ import annotations

import argparse
import sys

from drone_link.cli.arguments import float_in, int_in

NAME = "device-info"
HELP = "check the haptic device: SDK, type, buttons, live position and the loop rate achieved"
ORDER = 20

PRINT_PERIOD_S = 0.5
"""Period of the live position lines [s]."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``--device``, ``--duration``, ``--index``, ``--min-rate``."""
    parser.add_argument(
        "--device",
        choices=("omega", "mock"),
        default="omega",
        help="omega: a Force Dimension omega.6 through the SDK (found from "
        "HAPTELEOP_DHD_LIBRARY, the library path, or FDSDK, the SDK root); mock: the virtual "
        "handle (default: omega)",
    )
    parser.add_argument(
        "--duration",
        type=float_in(0.0, 3600.0, low_open=True, unit="s"),
        default=2.0,
        metavar="S",
        help="seconds of the read/zero-force loop (default: 2)",
    )
    parser.add_argument(
        "--index",
        type=int_in(-1, 127),
        default=-1,
        help="SDK device index (default: -1, the first device)",
    )
    parser.add_argument(
        "--min-rate",
        type=float_in(0.0, unit="Hz"),
        default=1000.0,
        metavar="HZ",
        help="loop rate below which the check fails with exit code 2 (default: 1000)",
    )


def _fmt_mm(v: tuple[float, float, float]) -> str:
    return "(" + ", ".join(f"{1e3 * c:+7.2f}" for c in v) + ")"


def run(args: argparse.Namespace) -> int:
    """Open, describe, loop for ``args.duration`` s, report; see the module docstring."""
    import time

    from haptics.device import HapticDevice
    from haptics.mock import MockDevice
    from haptics.omega import OmegaConfig, OmegaDevice

    device: HapticDevice = (
        MockDevice() if args.device == "mock" else OmegaDevice(OmegaConfig(index=args.index))
    )
    zero = (0.0, 0.0, 0.0)
    with device:
        ident, caps = device.identity, device.capabilities
        if ident.sdk_version is not None:
            print("SDK:      Force Dimension SDK " + ".".join(map(str, ident.sdk_version)))
            print(f"library:  {ident.library_path}")
        type_text = f" (SDK type {ident.system_type})" if ident.system_type is not None else ""
        print(f"device:   {ident.name}{type_text}")
        limit_where = "device and software" if caps.device_force_limit else "software"
        print(
            f"force:    max {caps.max_force_N:g} N ({limit_where}), ramp-in "
            f"{device.limits.ramp_time_s:g} s"
        )
        print(f"workspace: radius {1e3 * caps.workspace_radius_m:g} mm")
        if isinstance(device, OmegaDevice):
            print(f"com rate: {device.com_freq_kHz():.2f} kHz (SDK)")
        print(f"loop:     {args.duration:g} s of read + zero force (live position in D, mm)")
        t0 = time.perf_counter()
        device.enable_force(True, t0)
        n, worst, t_prev, t_print = 0, 0.0, t0, t0
        state = device.read(t0)
        while True:
            t = time.perf_counter()
            if t - t0 >= args.duration:
                break
            state = device.read(t)
            device.set_force(zero, t)
            n += 1
            worst = max(worst, t - t_prev)
            t_prev = t
            if t - t_print >= PRINT_PERIOD_S:
                t_print = t
                print(
                    f"  t={t - t0:5.2f} s  p_D={_fmt_mm(state.position)}  "
                    f"buttons={state.buttons:#06b}",
                    flush=True,
                )
        elapsed = t_prev - t0
        device.enable_force(False, t_prev)
    rate = n / elapsed if elapsed > 0.0 else 0.0
    print(f"buttons:  {state.buttons:#06b} (bit i = button i)")
    print(
        f"rate:     {n} cycles in {elapsed:.2f} s = {rate / 1e3:.2f} kHz, "
        f"worst period {1e3 * worst:.2f} ms"
    )
    if rate < args.min_rate:
        print(
            f"hapteleop device-info: loop rate {rate:.0f} Hz is below --min-rate "
            f"{args.min_rate:g} Hz: the machine is too loaded or the USB link too slow",
            file=sys.stderr,
        )
        return 2
    print(f"device OK: {device.identity.name}")
    return 0
