//! The CAN log formats people have (`hvac_setpoint::can::logformat`):
//! candump's screen format (`-ta`, `-tA`, `-tz`, `-td`, none), Vector ASC,
//! PCAN TRC 1.0–2.1 and CSV, detected from the content or forced, read
//! into the same frames as `candump -L`.
//!
//! - Each format's documented examples, read frame by frame.
//! - Errors name the format and the line; garbage never panics.
//! - `replay` gives the same summary whatever the format of the same log,
//!   `--format` forces one, and the stdin source detects them too.
//! - Cross-check: python-can (the test venv, `tests/python/venv.sh`) writes
//!   the same frames with its `ASCWriter`, `CSVWriter`, `TRCWriter` and
//!   `CanutilsLogWriter` (and `tests/python/log_formats.py` the formats it
//!   has no writer for, in their documented shape), reads them back with
//!   `can.LogReader`, and the project's readers agree with it frame for
//!   frame: id, 29-bit flag, remote flag, length, data and timestamp. A
//!   BLF file python-can writes, converted to ASC with `can.logconvert`
//!   (the path docs/daemon.md gives for BLF), reads the same frames.

mod common;

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::{Arc, RwLock};

use common::{ROOT, TempDir, replay};
use hvac_setpoint::can::candump::CandumpRecord;
use hvac_setpoint::can::{LogFormat, LogFrame, LogReader, RawFrame};
use serde_json::Value;

fn read(text: &str, format: Option<LogFormat>) -> (Vec<CandumpRecord>, Vec<String>, Option<LogFormat>, bool) {
    let mut r = LogReader::new(text.as_bytes(), format);
    let (mut ok, mut errs) = (Vec::new(), Vec::new());
    for rec in r.by_ref() {
        match rec {
            Ok(rec) => ok.push(rec),
            Err(e) => errs.push(e.to_string()),
        }
    }
    let (f, timed) = (r.format(), r.timed());
    (ok, errs, f, timed)
}

fn can(rec: &CandumpRecord) -> RawFrame {
    match rec.frame {
        LogFrame::Can(f) => f,
        LogFrame::Fd(_) => panic!("line {}: a CAN FD frame", rec.line),
    }
}

fn ext(id: u32, data: &[u8]) -> RawFrame {
    RawFrame::new_extended(id, data).unwrap()
}

fn std_(id: u32, data: &[u8]) -> RawFrame {
    RawFrame::new_standard(id, data).unwrap()
}

const AMB: [u8; 8] = [0xFF, 0xFF, 0xFF, 0xD0, 0x22, 0xFF, 0xFF, 0xFF];

