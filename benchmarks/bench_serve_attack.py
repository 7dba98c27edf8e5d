"""The web attack's held figures, against ``qlearn serve`` in its own process: the
server's memory after 5,000 cookie-less requests, server errors among 200 clients x
20 requests at once, and a player's move latency while the heaviest requests one
request may make run beside it.

    python benchmarks/bench_serve_attack.py [--cookieless 5000] [--clients 200]
        [--requests 20] [--seconds 20] [--heavy train,plan,stream] [--json]

The heavy load is three sessions at once (``--heavy`` picks which), each at its
bound (docs/explanation/web.md, "The bound of one request's work"): training about 20 million steps
of the traffic problem, planning it at the largest gamma allowed (0.9962, a little
less each time, so the plan cache never answers), and a stream of 27,777 episodes
in pieces of 28 (30 s of work). The player meanwhile plays tic-tac-toe, a move
after another, from a session of its own. tests/attacks/test_web.py checks the
behaviour (bounded store, no server error, no stall); this prints the numbers.
"""

from __future__ import annotations

import argparse
import json
import threading
import time
from collections.abc import Callable
from pathlib import Path

import httpx
import numpy as np

from bench_serve import serve


def rss_mb(pid: int) -> float:
    """The process's resident memory (Linux's /proc), in MB."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise RuntimeError("no VmRSS in /proc: Linux only")


def cookieless(url: str, n: int) -> int:
    """``n`` requests that each come with no cookie and start a game (a new session
    with a game each); returns the count of server errors."""
    errors = 0
    with httpx.Client(base_url=url, timeout=30) as c:
        for _ in range(n):
            c.cookies.clear()
            errors += c.post("/api/games", json={"side": "o"}).status_code >= 500
    return errors


def crowd(url: str, clients: int, requests: int) -> list[int]:
    """``clients`` browsers at once, ``requests`` requests each (a game and its moves,
    a run trained a little, the models, an id that does not exist); every status."""
    statuses: list[int] = []

    def one(i: int) -> None:
        with httpx.Client(base_url=url, timeout=120) as c:
            game = c.post("/api/games", json={"side": "x", "seed": i})
            statuses.append(game.status_code)
            gid = game.json().get("id")
            run = c.post("/api/runs", json={"problem": "factory", "seed": i})
            statuses.append(run.status_code)
            rid = run.json().get("id")
            calls: list[Callable[[], httpx.Response]] = [
                lambda: c.post(f"/api/games/{gid}/move", json={"cell": i % 9}),
                lambda: c.post(f"/api/runs/{rid}/train", json={"episodes": 20}),
                lambda: c.get(f"/api/runs/{rid}"),
                lambda: c.get("/api/models"),
                lambda: c.get("/api/games/no-such-game"),
            ]
            for k in range(requests - 2):
                statuses.append(calls[k % len(calls)]().status_code)

    threads = [threading.Thread(target=one, args=(i,)) for i in range(clients)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return statuses


HEAVY = ("train", "plan", "stream")


def heavy(
    url: str, stop: threading.Event, which: tuple[str, ...] = HEAVY
) -> list[threading.Thread]:
    """The heaviest requests (``which`` of HEAVY), each in a session of its own,
    until ``stop``."""

    def train() -> None:
        with httpx.Client(base_url=url, timeout=120) as c:
            rid = c.post("/api/runs", json={"problem": "traffic"}).json()["id"]
            while not stop.is_set():
                c.post(f"/api/runs/{rid}/train", json={"episodes": 27_000})

    def plan() -> None:
        with httpx.Client(base_url=url, timeout=120) as c:
            k = 0
            while not stop.is_set():  # a new gamma each time: the plan cache misses
                c.post("/api/runs", json={"problem": "traffic", "gamma": 0.9962 - k * 1e-6})
                k += 1

    def stream() -> None:
        with httpx.Client(base_url=url, timeout=120) as c:
            rid = c.post("/api/runs", json={"problem": "traffic"}).json()["id"]
            while not stop.is_set():
                path = f"/api/runs/{rid}/stream?episodes=27777&piece=28"
                with c.stream("GET", path) as r:
                    for _ in r.iter_lines():
                        if stop.is_set():
                            break

    work = {"train": train, "plan": plan, "stream": stream}
    threads = [threading.Thread(target=work[name]) for name in which]
    for t in threads:
        t.start()
    return threads


def player(url: str, seconds: float) -> list[float]:
    """Moves one after another for ``seconds``; each move's latency in ms."""
    rng = np.random.default_rng(0)
    latencies: list[float] = []
    end = time.monotonic() + seconds
    with httpx.Client(base_url=url, timeout=120) as c:
        g = c.post("/api/games", json={"side": "x"}).json()
        while time.monotonic() < end:
            if g["status"] != "your-turn":
                g = c.post(f"/api/games/{g['id']}/new").json()
                continue
            free = [i for i, v in enumerate(g["board"]) if v == ""]
            t0 = time.perf_counter()
            r = c.post(f"/api/games/{g['id']}/move", json={"cell": int(rng.choice(free))})
            latencies.append((time.perf_counter() - t0) * 1000)
            g = r.json()
    return latencies


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cookieless", type=int, default=5_000, help="cookie-less requests")
    parser.add_argument("--clients", type=int, default=200, help="clients at once")
    parser.add_argument("--requests", type=int, default=20, help="requests each client makes")
    parser.add_argument("--seconds", type=float, default=20.0, help="seconds of heavy load")
    parser.add_argument(
        "--heavy", default=",".join(HEAVY), help=f"heavy requests at once, of {','.join(HEAVY)}"
    )
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    which = tuple(args.heavy.split(","))
    if not set(which) <= set(HEAVY):
        parser.error(f"--heavy {args.heavy!r}: each of {', '.join(HEAVY)}")
    server, url = serve()
    try:
        player(url, 1.0)  # warm: the solved game, the models, the kernels
        cookieless(url, 200)  # warm: the allocator's first sessions
        before = rss_mb(server.pid)
        cookieless_errors = cookieless(url, args.cookieless)
        after = rss_mb(server.pid)
        statuses = crowd(url, args.clients, args.requests)
        quiet = player(url, 3.0)
        stop = threading.Event()
        threads = heavy(url, stop, which)
        time.sleep(1.0)  # the heavy requests under way
        loaded = player(url, args.seconds)
        stop.set()
        for t in threads:
            t.join()
    finally:
        server.terminate()
        server.wait()
    report = {
        "cookieless_requests": args.cookieless,
        "cookieless_server_errors": cookieless_errors,
        "rss_mb_before": round(before, 1),
        "rss_mb_after": round(after, 1),
        "rss_mb_growth": round(after - before, 1),
        "crowd_clients": args.clients,
        "crowd_requests": len(statuses),
        "crowd_server_errors": sum(s >= 500 for s in statuses),
        "move_ms_p50_quiet": float(np.percentile(quiet, 50)),
        "move_ms_p99_quiet": float(np.percentile(quiet, 99)),
        "heavy": list(which),
        "moves_under_load": len(loaded),
        "move_ms_p50_under_load": float(np.percentile(loaded, 50)),
        "move_ms_p99_under_load": float(np.percentile(loaded, 99)),
    }
    if args.json:
        print(json.dumps(report, indent=2))
        return
    print(
        f"{args.cookieless:,} cookie-less requests: {cookieless_errors} server errors, "
        f"server memory {before:.0f} -> {after:.0f} MB ({after - before:+.1f} MB)\n"
        f"{args.clients} clients x {args.requests} requests at once: "
        f"{report['crowd_server_errors']} server errors of {len(statuses):,}\n"
        f"a player's move: p50 {report['move_ms_p50_quiet']:.1f} ms, "
        f"p99 {report['move_ms_p99_quiet']:.1f} ms alone; "
        f"p50 {report['move_ms_p50_under_load']:.1f} ms, "
        f"p99 {report['move_ms_p99_under_load']:.1f} ms beside {', '.join(which)} "
        f"({len(loaded)} moves in {args.seconds:g} s)"
    )


if __name__ == "__main__":
    main()
