#!/usr/bin/env python3
"""Reads TensorBoard event files on its own, without TensorFlow or protobuf: the record format
(uint64 length, masked CRC-32C of it, data, masked CRC-32C of the data; every CRC checked) and
the Event / Summary / Value messages decoded from protobuf's wire format by field number
(tensorflow/core/util/event.proto, tensorflow/core/framework/summary.proto).

    read_tfevents.py FILE...   prints one line per scalar: <tag> <step> <value>
                               and 'file_version <text>', 'session_start <step>' lines

Exits 1 naming the file and offset on a bad CRC, a truncated record or a malformed message."""
import struct
import sys


def crc32c(data):
    crc = 0xFFFFFFFF
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = (crc >> 1) ^ 0x82F63B78 if crc & 1 else crc >> 1
    return crc ^ 0xFFFFFFFF


def masked(data):
    c = crc32c(data)
    return (((c >> 15) | (c << 17)) + 0xA282EAD8) & 0xFFFFFFFF


assert crc32c(b"123456789") == 0xE3069283  # the CRC-32C check value


def fields(buf):
    """(field, wire type, value) of a protobuf message: ints for varints, bytes otherwise."""
    i = 0
    while i < len(buf):
        key, i = varint(buf, i)
        field, wire = key >> 3, key & 7
        if wire == 0:
            value, i = varint(buf, i)
        elif wire == 1:
            value, i = buf[i:i + 8], i + 8
        elif wire == 2:
            n, i = varint(buf, i)
            value, i = buf[i:i + n], i + n
        elif wire == 5:
            value, i = buf[i:i + 4], i + 4
        else:
            raise ValueError(f"wire type {wire}")
        if i > len(buf):
            raise ValueError("truncated field")
        yield field, wire, value


def varint(buf, i):
    shift = result = 0
    while True:
        if i >= len(buf):
            raise ValueError("truncated varint")
        b = buf[i]
        i += 1
        result |= (b & 0x7F) << shift
        shift += 7
        if not b & 0x80:
            return result, i


def read(path):
    data = open(path, "rb").read()
    i = 0
    while i < len(data):
        if i + 12 > len(data):
            raise ValueError(f"{path}: truncated record header at offset {i}")
        header = data[i:i + 8]
        (length,) = struct.unpack("<Q", header)
        (crc,) = struct.unpack("<I", data[i + 8:i + 12])
        if crc != masked(header):
            raise ValueError(f"{path}: bad length CRC at offset {i}")
        body = data[i + 12:i + 12 + length]
        if len(body) != length or i + 16 + length > len(data):
            raise ValueError(f"{path}: truncated record at offset {i}")
        (crc,) = struct.unpack("<I", data[i + 12 + length:i + 16 + length])
        if crc != masked(body):
            raise ValueError(f"{path}: bad data CRC at offset {i}")
        i += 16 + length
        step = 0
        summaries = []
        for field, wire, value in fields(body):
            if field == 2 and wire == 0:
                step = value
            elif field == 3 and wire == 2:
                print("file_version", value.decode())
            elif field == 5 and wire == 2:
                summaries.append(value)
            elif field == 6 and wire == 2:
                status = dict((f, v) for f, _, v in fields(value)).get(1)
                if status == 1:
                    print("session_start", step)
        for summary in summaries:
            for field, wire, value in fields(summary):
                if field != 1 or wire != 2:
                    continue
                tag, number = None, None
                for f, w, v in fields(value):
                    if f == 1 and w == 2:
                        tag = v.decode()
                    elif f == 2 and w == 5:
                        (number,) = struct.unpack("<f", v)
                if tag is not None and number is not None:
                    print(tag, step, repr(number))


def main():
    if len(sys.argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    try:
        for path in sys.argv[1:]:
            read(path)
    except (OSError, ValueError) as e:
        print(f"read_tfevents.py: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