#[test]
fn candump_screen_format_with_each_timestamp_kind() {
    let ta = " (1700000000.123456)  can0  18FEF517   [8]  FF FF FF D0 22 FF FF FF\n \
               (1700000000.223456)  can0  123   [0]  remote request\n \
               (1700000000.323456)  can0  0C0   [2]  01 02   '..'\n";
    let (recs, errs, f, timed) = read(ta, None);
    assert!(errs.is_empty(), "{errs:?}");
    assert_eq!((f, timed), (Some(LogFormat::Screen), true));
    assert_eq!(can(&recs[0]), ext(0x18FE_F517, &AMB));
    assert_eq!(recs[0].timestamp.as_micros(), 1_700_000_000_123_456);
    assert_eq!(recs[0].interface, "can0");
    assert_eq!(can(&recs[1]), RawFrame::new_remote(0x123, false, 0).unwrap());
    assert_eq!(can(&recs[2]), std_(0xC0, &[1, 2]));
    assert_eq!(recs[2].line, 3);

    let abs = " (2023-11-14 22:13:20.500000)  can0  123   [1]  AA\n";
    let (recs, errs, f, _) = read(abs, None);
    assert!(errs.is_empty(), "{errs:?}");
    assert_eq!(f, Some(LogFormat::Screen));
    assert_eq!(recs[0].timestamp.as_micros(), 1_700_000_000_500_000);

    // -tz: since the first frame; -td: since the previous one (it steps back).
    let tz =
        " (000.000000)  can0  123   [1]  01\n (000.100000)  can0  123   [1]  02\n (000.300000)  can0  123   [1]  03\n";
    let td =
        " (000.000000)  can0  123   [1]  01\n (000.200000)  can0  123   [1]  02\n (000.100000)  can0  123   [1]  03\n";
    let (recs, _, f, _) = read(tz, None);
    assert_eq!(f, Some(LogFormat::Screen));
    let t: Vec<u64> = recs.iter().map(|r| r.timestamp.as_micros()).collect();
    assert_eq!(t, [0, 100_000, 300_000]);
    let (recs, _, f, _) = read(td, None);
    assert_eq!(f, Some(LogFormat::ScreenDelta));
    let t: Vec<u64> = recs.iter().map(|r| r.timestamp.as_micros()).collect();
    assert_eq!(t, [0, 200_000, 300_000]);
    // A -td log that happens to grow is forced by name.
    let (recs, _, _, _) = read(tz, Some(LogFormat::ScreenDelta));
    let t: Vec<u64> = recs.iter().map(|r| r.timestamp.as_micros()).collect();
    assert_eq!(t, [0, 100_000, 400_000]);

    // No timestamps (candump on a terminal, piped to stdin), -x, CAN FD.
    let none = "  can0  18FEF517   [8]  FF FF FF D0 22 FF FF FF\n  can0  RX - -  123   [1]  01\n  \
                can0  123  [12]  00 11 22 33 44 55 66 77 88 99 AA BB\n";
    let (recs, errs, f, timed) = read(none, None);
    assert!(errs.is_empty(), "{errs:?}");
    assert_eq!((f, timed), (Some(LogFormat::Screen), false));
    assert_eq!(can(&recs[1]), std_(0x123, &[1]));
    let LogFrame::Fd(fd) = recs[2].frame else {
        panic!("not FD")
    };
    assert_eq!(fd.payload().len(), 12);
}

const ASC: &str = "date Tue Nov 14 22:13:20.000 2023\r
base hex  timestamps absolute\r
internal events logged\r
// version 9.0.0\r
Begin Triggerblock Tue Nov 14 22:13:20.000 2023\r
   0.000000 Start of measurement\r
   0.010000 1  18FEF517x       Rx   d 8 FF FF FF D0 22 FF FF FF\r
   0.020000 2  123             Tx   r 4\r
   0.030000 1  7FF             Rx   d 2 01 02  Length = 0 BitCount = 0 ID = 2047\r
   0.040000 1  ErrorFrame\r
   0.050000 1  Statistic: D 0 R 0 XD 0 XR 0 E 0 O 0 B 0.00%\r
   0.060000 CANFD   1 Rx   18FF5027  0 0 9 12 00 11 22 33 44 55 66 77 88 99 AA BB        0    0   1000 0 0 0 0 0\r
End TriggerBlock\r
";

#[test]
fn vector_asc_as_canalyzer_and_log2asc_write_it() {
    let (recs, errs, f, _) = read(ASC, None);
    assert!(errs.is_empty(), "{errs:?}");
    assert_eq!(f, Some(LogFormat::Asc));
    assert_eq!(recs.len(), 5, "{recs:?}");
    assert_eq!(can(&recs[0]), ext(0x18FE_F517, &AMB));
    assert_eq!(
        recs[0].timestamp.as_micros(),
        1_700_000_000_010_000,
        "the date plus the offset"
    );
    assert_eq!(recs[0].line, 7);
    assert_eq!(can(&recs[1]), RawFrame::new_remote(0x123, false, 4).unwrap());
    assert_eq!(recs[1].interface, "2");
    assert_eq!(can(&recs[2]), std_(0x7FF, &[1, 2]));
    assert!(can(&recs[3]).error);
    let LogFrame::Fd(fd) = recs[4].frame else {
        panic!("not FD")
    };
    assert_eq!((fd.id, fd.extended, fd.payload().len()), (0x18FF_5027, true, 12));

    // Decimal base, relative timestamps (each since the previous line).
    let dec = "base dec  timestamps relative\n   1.000000 1  291             Rx   d 1 255\n   \
               0.500000 1  291             Rx   d 1 16\n";
    let (recs, errs, _, _) = read(dec, None);
    assert!(errs.is_empty(), "{errs:?}");
    assert_eq!(can(&recs[1]), std_(0x123, &[16]));
    assert_eq!(recs[1].timestamp.as_micros(), 1_500_000);

    // CANalyzer's 12-hour clock, a German month, a byte order mark.
    for (date, want_s) in [
        ("date Tue Nov 14 10:13:20.250 pm 2023", 1_700_000_000.25),
        ("date Di Dez 14 10:13:20 am 2023", 1_702_548_800.0),
        ("\u{feff}date Tue Nov 14 22:13:20 2023", 1_700_000_000.0),
    ] {
        let text = format!("{date}\nbase hex  timestamps absolute\n   0.000000 1  123 Rx d 1 00\n");
        let (recs, errs, f, _) = read(&text, None);
        assert!(errs.is_empty(), "{date}: {errs:?}");
        assert_eq!(f, Some(LogFormat::Asc), "{date}");
        assert_eq!(recs[0].timestamp.as_micros(), (want_s * 1e6) as u64, "{date}");
    }
}

