"""`python -m cacda_bench.sitl SCENE [--speed K]`: PX4 SITL-compatible MAVLink endpoints.

Every UAV of the scene starts on the ground, disarmed, and gets PX4 SITL instance i's links
(system id i + 1; offboard/API link: binds UDP 14580 + i, sends to 14540 + i; GCS link: binds
18570 + i, sends to 14550). Real-time pacing by default, K times faster with --speed K.
Connect with pymavlink (`udpin:0.0.0.0:14540`), MAVSDK (`udp://:14540`), MAVROS
(`fcu_url:=udp://:14540@127.0.0.1:14580`) or QGroundControl (UDP 14550, automatic).
"""

from __future__ import annotations

import argparse
import logging
import signal
import sys
import time

from cacda_bench.errors import UserInputError

TICK = 0.02  # s of sim time between I/O passes (5 physics steps)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m cacda_bench.sitl", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene")
    ap.add_argument("--speed", type=float, default=1.0, help="sim seconds per wall second")
    ap.add_argument("--port-offset", type=int, default=0, help="added to every port (several benches)")
    ap.add_argument("--duration", type=float, default=0.0, help="stop after this many sim seconds (0: never)")
    ap.add_argument("--vehicle", default=None)
    args = ap.parse_args(argv)
    if not args.speed > 0:
        print(f"error: --speed {args.speed} must be > 0", file=sys.stderr)
        return 2
    if not args.duration >= 0:
        print(f"error: --duration {args.duration} must be >= 0 s (0: never stop)", file=sys.stderr)
        return 2
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    try:
        return serve(args)
    except UserInputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


def serve(args: argparse.Namespace) -> int:
    from cacda_bench.mavlink.endpoint import VehicleEndpoint
    from cacda_bench.mavlink.transport import check_port_offset
    from cacda_bench.px4.commander import Commander
    from cacda_bench.sim.world import Sim

    def stop(signum: int, frame: object) -> None:
        raise KeyboardInterrupt  # a clean stop on SIGTERM too: sockets closed, stats reported

    signal.signal(signal.SIGTERM, stop)
    sim = Sim(args.scene, vehicle=args.vehicle, on_ground=True)
    check_port_offset(args.port_offset, sim.n)
    cmd = Commander(sim)
    eps: list[VehicleEndpoint] = []
    try:
        for i in range(sim.n):
            eps.append(VehicleEndpoint(sim, cmd, i, args.port_offset))
        print(f"{sim.scene.id}: {sim.n} vehicle(s) on PX4 SITL ports "
              f"(instance 0: udp 14580 -> 14540, gcs 18570 -> 14550; offset {args.port_offset}); "
              f"speed x{args.speed:g}", flush=True)
        steps = round(TICK / sim.timing.physics_dt)
        t0 = time.monotonic()
        while args.duration <= 0 or sim.time < args.duration:
            for ep in eps:
                ep.poll()
            cmd.tick(TICK)
            sim.advance(steps)
            for ep in eps:
                ep.stream()
            lag = (t0 + sim.time / args.speed) - time.monotonic()
            if lag > 0:
                time.sleep(lag)
    except KeyboardInterrupt:
        pass
    finally:
        for ep in eps:
            ep.close()
            if ep.stats:
                logging.info("uav%d link stats: %s", ep.index, dict(ep.stats))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
