#!/usr/bin/env python3
"""CAN logs in every text format the project reads, written by an independent
implementation, and read back by python-can (tests/log_formats.rs compares the
project's readers with what this prints).

    log_formats.py OUTDIR < frames.jsonl

Each input line is a frame: {"t": seconds since the epoch, "id": int,
"ext": bool, "rtr": bool, "dlc": int, "data": hex}. Written:

  asc.asc        python-can ASCWriter (Vector ASC)
  csv.csv        python-can CSVWriter
  trc21.trc      python-can TRCWriter (TRC 2.1)
  trc10.trc      python-can TRCWriter with file_version 1.0
  trc11.trc      TRC 1.1, written here in PEAK's documented shape
  trc20.trc      TRC 2.0, written here in PEAK's documented shape
  candump-l.log  python-can CanutilsLogWriter (candump -L)
  blf.asc        python-can BLFWriter (Vector BLF), converted to ASC by
                 `python -m can.logconvert`, as docs/daemon.md tells
  screen-ta.txt, screen-tz.txt, screen-td.txt, screen-tA.txt, screen.txt:
                 candump's screen format (can-utils lib.c snprintf_long_canframe
                 and candump.c's timestamps), written here

Then every file python-can has a reader for is read with can.LogReader and
printed as one JSON line: {"file": name, "frames": [{t, id, ext, rtr, dlc,
data}]}; the first line is {"python-can": version}. Run with TZ=UTC: ASC
dates are local times.
"""
import datetime
import json
import os
import subprocess
import sys

import can
from can.io.trc import TRCFileVersion

out = sys.argv[1]
frames = [json.loads(line) for line in sys.stdin if line.strip()]
msgs = [
    can.Message(
        timestamp=f["t"],
        arbitration_id=f["id"],
        is_extended_id=f["ext"],
        is_remote_frame=f["rtr"],
        dlc=f["dlc"],
        data=b"" if f["rtr"] else bytes.fromhex(f["data"]),
        channel=0,
    )
    for f in frames
]
print(json.dumps({"python-can": can.__version__}), flush=True)


def path(name):
    return os.path.join(out, name)


def write(writer, only_data=False):
    for m in msgs:
        if only_data and m.is_remote_frame:
            continue
        writer.on_message_received(m)
    writer.stop()


write(can.ASCWriter(path("asc.asc")))
write(can.CSVWriter(path("csv.csv")))
write(can.TRCWriter(path("trc21.trc")), only_data=True)
w = can.TRCWriter(path("trc10.trc"))
w.file_version = TRCFileVersion.V1_0
write(w, only_data=True)
write(can.CanutilsLogWriter(path("candump-l.log"), channel="vcan0"))
write(can.BLFWriter(path("blf.blf")))
subprocess.run([sys.executable, "-m", "can.logconvert", path("blf.blf"), path("blf.asc")], check=True)

t0 = msgs[0].timestamp
# An OLE date: days since 1899-12-30, UTC.
start_days = (t0 - datetime.datetime(1899, 12, 30, tzinfo=datetime.timezone.utc).timestamp()) / 86400.0


def trc_id(m, width_std, width_ext):
    return f"{m.arbitration_id:0{width_ext}X}" if m.is_extended_id else f"{m.arbitration_id:0{width_std}X}"


with open(path("trc11.trc"), "w", newline="\r\n") as f:
    f.write(";$FILEVERSION=1.1\n")
    f.write(f";$STARTTIME={start_days!r}\n")
    f.write(";\n;   Message Number\n;   |         Time Offset (ms)\n;   |         |        Type\n")
    f.write(";   |         |        |        ID (hex)\n;   |         |        |        |     Data Length Code\n")
    f.write(";   |         |        |        |     |   Data Bytes (hex) ...\n")
    f.write(";---+--   ----+----  --+--  ----+---  +  -+ -- -- -- -- -- -- --\n")
    for n, m in enumerate(msgs, 1):
        data = "RTR" if m.is_remote_frame else " ".join(f"{b:02X}" for b in m.data)
        f.write(f"{n:>6}) {(m.timestamp - t0) * 1000:11.1f}  Rx   {trc_id(m, 4, 8):>8}  {m.dlc}  {data}\n")