#[test]
fn pcan_trc_versions() {
    let v11 = ";$FILEVERSION=1.1\n;$STARTTIME=45244.9258101852\n;   Message Number\n\
               ;---+--   ----+----  --+--  ----+---  +  -+ -- -- -- -- -- -- --\n     \
               1)         0.0  Rx     18FEF517  8  FF FF FF D0 22 FF FF FF\n     \
               2)        10.5  Rx         0123  4  RTR\n     3)        11.0  Warng    00000000  4  00 00 00 04\n";
    let (recs, errs, f, _) = read(v11, None);
    assert!(errs.is_empty(), "{errs:?}");
    assert_eq!(f, Some(LogFormat::Trc));
    assert_eq!(recs.len(), 2);
    assert_eq!(can(&recs[0]), ext(0x18FE_F517, &AMB));
    // 45244.9258101852 days after 1899-12-30: 2023-11-14 22:13:10 UTC.
    let start = recs[0].timestamp.as_micros() as i64;
    assert!((start - 1_699_999_990_000_000).abs() < 1_000, "{start}");
    assert_eq!(can(&recs[1]), RawFrame::new_remote(0x123, false, 4).unwrap());
    assert_eq!(recs[1].timestamp.as_micros() as i64 - start, 10_500);

    let v20 = ";$FILEVERSION=2.0\n;$STARTTIME=45244.9258101852\n;$COLUMNS=N,O,T,I,d,l,D\n      \
               1         0.000 DT 18FEF517 Rx 8  FF FF FF D0 22 FF FF FF\n      \
               2        10.512 RR     0123 Rx 4\n      3        11.000 ST Rx 00 00 00 08\n      \
               4        12.000 FD     0456 Rx 12 00 11 22 33 44 55 66 77 88 99 AA BB\n";
    let (recs, errs, f, _) = read(v20, None);
    assert!(errs.is_empty(), "{errs:?}");
    assert_eq!(f, Some(LogFormat::Trc));
    assert_eq!(recs.len(), 3);
    assert_eq!(can(&recs[0]), ext(0x18FE_F517, &AMB));
    assert_eq!(recs[1].timestamp.as_micros() - recs[0].timestamp.as_micros(), 10_512);
    assert_eq!(can(&recs[1]), RawFrame::new_remote(0x123, false, 4).unwrap());
    assert!(matches!(recs[2].frame, LogFrame::Fd(fd) if fd.len == 12));

    let v10 = ";##########\n     1)      1841  0300  8  00 00 00 00 04 00 00 00\n";
    let (recs, errs, _, _) = read(v10, None);
    assert!(errs.is_empty(), "{errs:?}");
    assert_eq!(can(&recs[0]), std_(0x300, &[0, 0, 0, 0, 4, 0, 0, 0]));
    assert_eq!(recs[0].timestamp.as_micros(), 1_841_000);
}

