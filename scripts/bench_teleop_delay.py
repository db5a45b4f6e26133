"""Teleoperation over a delayed link, through the real processes: the paper's §4 experiment
(simulated drone, relay, haptic loop with the scripted mock hand, recorder) at several
round-trip delays and mismatch gains K_e, with the force cue plain and passive.

    .venv/bin/python scripts/bench_teleop_delay.py [--rtt-ms 0,300,1000] [--k-e 100,1000]
        [--modes off,tank] [--also K_E/RTT_MS/MODE,...] [--jitter 0.2] [--loss-pct 2]
        [--seed 0] [--out DIR] [--resume]

Each run is ``experiment --link-delay RTT/2,JITTER·RTT/2,LOSS --passivity MODE --k-e K_E``
(one-way delay half the round trip, each direction; no relay at 0): the grid of ``--k-e`` ×
``--rtt-ms`` × ``--modes``, then the single runs of ``--also`` (a run whose processes fail
on a loaded host is flown once more; ``--resume`` keeps the finished runs in DIR). Prints one
row per run: measured round trip (p50, p99), the net energy the cue put into the hand (all,
and during the pushes and releases only), the handle's ringing after the releases (largest
peak-to-peak, its frequency, the largest decay ratio per period, the most swings), velocity
RMSE, v_obs peak, collisions and the real-time factor. Then the linear analysis
(``station.teleop.delay_stability``): the drone's velocity response fitted on the forward
drive of the plain 0 ms run with the softest cue, and the round trip at which the plain cue
would go unstable for each K_e, with that response and with a drone that tracks at once.
Writes ``DIR/teleop_delay.json`` and ``DIR/teleop_delay.png``. About 1.5 minutes per run at
real time, 3 on a loaded host.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from drone_link.flightlog import FlightLogReader
from drone_link.link.impairment import LinkImpairment, RelayConfig
from drone_link.messages import Command, Estimate
from drone_link.vehicle.description import DEFAULT_VEHICLE, load_vehicle
from haptics.mock import MockParams
from station.errors import StationError
from station.experiment import ExperimentConfig, run_experiment, teleop_summary
from station.teleop.delay_stability import (
    HeldHandle,
    delay_margin_s,
    fit_velocity_response,
)
from station.teleop.force_cue import ForceCueParams
from station.teleop.passivity_mode import PassivityMode

FIT_WINDOW_S = (19.5, 27.0)
"""The forward drive at 0.12 m/s before the box's field (drone time [s]): the response fit."""


def _row(r: dict) -> str:
    rtt = r.get("link_rtt_ms") or {"p50": math.nan, "p99": math.nan}
    v = r["velocity_rmse_mps"]
    phases = r["haptic_energy_phases_J"]
    hands = phases["pushing"] + phases["returning"] + phases["after_release"]
    swings = max((x["swings"] for x in r["handle_releases"]), default=0)
    return (
        f"| {r['k_e_N_per_m']:5.0f} | {r['rtt_set_ms']:5.0f} | {r['passivity']:8s} | "
        f"{rtt['p50']:5.0f} / {rtt['p99']:5.0f} | {r['haptic_energy_in_J']:+6.2f} | "
        f"{hands:+6.2f} | {r['handle_oscillation_mm']:5.1f} mm @ "
        f"{r['handle_oscillation_hz']:3.1f} Hz | {r['handle_decay_ratio']:4.2f} | {swings:3d} | "
        f"{max(v.values()):.3f} | {r['max_v_obs_mps']:.2f} | {r['collisions']} | "
        f"{r['realtime_factor']:.2f} |"
    )


