"""A client of `vcm drive --ocu` that stops reading, with a small receive buffer, as a slow link
or a stuck browser would: the server must not block, must drop for it (newest wins) and keep
serving the others; once it reads again it gets the newest state, not a backlog; a client that
never reads again is closed.

Usage: python3 slow_client.py HOST PORT PAUSE_S OUT.json
Exit 0 when the session worked; OUT.json has the state sequence numbers seen after the pause.
"""
import base64
import json
import os
import socket
import struct
import sys
import time


def frame(opcode, payload):
    mask = os.urandom(4)
    n = len(payload)
    head = bytes([0x80 | opcode])
    if n < 126:
        head += bytes([0x80 | n])
    elif n < 65536:
        head += bytes([0x80 | 126]) + struct.pack(">H", n)
    else:
        head += bytes([0x80 | 127]) + struct.pack(">Q", n)
    return head + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(payload))


def read_exact(s, n):
    buf = b""
    while len(buf) < n:
        chunk = s.recv(n - len(buf))
        if not chunk:
            raise EOFError("closed")
        buf += chunk
    return buf


def read_frame(s):
    """The next message, its fragments joined (a long one, as the advertise, may come in
    several frames); pings are answered on the way, as every WebSocket client does."""
    msg_op, parts = None, []
    while True:
        b0, b1 = read_exact(s, 2)
        n = b1 & 0x7F
        if n == 126:
            n = struct.unpack(">H", read_exact(s, 2))[0]
        elif n == 127:
            n = struct.unpack(">Q", read_exact(s, 8))[0]
        op, data = b0 & 0x0F, read_exact(s, n)
        if op == 9:
            s.sendall(frame(10, data))
            continue
        if op == 0:
            parts.append(data)
        else:
            msg_op, parts = op, [data]
        if b0 & 0x80:
            return msg_op, b"".join(parts)


def main():
    host, port, pause, out_path = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 32 * 1024)
    s.connect((host, port))
    key = base64.b64encode(os.urandom(16)).decode()
    s.sendall((f"GET / HTTP/1.1\r\nHost: {host}:{port}\r\nUpgrade: websocket\r\n"
               f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
               "Sec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: foxglove.websocket.v1\r\n\r\n")
              .encode())
    resp = b""
    while b"\r\n\r\n" not in resp:
        resp += s.recv(1)
    if b" 101 " not in resp.split(b"\r\n")[0]:
        raise SystemExit(f"no upgrade: {resp!r}")
    subs = {}
    while len(subs) == 0:
        op, data = read_frame(s)
        if op == 1:
            m = json.loads(data)
            if m.get("op") == "advertise":
                for c in m["channels"]:
                    subs[c["id"]] = c["topic"]
    s.sendall(frame(1, json.dumps({"op": "subscribe", "subscriptions": [
        {"id": cid, "channelId": cid} for cid in subs]}).encode()))
    # Read a little, then stop reading.
    seqs_before, t0 = [], time.time()
    while time.time() - t0 < 1.0:
        op, data = read_frame(s)
        if op == 2 and data[0] == 1 and subs.get(struct.unpack("<I", data[1:5])[0]) == "/vcm/state":
            seqs_before.append(json.loads(data[13:])["seq"])
    time.sleep(pause)
    # Read again: what arrives is the newest state after what the buffers held.
    seqs_after, t1 = [], time.time()
    while time.time() - t1 < 2.0:
        op, data = read_frame(s)
        if op == 2 and data[0] == 1 and subs.get(struct.unpack("<I", data[1:5])[0]) == "/vcm/state":
            seqs_after.append(json.loads(data[13:])["seq"])
    # Stop reading for good: the server gives up on it (its write pending too long), so what
    # is left to read ends with the connection closed.
    time.sleep(8.0)
    s.settimeout(3.0)
    closed = False
    try:
        while True:
            read_frame(s)
    except EOFError:
        closed = True
    except (socket.timeout, ConnectionResetError):
        closed = isinstance(sys.exc_info()[1], ConnectionResetError)
    s.close()
    json.dump({"before": seqs_before, "after": seqs_after, "pause_s": pause,
               "closed_by_server": closed}, open(out_path, "w"))


if __name__ == "__main__":
    main()