#[test]
fn csv_of_python_can_and_savvycan() {
    let py = "timestamp,arbitration_id,extended,remote,error,dlc,data\n\
              1700000000.01,0x18fef517,1,0,0,8,////0CL///8=\n1700000000.02,0x123,0,1,0,3,\n";
    let (recs, errs, f, _) = read(py, None);
    assert!(errs.is_empty(), "{errs:?}");
    assert_eq!(f, Some(LogFormat::Csv));
    assert_eq!(can(&recs[0]), ext(0x18FE_F517, &AMB));
    assert_eq!(recs[0].timestamp.as_micros(), 1_700_000_000_010_000);
    assert_eq!(can(&recs[1]), RawFrame::new_remote(0x123, false, 3).unwrap());
    let savvy = "Time Stamp,ID,Extended,Dir,Bus,LEN,D1,D2,D3,D4,D5,D6,D7,D8\n\
                 1700000000010000,18FEF517,true,Rx,0,8,FF,FF,FF,D0,22,FF,FF,FF\n\
                 1700000000020000,00000123,false,Rx,1,2,01,02,,,,,,\n";
    let (recs, errs, f, _) = read(savvy, None);
    assert!(errs.is_empty(), "{errs:?}");
    assert_eq!(f, Some(LogFormat::Csv));
    assert_eq!(can(&recs[0]), ext(0x18FE_F517, &AMB));
    assert_eq!(can(&recs[1]), std_(0x123, &[1, 2]));
    assert_eq!(recs[1].interface, "1");
}

#[test]
fn snippets_without_their_header_are_detected() {
    for (text, want) in [
        (
            "   0.010000 1  18FEF517x       Rx   d 8 FF FF FF D0 22 FF FF FF\n",
            LogFormat::Asc,
        ),
        (
            "      1         0.000 DT 18FEF517 Rx 8  FF FF FF D0 22 FF FF FF\n",
            LogFormat::Trc,
        ),
        (
            "     1)         0.0  Rx     18FEF517  8  FF FF FF D0 22 FF FF FF\n",
            LogFormat::Trc,
        ),
        (
            "(1700000000.000000) can0 18FEF517#FFFFFFD022FFFFFF\n",
            LogFormat::CandumpL,
        ),
        ("  can0  18FEF517   [8]  FF FF FF D0 22 FF FF FF\n", LogFormat::Screen),
    ] {
        let (recs, errs, f, _) = read(text, None);
        assert!(errs.is_empty(), "{text:?}: {errs:?}");
        assert_eq!(f, Some(want), "{text:?}");
        assert_eq!(can(&recs[0]), ext(0x18FE_F517, &AMB), "{text:?}");
    }
    // Blank lines and comments before the first frame tell nothing.
    let (_, errs, f, _) = read("\n// a comment\n\n   0.01 1  123 Rx d 1 00\n", None);
    assert!(errs.is_empty(), "{errs:?}");
    assert_eq!(f, Some(LogFormat::Asc));
}

#[test]
fn errors_name_the_format_and_the_line() {
    let cases: [(&str, Option<LogFormat>, &str); 8] = [
        (
            "date Tue Nov 14 22:13:20.000 2023\n   0.01 1  18FEF517x Rx d 8 FF FF\n",
            None,
            "line 2: Vector ASC: length 8 announces 8 data bytes, 2 found",
        ),
        (
            "date Tue Nov 14 22:13:20.000 2023\n   0.01 1  18FEF517x Up d 1 FF\n",
            None,
            "line 2: Vector ASC: expected the direction Rx or Tx",
        ),
        (
            ";$FILEVERSION=2.0\n;$STARTTIME=45000\n      1  1.000 XX 0123 Rx 1 00\n",
            None,
            "line 3: PCAN TRC: `XX` is no TRC message type",
        ),
        (
            "timestamp,arbitration_id,extended,remote,error,dlc,data\n1.0,0x123,0,0,0,2,AQ==\n",
            None,
            "line 2: CSV: dlc 2, 1 data bytes",
        ),
        (
            " (1700000000.000000)  can0  123   [1]  01\n (1700000000.100000)  can0  123   [2]  01\n",
            None,
            "line 2: candump screen format: [2] announces 2 data bytes, the line has 1",
        ),
        (
            "(1700000000.000000) vcan0 123#00\n",
            Some(LogFormat::Asc),
            "line 1: Vector ASC: `(1700000000.000000)…` is no ASC line",
        ),
        (
            "something else entirely\n",
            None,
            "line 1: candump -L: expected a timestamp `(seconds.micros)`",
        ),
        (
            "a,b,c\n1,2,3\n",
            Some(LogFormat::Csv),
            "line 1: CSV: the first line is no CSV header",
        ),
    ];
    for (text, format, want) in cases {
        let (_, errs, _, _) = read(text, format);
        assert!(
            errs.iter().any(|e| e.starts_with(want)),
            "{text:?}: {errs:?} lacks `{want}`"
        );
    }
}

