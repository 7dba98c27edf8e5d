"""100 concurrent games through qlearn serve's API: requests per second and the move
latency (p50, p99), against ``qlearn serve`` running in its own process.

    python benchmarks/bench_serve.py [--games 100] [--think 0.5] [--json]

Each player is a browser of its own and waits ``--think`` seconds a move on average, as
a person clicking quickly would; ``--think 0`` sends moves back to back (the latency
is then the queue of 100 players at the server's throughput).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import socket
import subprocess
import sys
import time

import httpx
import numpy as np


def serve() -> tuple[subprocess.Popen[bytes], str]:
    """``qlearn serve`` in a process of its own, as a user runs it."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    server = subprocess.Popen(
        [sys.executable, "-m", "qlearn", "serve", "--port", str(port)],
        stdout=subprocess.DEVNULL,
    )
    url = f"http://127.0.0.1:{port}"
    for _ in range(300):
        try:
            httpx.get(url + "/api/models")
            return server, url
        except httpx.TransportError:
            time.sleep(0.05)
    raise RuntimeError("qlearn serve did not start")


async def one_player(
    url: str, seed: int, games: int, think: float = 0.0
) -> tuple[list[float], int, int]:
    """A browser of its own (its cookie) playing ``games`` games at random, ``think``
    seconds between its moves on average."""
    rng = np.random.default_rng(seed)
    latencies, errors, requests = [], 0, 0
    async with httpx.AsyncClient(base_url=url, timeout=30) as c:
        g = (await c.post("/api/games", json={"side": "xo"[seed % 2]})).json()
        requests += 1
        for _ in range(games):
            while g["status"] == "your-turn":
                free = [i for i, v in enumerate(g["board"]) if v == ""]
                await asyncio.sleep(think * rng.random() * 2)
                t0 = time.perf_counter()
                r = await c.post(f"/api/games/{g['id']}/move", json={"cell": int(rng.choice(free))})
                latencies.append(time.perf_counter() - t0)
                requests += 1
                if r.status_code != 200:
                    errors += 1
                    break
                g = r.json()
            errors += g["status"] == "win"  # the agent lost: an error of another kind
            g = (await c.post(f"/api/games/{g['id']}/new")).json()
            requests += 1
    return latencies, errors, requests


async def players(
    url: str, n: int, rounds: int, think: float
) -> list[tuple[list[float], int, int]]:
    return list(await asyncio.gather(*(one_player(url, s, rounds, think) for s in range(n))))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--games", type=int, default=100, help="concurrent players")
    parser.add_argument("--rounds", type=int, default=5, help="games each plays")
    parser.add_argument(
        "--think", type=float, default=0.5, help="seconds a player takes per move, on average"
    )
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    server, url = serve()
    try:
        asyncio.run(one_player(url, 10_000, 1))  # warm: the solved game, the models
        t0 = time.perf_counter()
        results = asyncio.run(players(url, args.games, args.rounds, args.think))
        seconds = time.perf_counter() - t0
    finally:
        server.terminate()
        server.wait()
    lat = np.concatenate([np.array(r[0]) for r in results]) * 1000
    report = {
        "players": args.games,
        "think_seconds": args.think,
        "games": args.games * args.rounds,
        "requests": sum(r[2] for r in results),
        "errors": sum(r[1] for r in results),
        "seconds": seconds,
        "requests_per_second": sum(r[2] for r in results) / seconds,
        "move_ms_p50": float(np.percentile(lat, 50)),
        "move_ms_p99": float(np.percentile(lat, 99)),
    }
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(
            f"{report['players']} concurrent players ({args.think:g} s a move), "
            f"{report['games']} games, "
            f"{report['requests']:,} requests in {seconds:.1f} s: "
            f"{report['requests_per_second']:,.0f} requests/s, {report['errors']} errors; "
            f"move latency p50 {report['move_ms_p50']:.1f} ms, p99 {report['move_ms_p99']:.1f} ms"
        )


if __name__ == "__main__":
    main()
