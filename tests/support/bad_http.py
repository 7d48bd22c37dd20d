#!/usr/bin/env python3
"""An HTTP server that misbehaves on purpose, for the shared cache's deadline tests.

    python3 tests/support/bad_http.py MODE

listens on 127.0.0.1 (a free port), prints the port, and answers every connection so:

- silent:     reads the request and never answers (nor reads a body, so a PUT stalls);
- drip:       answers `200` with a 1 MiB body, one byte a second, headers included;
- drip-body:  answers `200` claiming a 3 MiB body at once, then sends it a byte a second;
- stall-body: answers `200` claiming a 3 MiB body at once, then sends nothing.

Loopback only; bounded: it exits after LIFETIME seconds or when its stdin closes, whichever
comes first, and holds at most MAX_CONNECTIONS at once.
"""
import socket
import sys
import threading
import time

LIFETIME = 180
MAX_CONNECTIONS = 256


def silent(conn):
    try:
        conn.recv(65536)
        time.sleep(LIFETIME)
    except OSError:
        pass


def drip(conn):
    body = 1 << 20
    head = f"HTTP/1.1 200 OK\r\nContent-Length: {body}\r\n\r\n".encode()
    try:
        conn.recv(65536)
        for i in range(len(head) + body):
            conn.sendall(head[i:i + 1] if i < len(head) else b"x")
            time.sleep(1)
    except OSError:
        pass


def body_then(each):
    def serve(conn):
        try:
            conn.recv(65536)
            conn.sendall(f"HTTP/1.1 200 OK\r\nContent-Length: {3 << 20}\r\n\r\n".encode())
            for _ in range(3 << 20):
                each(conn)
        except OSError:
            pass
    return serve


def drip_byte(conn):
    conn.sendall(b"x")
    time.sleep(1)


def main():
    mode = {
        "silent": silent,
        "drip": drip,
        "drip-body": body_then(drip_byte),
        "stall-body": body_then(lambda conn: time.sleep(LIFETIME)),
    }[sys.argv[1]]
    server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    server.bind(("127.0.0.1", 0))
    server.listen(64)
    print(server.getsockname()[1], flush=True)
    threading.Thread(target=lambda: (sys.stdin.read(), os_exit()), daemon=True).start()
    threading.Timer(LIFETIME, os_exit).start()
    slots = threading.BoundedSemaphore(MAX_CONNECTIONS)
    while True:
        conn, _ = server.accept()
        slots.acquire()

        def serve(c=conn):
            try:
                mode(c)
            finally:
                c.close()
                slots.release()

        threading.Thread(target=serve, daemon=True).start()


def os_exit():
    import os
    os._exit(0)


if __name__ == "__main__":
    main()