def _runs(args: argparse.Namespace) -> list[tuple[float, float, PassivityMode]]:
    grid = [
        (float(k), float(rtt), PassivityMode(m))
        for k in args.k_e.split(",")
        for rtt in args.rtt_ms.split(",")
        for m in args.modes.split(",")
    ]
    also = [tuple(x.split("/")) for x in args.also.split(",") if x]
    return grid + [(float(k), float(rtt), PassivityMode(m)) for k, rtt, m in also]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rtt-ms", default="0,300,1000", help="round trips set [ms]")
    parser.add_argument("--k-e", default="100,1000", help="mismatch gains K_e [N/m]")
    parser.add_argument("--modes", default="off,tank", help="passivity layers")
    parser.add_argument("--also", default="", help="more runs, K_E/RTT_MS/MODE,...")
    parser.add_argument("--jitter", type=float, default=0.2, help="jitter as a share of delay")
    parser.add_argument("--loss-pct", type=float, default=2.0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("teleop_delay_runs"))
    parser.add_argument(
        "--resume", action="store_true", help="keep the runs whose summary.json is in DIR"
    )
    args = parser.parse_args()
    try:
        runs = _runs(args)
    except ValueError as exc:
        parser.error(f"bad --k-e, --rtt-ms, --modes or --also: {exc}")
    args.out.mkdir(parents=True, exist_ok=True)
    results = []
    print(
        "| K_e [N/m] | RTT set [ms] | cue | RTT p50 / p99 [ms] | energy in [J] | of it, pushes "
        "and releases [J] | ringing after release | decay ratio | swings | worst RMSE [m/s] "
        "| v_obs max [m/s] | coll. | rt factor |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for k_e, rtt_ms, mode in runs:
        one_way = rtt_ms / 2e3
        loss = args.loss_pct / 100 if rtt_ms > 0 else 0.0
        impairment = LinkImpairment(one_way, args.jitter * one_way, loss)
        delay = None if impairment.is_none else RelayConfig(impairment, impairment)
        run_dir = args.out / f"ke{k_e:g}_rtt{rtt_ms:g}_{mode.value}"
        config = ExperimentConfig(
            out_dir=run_dir,
            seed=args.seed,
            overwrite=True,
            link_delay=delay,
            passivity=mode,
            cue=ForceCueParams(k_e_N_per_m=k_e),
        )
        summary = _fly(config, args.resume)
        if summary is None:
            continue
        results.append({"rtt_set_ms": rtt_ms, "run": run_dir.name, **summary})
        print(_row(results[-1]), flush=True)
        _write(args.out, results, {})  # so far, in case the sweep is stopped
    theory = _theory(results, args.out)
    _write(args.out, results, theory)
    _plot(results, theory, args.out / "teleop_delay.png")
    print(f"wrote {args.out / 'teleop_delay.json'} and {args.out / 'teleop_delay.png'}")
    return 0


def _fly(config: ExperimentConfig, resume: bool) -> dict | None:
    """The run's summary: with ``resume``, the one already in its folder (its teleoperation
    figures computed again from its log), else flown (once more if the processes fail to
    start or stop on a loaded host; None if that fails too)."""
    done = config.out_dir / "summary.json"
    if resume and done.exists():
        return {**json.loads(done.read_text()), **teleop_summary(config)}
    for attempt in (1, 2):
        try:
            return run_experiment(config, lambda line: None)
        except StationError as exc:
            print(f"{config.out_dir.name}: attempt {attempt} failed: {exc}", flush=True)
    return None


def _write(out: Path, results: list[dict], theory: dict) -> None:
    (out / "teleop_delay.json").write_text(
        json.dumps({"runs": results, "theory": theory}, indent=2) + "\n"
    )


def _forward_series(log: Path, alpha_rad: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Command and estimate along the camera heading α in H [m/s], on a 100 Hz grid of the
    drone's time over :data:`FIT_WINDOW_S`."""
    u = np.array([math.cos(alpha_rad), math.sin(alpha_rad), 0.0])
    cmd: list[tuple[float, float]] = []
    est: list[tuple[float, float]] = []
    with FlightLogReader(log) as reader:
        for entry in reader.iter_messages([Command.TOPIC, Estimate.TOPIC], *FIT_WINDOW_S):
            m = entry.message
            if isinstance(m, Command):
                cmd.append((m.t, float(np.dot(m.v_des, u))))
            elif isinstance(m, Estimate):
                est.append((m.t, float(np.dot(m.v, u))))
    t = np.arange(FIT_WINDOW_S[0], FIT_WINDOW_S[1], 0.01)
    c, e = np.array(cmd), np.array(est)
    return t, np.interp(t, c[:, 0], c[:, 1]), np.interp(t, e[:, 0], e[:, 1])


def _ms(value: float | None) -> str:
    return "never" if value is None else f"{value:.0f} ms"


def _theory(results: list[dict], out: Path) -> dict:
    """The response fitted on the plain 0 ms run with the softest cue, and the predicted
    unstable round trip [ms] for each K_e (None: stable at every delay)."""
    plain = [r for r in results if r["rtt_set_ms"] == 0 and r["passivity"] == "off"]
    base = min(plain, key=lambda r: r["k_e_N_per_m"], default=None)  # the softest cue
    if base is None:
        print("no plain 0 ms run: no velocity response fitted, no linear analysis")
        return {}
    alpha = load_vehicle(DEFAULT_VEHICLE).mount.heading_rad
    response = fit_velocity_response(*_forward_series(out / base["run"] / "flight.mcap", alpha))
    gains = sorted({r["k_e_N_per_m"] for r in results} | {300.0, 2000.0, 3000.0, 5000.0})
    margins = {}
    for k_e in gains:
        handle = HeldHandle.of(MockParams(), ForceCueParams(k_e_N_per_m=k_e))
        fitted = delay_margin_s(k_e, handle, response) * 1e3
        instant = delay_margin_s(k_e, handle, None) * 1e3
        margins[f"{k_e:g}"] = {  # None: stable at every delay
            "fitted_ms": fitted if math.isfinite(fitted) else None,
            "instant_ms": instant if math.isfinite(instant) else None,
        }
    print(
        f"velocity response fitted on {base['run']} ({FIT_WINDOW_S[0]}–{FIT_WINDOW_S[1]} s): "
        f"ω = {response.omega_rad_s:.2f} rad/s, ζ = {response.damping_ratio:.2f}"
    )
    for k_e, m in margins.items():
        print(
            f"K_e {k_e:>5s} N/m: the plain cue is unstable from a round trip of "
            f"{_ms(m['fitted_ms'])} (this drone), {_ms(m['instant_ms'])} (G = 1)"
        )
    return {"response": vars(response) | {"fit_run": base["run"]}, "unstable_rtt_ms": margins}


def _plot(results: list[dict], theory: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    series = sorted({(r["k_e_N_per_m"], r["passivity"]) for r in results})
    for k_e, mode in series:
        rows = sorted(
            (r for r in results if (r["k_e_N_per_m"], r["passivity"]) == (k_e, mode)),
            key=lambda r: r["rtt_set_ms"],
        )
        x = [r["rtt_set_ms"] for r in rows]
        style = {"off": "o-", "tank": "s--", "observer": "^:"}.get(mode, "x-")
        label = f"K_e {k_e:g}, {mode}"
        axes[0].plot(x, [r["haptic_energy_in_J"] for r in rows], style, label=label)
        axes[1].plot(x, [r["handle_decay_ratio"] for r in rows], style, label=label)
        axes[2].plot(x, [r["handle_oscillation_mm"] for r in rows], style, label=label)
    axes[1].axhline(1.0, color="k", lw=0.8)
    titles = (
        "net energy into the hand [J]",
        "decay ratio per period after release (≥ 1: sustained)",
        "ringing after release, peak to peak [mm]",
    )
    for ax, title in zip(axes, titles, strict=True):
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("round trip set [ms]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle("plain vs passive cue through the real processes", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    sys.exit(main())
