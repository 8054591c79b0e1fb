#!/usr/bin/env python3
"""grpc.health.v1.Health/Check over plaintext HTTP/2, Python standard library only.

Usage: grpc_health_check.py HOST:PORT [--service NAME] [--timeout_s S] [--wait_s S]
Exit 0 when the answer is SERVING, 1 otherwise (the status or error is printed).

Just enough HTTP/2 (RFC 9113) for one unary call with prior knowledge: the connection preface,
an empty SETTINGS, one HEADERS block of literal HPACK fields (RFC 7541 6.2.2, no Huffman, no
table), one DATA frame with the gRPC length-prefixed HealthCheckRequest. The answer's DATA
holds HealthCheckResponse{status = 1 SERVING}; response headers are not decoded (a trailers-only
answer, i.e. an error status, carries no DATA and counts as not serving).
"""
import argparse
import socket
import struct
import sys
import time

DATA, HEADERS, RST_STREAM, SETTINGS, PING, GOAWAY = 0x0, 0x1, 0x3, 0x4, 0x6, 0x7
END_STREAM, ACK, END_HEADERS = 0x1, 0x1, 0x4
STATUS_NAMES = {0: "UNKNOWN", 1: "SERVING", 2: "NOT_SERVING", 3: "SERVICE_UNKNOWN"}


def frame(kind, flags, stream, payload=b""):
    return struct.pack(">I", len(payload))[1:] + bytes([kind, flags]) + struct.pack(
        ">I", stream) + payload


def hpack_length(value, prefix_bits=7):
    limit = (1 << prefix_bits) - 1
    if value < limit:
        return bytes([value])
    out = bytearray([limit])
    value -= limit
    while value >= 128:
        out.append((value & 0x7F) | 0x80)
        value >>= 7
    out.append(value)
    return bytes(out)


def literal_field(name, value):
    name, value = name.encode(), value.encode()
    return b"\x00" + hpack_length(len(name)) + name + hpack_length(len(value)) + value


def varint(data, pos):
    result, shift = 0, 0
    while True:
        byte = data[pos]
        result |= (byte & 0x7F) << shift
        pos += 1
        if not byte & 0x80:
            return result, pos
        shift += 7


def check(address, service, timeout_s):
    host, port = address.rsplit(":", 1)
    with socket.create_connection((host.strip("[]"), int(port)), timeout=timeout_s) as sock:
        request = b""
        if service:
            name = service.encode()
            request = b"\x0a" + hpack_length(len(name)) + name  # field 1, length-delimited
        fields = [(":method", "POST"), (":scheme", "http"),
                  (":path", "/grpc.health.v1.Health/Check"), (":authority", address),
                  ("content-type", "application/grpc"), ("te", "trailers")]
        block = b"".join(literal_field(n, v) for n, v in fields)
        sock.sendall(b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n" + frame(SETTINGS, 0, 0) +
                     frame(HEADERS, END_HEADERS, 1, block) +
                     frame(DATA, END_STREAM, 1, b"\x00" + struct.pack(">I", len(request)) +
                           request))
        buffer, body = b"", b""
        while True:
            while len(buffer) >= 9 and len(buffer) >= 9 + int.from_bytes(buffer[:3], "big"):
                length = int.from_bytes(buffer[:3], "big")
                kind, flags = buffer[3], buffer[4]
                stream = struct.unpack(">I", buffer[5:9])[0] & 0x7FFFFFFF
                payload, buffer = buffer[9:9 + length], buffer[9 + length:]
                if kind == SETTINGS and not flags & ACK:
                    sock.sendall(frame(SETTINGS, ACK, 0))
                elif kind == PING and not flags & ACK:
                    sock.sendall(frame(PING, ACK, 0, payload))
                elif kind == GOAWAY:
                    return None, "GOAWAY"
                elif stream == 1 and kind == RST_STREAM:
                    return None, "RST_STREAM"
                elif stream == 1 and kind == DATA:
                    body += payload
                if stream == 1 and kind in (DATA, HEADERS) and flags & END_STREAM:
                    if len(body) < 5:
                        return None, "no response message (an error status)"
                    message = body[5:5 + struct.unpack(">I", body[1:5])[0]]
                    status, pos = 0, 0
                    while pos < len(message):
                        key, pos = varint(message, pos)
                        value, pos = varint(message, pos)  # the response has varints only
                        if key == 0x08:
                            status = value
                    return status, STATUS_NAMES.get(status, str(status))
            chunk = sock.recv(65536)
            if not chunk:
                return None, "connection closed"
            buffer += chunk


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("address", help="HOST:PORT")
    parser.add_argument("--service", default="", help="service name; empty = the server")
    parser.add_argument("--timeout_s", type=float, default=2.0, help="per attempt, seconds")
    parser.add_argument("--wait_s", type=float, default=0.0,
                        help="retry until SERVING or this many seconds have passed")
    args = parser.parse_args()
    deadline = time.monotonic() + args.wait_s
    while True:
        try:
            status, text = check(args.address, args.service, args.timeout_s)
        except OSError as error:
            status, text = None, str(error)
        if status == 1 or time.monotonic() >= deadline:
            break
        time.sleep(0.2)
    print(f"{args.address} {args.service or '(server)'}: {text}")
    return 0 if status == 1 else 1


if __name__ == "__main__":
    sys.exit(main())