#[test]
fn garbage_never_panics_in_any_format() {
    // A fixed pseudo-random stream of bytes cut into lines, and the
    // documented examples with bytes changed, in every format.
    let mut seed = 0x2545_F491_4F6C_DD1Du64;
    let mut next = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed
    };
    let alphabet = b" ()[]#.,;$=:-_x0123456789ABCDEFabcdefRrdTtxXDTRRFDERST\t'\"\xC3\xA9\n";
    let examples = [
        ASC,
        ";$FILEVERSION=2.0\n;$COLUMNS=N,O,T,I,d,l,D\n1 0.0 DT 0123 Rx 8 00 11\n",
    ];
    for round in 0..300 {
        let mut bytes: Vec<u8> = (0..400)
            .map(|_| alphabet[(next() % alphabet.len() as u64) as usize])
            .collect();
        if round % 3 == 0 {
            let mut e = examples[round % 2].as_bytes().to_vec();
            for _ in 0..5 {
                let i = (next() % e.len() as u64) as usize;
                e[i] = alphabet[(next() % alphabet.len() as u64) as usize];
            }
            bytes = e;
        }
        let text = String::from_utf8_lossy(&bytes).into_owned();
        for format in [None].into_iter().chain(LogFormat::ALL.map(Some)) {
            let mut r = LogReader::new(bytes.as_slice(), format);
            let n = r.by_ref().take(10_000).count();
            assert!(
                n <= text.lines().count() + 1,
                "{n} records from {} lines",
                text.lines().count()
            );
        }
    }
    // Absurd numbers: no overflow.
    for line in [
        "   99999999999999999999.0 1  123 Rx d 1 00",
        ";$STARTTIME=1e300",
        "     1) 1e308 Rx 0123 1 00",
        " (18446744073709551615.999999)  can0  123   [1]  01",
        "18446744073709551615.5,0x123,0,0,0,0,",
    ] {
        for format in LogFormat::ALL {
            let _ = LogReader::new(line.as_bytes(), Some(format)).count();
        }
    }
}

/// A short service log: ambient, doors and passengers for 120 s.
fn service_frames() -> Vec<(u64, RawFrame)> {
    let mut v = Vec::new();
    for s in 0..120u64 {
        let t = 1_700_000_000_000_000 + s * 1_000_000;
        let temp = 0x22D0u16 + (s as u16 % 7) * 32; // around 5 °C
        v.push((
            t,
            ext(
                0x18FE_F517,
                &[
                    0xFF,
                    0xFF,
                    0xFF,
                    (temp & 0xFF) as u8,
                    (temp >> 8) as u8,
                    0xFF,
                    0xFF,
                    0xFF,
                ],
            ),
        ));
        let door = if (s / 20) % 2 == 0 { 0xF1 } else { 0xF0 };
        v.push((
            t + 100_000,
            ext(0x18FE_4E21, &[door, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF]),
        ));
    }
    v
}

fn hex(data: &[u8], sep: &str) -> String {
    data.iter().map(|b| format!("{b:02X}")).collect::<Vec<_>>().join(sep)
}

