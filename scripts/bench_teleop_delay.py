"""Teleoperation over a delayed link, through the real processes: the paper's §4 experiment
(simulated drone, relay, haptic loop with the scripted mock hand, recorder) at several
round-trip delays, with the force cue plain and passive.

    .venv/bin/python scripts/bench_teleop_delay.py [--rtt-ms 0,100,300,600,1000]
        [--jitter 0.2] [--loss-pct 2] [--modes off,tank] [--seed 0] [--out DIR]

Each run is ``experiment --link-delay RTT/2,JITTER·RTT/2,LOSS --passivity MODE`` (one-way
delay half the round trip, each direction). Prints one row per run: measured round trip
(p50, p99), the net energy the cue put into the hand, the handle's swing after the releases
(peak-to-peak and frequency), velocity RMSE per axis, v_obs peak, collisions and the
real-time factor; writes ``DIR/teleop_delay.json`` and ``DIR/teleop_delay.png``. Minutes
per run (the experiment is 56 s of drone time, slower on a loaded host).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from drone_link.link.impairment import LinkImpairment, RelayConfig
from station.experiment import ExperimentConfig, run_experiment
from station.teleop.passivity import PassivityMode


def _row(rtt_ms: float, mode: str, s: dict) -> str:
    rtt = s.get("link_rtt_ms") or {"p50": float("nan"), "p99": float("nan")}
    v = s["velocity_rmse_mps"]
    return (
        f"| {rtt_ms:6.0f} | {mode:8s} | {rtt['p50']:6.0f} / {rtt['p99']:6.0f} | "
        f"{s['haptic_energy_in_J']:+7.3f} | {s['handle_oscillation_mm']:5.1f} mm @ "
        f"{s.get('handle_oscillation_hz', 0.0):4.1f} Hz | "
        f"{v['x']:.3f} {v['y']:.3f} {v['z']:.3f} | {s['max_v_obs_mps']:.2f} | "
        f"{s['collisions']} | {s['realtime_factor']:.2f} |"
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rtt-ms", default="0,100,300,600,1000")
    parser.add_argument("--jitter", type=float, default=0.2, help="jitter as a share of delay")
    parser.add_argument("--loss-pct", type=float, default=2.0)
    parser.add_argument("--modes", default="off,tank")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("teleop_delay_runs"))
    args = parser.parse_args()
    rtts = [float(x) for x in args.rtt_ms.split(",")]
    modes = [PassivityMode(m) for m in args.modes.split(",")]
    args.out.mkdir(parents=True, exist_ok=True)
    results = []
    print("| RTT set [ms] | cue | RTT p50 / p99 [ms] | energy in [J] | swing after release "
          "| RMSE x y z [m/s] | v_obs max | coll. | rt factor |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|")
    for rtt_ms in rtts:
        one_way = rtt_ms / 2e3
        loss = args.loss_pct / 100 if rtt_ms > 0 else 0.0
        impairment = LinkImpairment(one_way, args.jitter * one_way, loss)
        delay = None if impairment.is_none else RelayConfig(impairment, impairment)
        for mode in modes:
            run_dir = args.out / f"rtt{rtt_ms:g}_{mode.value}"
            config = ExperimentConfig(
                out_dir=run_dir, seed=args.seed, overwrite=True, link_delay=delay, passivity=mode
            )
            summary = run_experiment(config, lambda line: None)
            results.append({"rtt_set_ms": rtt_ms, "passivity": mode.value, **summary})
            print(_row(rtt_ms, mode.value, summary), flush=True)
    (args.out / "teleop_delay.json").write_text(json.dumps(results, indent=2) + "\n")
    _plot(results, args.out / "teleop_delay.png")
    print(f"wrote {args.out / 'teleop_delay.json'} and {args.out / 'teleop_delay.png'}")
    return 0


def _plot(results: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(12, 3.5))
    for mode in sorted({r["passivity"] for r in results}):
        rows = [r for r in results if r["passivity"] == mode]
        x = [r["rtt_set_ms"] for r in rows]
        axes[0].plot(x, [r["haptic_energy_in_J"] for r in rows], "o-", label=mode)
        axes[1].plot(x, [r["handle_oscillation_mm"] for r in rows], "o-", label=mode)
        axes[2].plot(x, [max(r["velocity_rmse_mps"].values()) for r in rows], "o-", label=mode)
    for ax, title in zip(
        axes, ("net energy into the hand [J]", "handle swing after release [mm]",
               "worst velocity RMSE [m/s]"), strict=True
    ):  # fmt: skip
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("round trip set [ms]")
        ax.grid(alpha=0.3)
    axes[0].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    sys.exit(main())