with open(path("trc20.trc"), "w", newline="\r\n") as f:
    f.write(";$FILEVERSION=2.0\n")
    f.write(f";$STARTTIME={start_days!r}\n")
    f.write(";$COLUMNS=N,O,T,I,d,l,D\n")
    f.write(";   Message   Time    Type ID     Rx/Tx\n;   Number    Offset  |    [hex]  |  Data Length\n")
    f.write(";   |         [ms]    |    |      |  |  Data [hex] ...\n")
    f.write(";---+-- ------+------ +- --+----- +- +- +- -- -- -- -- -- -- --\n")
    for n, m in enumerate(msgs, 1):
        kind = "RR" if m.is_remote_frame else "DT"
        data = "" if m.is_remote_frame else " ".join(f"{b:02X}" for b in m.data)
        f.write(f"{n:>7} {(m.timestamp - t0) * 1000:13.3f} {kind} {trc_id(m, 4, 8):>8} Rx {m.dlc}  {data}".rstrip() + "\n")


def screen_frame(m):
    # can-utils lib.c: the id as 3 or 8 hex digits, the length in brackets,
    # the bytes separated by spaces, or "remote request".
    ident = f"{m.arbitration_id:08X}" if m.is_extended_id else f"{m.arbitration_id:03X}"
    if m.is_remote_frame:
        return f"{ident}   [{m.dlc}]  remote request"
    return f"{ident}   [{m.dlc}]  " + " ".join(f"{b:02X}" for b in m.data)


def us(t):
    return round(t * 1_000_000)


with open(path("screen-ta.txt"), "w") as f:
    for m in msgs:
        u = us(m.timestamp)
        f.write(f" ({u // 1_000_000:010d}.{u % 1_000_000:06d})  vcan0  {screen_frame(m)}\n")
with open(path("screen-tA.txt"), "w") as f:
    for m in msgs:
        u = us(m.timestamp)
        d = datetime.datetime.fromtimestamp(u // 1_000_000, datetime.timezone.utc)
        f.write(f" ({d:%Y-%m-%d %H:%M:%S}.{u % 1_000_000:06d})  vcan0  {screen_frame(m)}\n")
with open(path("screen-tz.txt"), "w") as f:
    for m in msgs:
        u = us(m.timestamp) - us(t0)
        f.write(f" ({u // 1_000_000:03d}.{u % 1_000_000:06d})  vcan0  {screen_frame(m)}\n")
with open(path("screen-td.txt"), "w") as f:
    prev = us(t0)
    for m in msgs:
        u = us(m.timestamp) - prev
        prev = us(m.timestamp)
        f.write(f" ({u // 1_000_000:03d}.{u % 1_000_000:06d})  vcan0  {screen_frame(m)}\n")
with open(path("screen.txt"), "w") as f:
    for m in msgs:
        f.write(f"  vcan0  {screen_frame(m)}\n")


def as_json(m):
    return {
        "t": m.timestamp,
        "id": m.arbitration_id,
        "ext": m.is_extended_id,
        "rtr": m.is_remote_frame,
        "dlc": m.dlc,
        "data": bytes(m.data).hex().upper(),
    }


for name in ["asc.asc", "csv.csv", "trc21.trc", "trc10.trc", "trc11.trc", "trc20.trc", "candump-l.log", "blf.asc"]:
    kwargs = {"relative_timestamp": False} if name.endswith(".asc") else {}
    got = [as_json(m) for m in can.LogReader(path(name), **kwargs)]
    print(json.dumps({"file": name, "frames": got}), flush=True)