/// The service log in `format`, written here in each format's documented shape.
fn render(format: LogFormat, frames: &[(u64, RawFrame)]) -> String {
    let t0 = frames[0].0;
    let mut s = String::new();
    match format {
        LogFormat::CandumpL => {
            for (t, f) in frames {
                s += &format!(
                    "({}.{:06}) vcan0 {:08X}#{}\n",
                    t / 1_000_000,
                    t % 1_000_000,
                    f.id,
                    hex(f.payload(), "")
                );
            }
        }
        LogFormat::Screen => {
            for (t, f) in frames {
                s += &format!(
                    " ({}.{:06})  vcan0  {:08X}   [{}]  {}\n",
                    t / 1_000_000,
                    t % 1_000_000,
                    f.id,
                    f.len,
                    hex(f.payload(), " ")
                );
            }
        }
        LogFormat::ScreenDelta => {
            let mut prev = t0;
            for (t, f) in frames {
                let d = t - prev;
                prev = *t;
                s += &format!(
                    " ({:03}.{:06})  vcan0  {:08X}   [{}]  {}\n",
                    d / 1_000_000,
                    d % 1_000_000,
                    f.id,
                    f.len,
                    hex(f.payload(), " ")
                );
            }
        }
        LogFormat::Asc => {
            s += "date Tue Nov 14 22:13:20.000 2023\nbase hex  timestamps absolute\ninternal events logged\n";
            s += "Begin Triggerblock Tue Nov 14 22:13:20.000 2023\n   0.000000 Start of measurement\n";
            for (t, f) in frames {
                let d = t - t0;
                s += &format!(
                    "{:>4}.{:06} 1  {:X}x       Rx   d {} {}\n",
                    d / 1_000_000,
                    d % 1_000_000,
                    f.id,
                    f.len,
                    hex(f.payload(), " ")
                );
            }
            s += "End TriggerBlock\n";
        }
        LogFormat::Trc => {
            // 1700000000 s since the epoch is 45244.92592592592… days after 1899-12-30.
            s += ";$FILEVERSION=2.0\n;$STARTTIME=45244.925925925926\n;$COLUMNS=N,O,T,I,d,l,D\n";
            for (n, (t, f)) in frames.iter().enumerate() {
                let d = t - t0;
                s += &format!(
                    "{:>7} {:>9}.{:03} DT {:08X} Rx {}  {}\n",
                    n + 1,
                    d / 1000,
                    d % 1000,
                    f.id,
                    f.len,
                    hex(f.payload(), " ")
                );
            }
        }
        LogFormat::Csv => {
            s += "Time Stamp,ID,Extended,Dir,Bus,LEN,D1,D2,D3,D4,D5,D6,D7,D8\n";
            for (t, f) in frames {
                s += &format!("{t},{:08X},true,Rx,0,{},{}\n", f.id, f.len, hex(f.payload(), ","));
            }
        }
    }
    s
}

