#!/usr/bin/env python3
"""An independent decoder for the frames the daemon writes (tests/bus_interfaces.rs):
python cantools reads the DBC and decodes each frame; the J1939 identifier is
split by cantools.j1939. Nothing of the project's own decoder is used.

    decode_frames.py DBC MESSAGE < frames     # one frame a line: "SECONDS ID_HEX DATA_HEX"

Prints one JSON object a line: the time, the identifier's priority, PGN,
destination (PDU1) and source address, the message's signals as raw values
and scaled physical values, and cantools' version (first line: {"cantools": ...}).
"""
import json
import sys

import cantools
import cantools.j1939

db = cantools.database.load_file(sys.argv[1])
msg = db.get_message_by_name(sys.argv[2])
print(json.dumps({"cantools": cantools.__version__, "message": msg.name, "length": msg.length}), flush=True)
for line in sys.stdin:
    if not line.strip():
        continue
    t, ident, data = line.split()
    ident = int(ident, 16)
    data = bytes.fromhex(data)
    priority, _reserved, data_page, pf, ps, sa = cantools.j1939.frame_id_unpack(ident)
    pdu1 = pf < 240
    pgn = cantools.j1939.pgn_pack(_reserved, data_page, pf, 0 if pdu1 else ps)
    raw = msg.decode(data, decode_choices=False, scaling=False)
    phys = msg.decode(data, decode_choices=False, scaling=True)
    print(json.dumps({
        "t": float(t),
        "priority": priority,
        "pgn": pgn,
        "da": ps if pdu1 else None,
        "sa": sa,
        "raw": {k: int(v) for k, v in raw.items()},
        "phys": {k: float(v) for k, v in phys.items()},
    }), flush=True)
