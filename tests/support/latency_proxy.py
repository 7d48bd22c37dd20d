#!/usr/bin/env python3
"""A delaying TCP proxy for measuring the shared cache at a network's latency.

    python3 tests/support/latency_proxy.py UPSTREAM_PORT RTT_MS [LISTEN_PORT]

listens on 127.0.0.1 (LISTEN_PORT, or any free port), prints the port it listens on, and
forwards each connection to 127.0.0.1:UPSTREAM_PORT, holding every chunk for half the round
trip in each direction: a request and its answer cost RTT_MS more, a new connection one
RTT_MS more again (its handshake), streams keep their bandwidth. Loopback only; bounded: at most MAX_CONNECTIONS at once (the rest wait in the
listen backlog) and at most BUFFER bytes held per direction of each.
"""
import collections
import socket
import sys
import threading
import time

MAX_CONNECTIONS = 256
BUFFER = 8 << 20
CHUNK = 64 << 10


def pump(src, dst, delay, finished):
    """Copies src to dst, each chunk `delay` seconds after it arrived; half-closes dst at EOF."""
    queue = collections.deque()
    held = [0]
    cv = threading.Condition()

    def read():
        while True:
            try:
                data = src.recv(CHUNK)
            except OSError:
                data = b""
            with cv:
                while held[0] > BUFFER:
                    cv.wait()
                queue.append((time.monotonic() + delay, data))
                held[0] += len(data)
                cv.notify_all()
            if not data:
                return

    def write():
        while True:
            with cv:
                while not queue:
                    cv.wait()
                due, data = queue.popleft()
                held[0] -= len(data)
                cv.notify_all()
            wait = due - time.monotonic()
            if wait > 0:
                time.sleep(wait)
            if not data:
                try:
                    dst.shutdown(socket.SHUT_WR)
                except OSError:
                    pass
                break
            try:
                dst.sendall(data)
            except OSError:
                break
        finished.release()

    threading.Thread(target=read, daemon=True).start()
    threading.Thread(target=write, daemon=True).start()


def serve(client, upstream_port, delay, slots):
    # The handshake's round trip, before anything the client sent moves on.
    time.sleep(2 * delay)
    try:
        upstream = socket.create_connection(("127.0.0.1", upstream_port))
    except OSError:
        client.close()
        slots.release()
        return
    for s in (client, upstream):
        s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    finished = threading.Semaphore(0)
    pump(client, upstream, delay, finished)
    pump(upstream, client, delay, finished)
    finished.acquire()
    finished.acquire()
    client.close()
    upstream.close()
    slots.release()


def main():
    if len(sys.argv) not in (3, 4):
        sys.exit(__doc__)
    upstream_port, rtt_ms = int(sys.argv[1]), float(sys.argv[2])
    listen_port = int(sys.argv[3]) if len(sys.argv) == 4 else 0
    delay = rtt_ms / 2000.0
    listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    listener.bind(("127.0.0.1", listen_port))
    listener.listen(128)
    print(listener.getsockname()[1], flush=True)
    slots = threading.Semaphore(MAX_CONNECTIONS)
    while True:
        slots.acquire()
        client, _ = listener.accept()
        threading.Thread(
            target=serve, args=(client, upstream_port, delay, slots), daemon=True
        ).start()


if __name__ == "__main__":
    main()