#[test]
fn replay_gives_the_same_day_in_every_format() {
    let dir = TempDir::new("log-formats-replay");
    let frames = service_frames();
    let mut reference = None;
    for format in LogFormat::ALL {
        let log = dir.0.join(format!("day.{}", format.name()));
        std::fs::write(&log, render(format, &frames)).unwrap();
        let (code, out, err) = replay(&log, &["--timeline"]);
        assert_eq!(code, 0, "{format}: {err}");
        assert!(
            err.contains(&format!("read as {} ({})", format.title(), format.name())),
            "{format}: {err}"
        );
        assert!(err.contains("240 frames (240 decoded"), "{format}: {err}");
        // The timeline from the first frame: an ASC, TRC or -td log counts
        // from the log's start, so compare from there.
        match &reference {
            None => reference = Some(out),
            Some(r) => assert_eq!(&out, r, "{format} gives another day than candump -L"),
        }
    }
    // --format forces one: a candump -L log read as ASC is all errors.
    let log = dir.0.join("day.candump-l");
    let (code, _, err) = replay(&log, &["--format", "asc"]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("line 1: Vector ASC: "), "{err}");
    let (code, _, err) = replay(&log, &["--format", "blf"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("unknown log format \"blf\""), "{err}");
    // A screen log without timestamps has no clock to replay on.
    let none: String = frames
        .iter()
        .map(|(_, f)| format!("  vcan0  {:08X}   [8]  {}\n", f.id, hex(f.payload(), " ")))
        .collect();
    let log = dir.0.join("untimed.txt");
    std::fs::write(&log, none).unwrap();
    let (code, _, err) = replay(&log, &[]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("line 1: the log has no timestamps (candump without -t)"),
        "{err}"
    );
}

#[test]
fn the_stdin_source_detects_the_format() {
    use hvac_setpoint::daemon::can_mapping::CanMapping;
    use hvac_setpoint::daemon::clock::Clock;
    use hvac_setpoint::daemon::config::DaemonConfig;
    use hvac_setpoint::daemon::counters::Counters;
    use hvac_setpoint::daemon::io::stdin_source::{StdinEnd, read_all};
    let cfg = DaemonConfig::load(Path::new(ROOT).join("config/daemon.toml")).unwrap();
    let mapping = Arc::new(RwLock::new(Arc::new(CanMapping::new(&cfg).unwrap())));
    let frames = service_frames();
    for format in [LogFormat::Screen, LogFormat::Asc, LogFormat::Trc, LogFormat::Csv] {
        let mut text = render(format, &frames);
        text.insert_str(text.len(), "not a frame of any format\n");
        let (tx, mut rx) = tokio::sync::mpsc::channel(1000);
        let counters = Counters::default();
        let end = read_all(text.as_bytes(), &mapping, &tx, &counters, Clock::start());
        assert_eq!(end, StdinEnd::Closed);
        drop(tx);
        let mut events = 0;
        while rx.try_recv().is_ok() {
            events += 1;
        }
        let c = counters.snapshot();
        assert_eq!((c.frames, c.frames_decoded), (240, 240), "{format}: {c:?}");
        assert_eq!(events, 240, "{format}");
        assert_eq!(c.stdin_lines_malformed, 1, "{format}");
    }
}

// The cross-check against python-can.

/// The venv's python with python-can ([`common::python::python`]).
fn python() -> PathBuf {
    common::python::python().0
}

/// 300 frames: 11- and 29-bit ids, lengths 0–8, some remote, steps of
/// 1 µs to 50 ms and one of 3 s.
fn mixed_frames() -> Vec<Value> {
    let mut seed = 0x9E37_79B9_7F4A_7C15u64;
    let mut next = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed
    };
    let mut t_us = 1_700_000_000_000_000u64;
    (0..300)
        .map(|i| {
            t_us += if i == 150 { 3_000_000 } else { 1 + next() % 50_000 };
            let extended = next() % 2 == 0;
            let id = if extended { next() % 0x2000_0000 } else { next() % 0x800 };
            let dlc = next() % 9;
            let remote = next() % 15 == 0;
            let data: String = if remote {
                String::new()
            } else {
                (0..dlc).map(|_| format!("{:02X}", next() % 256)).collect()
            };
            serde_json::json!({
                "t": t_us as f64 / 1e6, "t_us": t_us, "id": id, "ext": extended, "rtr": remote,
                "dlc": dlc, "data": data,
            })
        })
        .collect()
}

/// What our reader makes of `path`, as the python side prints frames.
fn ours(path: &Path) -> (Vec<Value>, Option<LogFormat>, bool) {
    let file = std::io::BufReader::new(std::fs::File::open(path).unwrap());
    let mut r = LogReader::new(file, None);
    let mut v = Vec::new();
    for rec in r.by_ref() {
        let rec = rec.unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let f = can(&rec);
        let data = if f.remote { String::new() } else { hex(f.payload(), "") };
        v.push(serde_json::json!({
            "t_us": rec.timestamp.as_micros(), "id": f.id, "ext": f.extended, "rtr": f.remote,
            "dlc": f.len, "data": data,
        }));
    }
    (v, r.format(), r.timed())
}

