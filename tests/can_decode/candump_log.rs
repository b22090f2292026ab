//! The candump log parser's errors, with line numbers.

use super::*;

#[test]
fn candump_errors_carry_line_numbers() {
    let log = "(1700000000.000000) vcan0 18FEF517#FFFFFFC022FFFFFF\n\
               (1700000000.100000) vcan0 18FEF517#FFFFFFC022FFFFFF\n\
               \n\
               (1700000000.200000) vcan0 18FEF517FFFFFFC022FFFFFF\n\
               (1700000000.300000) vcan0 123##01122\n";
    let results: Vec<_> = CandumpReader::new(log.as_bytes()).collect();
    assert_eq!(results.len(), 4);
    assert!(results[0].is_ok() && results[1].is_ok());
    let err = results[2].as_ref().unwrap_err();
    assert_eq!(err.line(), 4);
    assert!(err.to_string().starts_with("line 4: expected `ID#DATA`"), "{err}");
    // An FD frame is a record, reported as such.
    let fd = results[3].as_ref().unwrap();
    assert!(matches!(fd.frame, LogFrame::Fd(_)));
    assert_eq!(fd.line, 5);
    // Invalid UTF-8 and an overlong line are errors of their line only:
    // the lines after them are read.
    let mut bytes = b"(1.000000) vcan0 123#00\n(2.000000) vcan0 123#\xFF\n".to_vec();
    bytes.extend(std::iter::repeat_n(b'0', 100_000));
    bytes.extend_from_slice(b"\n(3.000000) vcan0 123#03\n");
    let results: Vec<_> = CandumpReader::new(&bytes[..]).collect();
    assert_eq!(results.len(), 4);
    let utf8 = results[1].as_ref().unwrap_err();
    assert_eq!(utf8.line(), 2);
    assert!(utf8.to_string().contains("not UTF-8"), "{utf8}");
    let long = results[2].as_ref().unwrap_err();
    assert_eq!(long.line(), 3);
    assert!(long.to_string().contains("100000 bytes"), "{long}");
    assert_eq!(results[3].as_ref().unwrap().line, 4);
}
