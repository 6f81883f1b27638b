"""`python -m cacda_bench`: the bench's commands, each with its own --help."""

from __future__ import annotations

import sys

COMMANDS = (
    ("cacda_bench.eval SCENE", "fly the methods on a scene or a family: Table 5's metrics, figures, logs"),
    ("cacda_bench.train METHOD", "train CACDA-CRL, CACDA-DRL or PPO-NC with the paper's PPO (2-D trainer)"),
    ("cacda_bench.train.select RUN", "choose a trained run's actor on the training scenes"),
    ("cacda_bench.sitl SCENE", "PX4 SITL-compatible MAVLink endpoints (pymavlink, MAVSDK, MAVROS, QGC)"),
    ("cacda_bench.replay FILE.mcap", "a logged trial as a Rerun recording"),
    ("cacda_bench.demo", "a box flown through the emulated PX4 cascade, with what it measured"),
)


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    width = max(len(c) for c, _ in COMMANDS) + len("python -m ")
    print("cacda_bench: a MuJoCo multirotor bench with an emulated PX4 cascade. Commands:\n")
    for command, what in COMMANDS:
        print(f"  {'python -m ' + command:<{width}}  {what}")
    print("\nEach takes --help.")
    if args and args[0] not in ("-h", "--help"):
        print(f"\nerror: {args[0]!r} is not a command of `python -m cacda_bench`; use one above",
              file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