fn agree(name: &str, ours: &[Value], theirs: &[Value], t_tolerance_us: f64) {
    assert_eq!(
        ours.len(),
        theirs.len(),
        "{name}: {} frames here, {} there",
        ours.len(),
        theirs.len()
    );
    for (i, (a, b)) in ours.iter().zip(theirs).enumerate() {
        for k in ["id", "ext", "rtr", "dlc", "data"] {
            assert_eq!(a[k], b[k], "{name}: frame {i}: {k}: ours {a}, theirs {b}");
        }
        let ta = a["t_us"].as_u64().unwrap() as f64;
        let tb = b["t_us"].as_f64().unwrap_or_else(|| b["t"].as_f64().unwrap() * 1e6);
        assert!(
            (ta - tb).abs() <= t_tolerance_us,
            "{name}: frame {i}: timestamp ours {ta} µs, theirs {tb} µs"
        );
    }
}

#[test]
fn python_can_reads_the_same_frames() {
    let dir = TempDir::new("log-formats-python");
    let frames = mixed_frames();
    let mut child = Command::new(python())
        .arg(Path::new(ROOT).join("tests/python/log_formats.py"))
        .arg(&dir.0)
        .env("TZ", "UTC")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap();
    {
        let mut stdin = child.stdin.take().unwrap();
        for f in &frames {
            writeln!(stdin, "{f}").unwrap();
        }
    }
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "log_formats.py failed");
    let text = String::from_utf8(out.stdout).unwrap();
    let mut lines = text.lines();
    let version: Value = serde_json::from_str(lines.next().unwrap()).unwrap();
    eprintln!("python-can {}", version["python-can"]);
    // TRCWriter writes no remote frames, CanutilsLogWriter no remote length.
    let data_only: Vec<Value> = frames.iter().filter(|f| f["rtr"] == false).cloned().collect();
    let remote_len_0: Vec<Value> = frames
        .iter()
        .map(|f| {
            let mut f = f.clone();
            if f["rtr"] == true {
                f["dlc"] = 0.into();
            }
            f
        })
        .collect();
    let mut checked = Vec::new();
    for line in lines {
        let v: Value = serde_json::from_str(line).unwrap();
        let name = v["file"].as_str().unwrap().to_owned();
        let theirs = v["frames"].as_array().unwrap().clone();
        let (mine, format, _) = ours(&dir.0.join(&name));
        let want = match name.as_str() {
            "asc.asc" | "blf.asc" => LogFormat::Asc,
            "csv.csv" => LogFormat::Csv,
            "candump-l.log" => LogFormat::CandumpL,
            _ => LogFormat::Trc,
        };
        assert_eq!(format, Some(want), "{name}");
        // python-can and this reader agree frame for frame …
        agree(&name, &mine, &theirs, 2.0);
        // … and both keep what was written (TRC 1.0 has whole ms, 1.1
        // tenths, and they are offsets from the first frame: compare the
        // fields only).
        let written = match name.as_str() {
            "trc21.trc" | "trc10.trc" => &data_only,
            "candump-l.log" => &remote_len_0,
            _ => &frames,
        };
        // (ASC offsets count from a header date of whole ms.)
        let exact_time = !name.starts_with("trc1") && !name.ends_with(".asc");
        agree(
            &format!("{name} against the frames written"),
            &mine,
            written,
            if exact_time { 2.0 } else { f64::INFINITY },
        );
        checked.push(name);
    }
    assert_eq!(checked.len(), 8, "{checked:?}");
    // The screen formats python-can has no reader for: against the frames.
    let t0 = frames[0]["t_us"].as_u64().unwrap();
    for (name, format, timed, offset) in [
        ("screen-ta.txt", LogFormat::Screen, true, 0),
        ("screen-tA.txt", LogFormat::Screen, true, 0),
        ("screen-tz.txt", LogFormat::Screen, true, t0),
        ("screen-td.txt", LogFormat::ScreenDelta, true, t0),
        ("screen.txt", LogFormat::Screen, false, 0),
    ] {
        let (mine, f, t) = ours(&dir.0.join(name));
        assert_eq!((f, t), (Some(format), timed), "{name}");
        let shifted: Vec<Value> = mine
            .iter()
            .map(|v| {
                let mut v = v.clone();
                v["t_us"] = (v["t_us"].as_u64().unwrap() + offset).into();
                v
            })
            .collect();
        agree(name, &shifted, &frames, if timed { 0.0 } else { f64::INFINITY });
    }
}
