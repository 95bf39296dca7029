#!/usr/bin/env python3
"""A lossy UDP relay for the UDP experiment (README.md here).

    lossy_relay.py LISTEN_PORT UPSTREAM_PORT P SEED

Listens on 127.0.0.1:LISTEN_PORT; for each client address it opens one socket to
127.0.0.1:UPSTREAM_PORT and relays datagrams both ways, dropping each one with probability P
(one seeded generator, both directions). No delay is added. On SIGTERM or SIGINT it prints how
many datagrams went each way and how many it dropped.
"""
import random
import select
import signal
import socket
import sys

listen_port, upstream_port = int(sys.argv[1]), int(sys.argv[2])
p, seed = float(sys.argv[3]), int(sys.argv[4])
rng = random.Random(seed)
front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
front.bind(("127.0.0.1", listen_port))
upstream_of = {}  # client address -> its socket towards upstream
client_of = {}  # that socket's fd -> (socket, client address)
stats = {"up": 0, "up_dropped": 0, "down": 0, "down_dropped": 0}


def stop(*_):
    print("relay:", ", ".join(f"{k} {v}" for k, v in stats.items()), flush=True)
    sys.exit(0)


signal.signal(signal.SIGTERM, stop)
signal.signal(signal.SIGINT, stop)
while True:
    ready, _, _ = select.select([front] + [s for s, _ in client_of.values()], [], [])
    for sock in ready:
        if sock is front:
            data, addr = front.recvfrom(65536)
            if addr not in upstream_of:
                up = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                up.connect(("127.0.0.1", upstream_port))
                upstream_of[addr] = up
                client_of[up.fileno()] = (up, addr)
            stats["up"] += 1
            if rng.random() < p:
                stats["up_dropped"] += 1
                continue
            try:
                upstream_of[addr].send(data)
            except OSError:
                pass  # upstream gone (the plant has finished)
        else:
            up, addr = client_of[sock.fileno()]
            try:
                data = up.recv(65536)
            except OSError:
                continue  # ICMP port unreachable: upstream gone
            stats["down"] += 1
            if rng.random() < p:
                stats["down_dropped"] += 1
                continue
            front.sendto(data, addr)
