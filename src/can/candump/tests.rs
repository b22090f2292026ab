//! Tests of the candump reader and writer (`mod.rs`).

use super::*;

fn parse(s: &str) -> CandumpRecord {
    parse_line(s, 1).unwrap().unwrap()
}

#[test]
fn the_candump_examples() {
    let r = parse("(1700000000.123456) vcan0 18FEF500#0011223344556677");
    assert_eq!(r.timestamp, Timestamp::new(1_700_000_000, 123_456));
    assert_eq!(r.interface, "vcan0");
    assert_eq!(
        r.frame,
        LogFrame::Can(RawFrame::new_extended(0x18FE_F500, &[0, 0x11, 0x22, 0x33, 0x44, 0x55, 0x66, 0x77]).unwrap())
    );
    let r = parse("(1.000001) can1 123#R");
    assert_eq!(r.frame, LogFrame::Can(RawFrame::new_remote(0x123, false, 0).unwrap()));
    let r = parse("(1.000001) can1 123#R3");
    assert_eq!(r.frame, LogFrame::Can(RawFrame::new_remote(0x123, false, 3).unwrap()));
    let r = parse("(1.000001) can1 123#");
    assert_eq!(r.frame, LogFrame::Can(RawFrame::new_standard(0x123, &[]).unwrap()));
    let r = parse("(1.000001) can1 20000004#000C000000000000");
    assert_eq!(
        r.frame,
        LogFrame::Can(RawFrame::new_error(4, [0, 0x0C, 0, 0, 0, 0, 0, 0]).unwrap())
    );
    let r = parse("(1.000001) can1 321##1AABBCC");
    let LogFrame::Fd(fd) = r.frame else { panic!("not FD") };
    assert_eq!((fd.id, fd.flags, fd.payload()), (0x321, 1, &[0xAA, 0xBB, 0xCC][..]));
    let r = parse("(1.5) vcan0 00000123#11.22 T\r\n");
    assert_eq!(r.timestamp, Timestamp::new(1, 500_000));
    assert_eq!(
        r.frame,
        LogFrame::Can(RawFrame::new_extended(0x123, &[0x11, 0x22]).unwrap())
    );
    let r = parse("(1.5) vcan0 123#0102030405060708_C");
    assert_eq!(
        r.frame,
        LogFrame::Can(RawFrame::new_standard(0x123, &[1, 2, 3, 4, 5, 6, 7, 8]).unwrap())
    );
}

#[test]
fn malformed_lines_say_what_is_wrong() {
    let cases = [
        ("1700000000.123456 vcan0 123#00", "timestamp"),
        ("(1700000000) vcan0 123#00", "decimal point"),
        ("(1700000000.1234567) vcan0 123#00", "1 to 6"),
        ("(1.0) vcan0", "missing the frame"),
        ("(1.0)", "missing the interface"),
        ("(1.0) vcan0 12#00", "3 (11-bit) or 8"),
        ("(1.0) vcan0 800#00", "above 7FF"),
        ("(1.0) vcan0 4FFFFFFF#00", "above 1FFFFFFF"),
        ("(1.0) vcan0 A0000001#00", "no EFF/RTR"),
        ("(1.0) vcan0 123#0", "odd number"),
        ("(1.0) vcan0 123#00112233445566778", "odd number"),
        ("(1.0) vcan0 123#001122334455667788", "more than 8"),
        ("(1.0) vcan0 123#GG", "not a hex digit"),
        ("(1.0) vcan0 123#R9", "remote frame"),
        ("(1.0) vcan0 123##", "flags digit"),
        ("(1.0) vcan0 123##0112233445566778899", "not a CAN FD length"),
        ("(1.0) vcan0 123###00", "CAN XL"),
        ("(1.0) vcan0 123#00 X", "direction"),
        ("(1.0) vcan0 123#00_9", "_<DLC>"),
        ("(1.0) vcan0 123", "ID#DATA"),
    ];
    for (line, needle) in cases {
        let err = parse_line(line, 7).expect_err(line);
        let text = err.to_string();
        assert!(text.starts_with("line 7: "), "{line}: {text}");
        assert!(text.contains(needle), "{line}: `{text}` lacks `{needle}`");
    }
    assert!(parse_line("   \r\n", 3).unwrap().is_none());
}

#[test]
fn reader_streams_and_numbers_lines() {
    let log = "(1.000000) vcan0 123#01\n\n(2.000000) vcan0 123#zz\n(3.000000) vcan0 123#03\n";
    let mut reader = CandumpReader::new(log.as_bytes());
    let first = reader.next().unwrap().unwrap();
    assert_eq!(first.line, 1);
    let err = reader.next().unwrap().unwrap_err();
    assert_eq!(err.line(), 3);
    let third = reader.next().unwrap().unwrap();
    assert_eq!(third.line, 4);
    assert!(reader.next().is_none());
}

#[test]
fn write_then_parse_is_the_identity() {
    let frames = [
        LogFrame::Can(RawFrame::new_extended(0x18FE_F517, &[1, 2, 3]).unwrap()),
        LogFrame::Can(RawFrame::new_standard(0x001, &[]).unwrap()),
        LogFrame::Can(RawFrame::new_remote(0x7FF, false, 8).unwrap()),
        LogFrame::Can(RawFrame::new_remote(0x1FFF_FFFF, true, 0).unwrap()),
        LogFrame::Can(RawFrame::new_error(0x1FFF_FFFF, [0xFF; 8]).unwrap()),
    ];
    let mut out = Vec::new();
    for (i, f) in frames.iter().enumerate() {
        write_record(&mut out, Timestamp::new(1_700_000_000 + i as u64, 42), "vcan0", f).unwrap();
    }
    let text = String::from_utf8(out).unwrap();
    assert!(text.starts_with("(1700000000.000042) vcan0 18FEF517#010203\n"));
    let back: Vec<LogFrame> = CandumpReader::new(text.as_bytes()).map(|r| r.unwrap().frame).collect();
    assert_eq!(back, frames);
}
