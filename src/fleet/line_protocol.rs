//! InfluxDB line protocol for the setpoint series: one point per message,
//! measurement `setpoint`, tag `vehicle`, the message's numbers and words
//! as fields, the sample's source timestamp (ns) as the point's time.
//!
//! Hand-written: the protocol is three escaping rules (tags: comma, equals
//! sign, space; string fields: quote, backslash) and a number format,
//! fewer lines than wiring a crate's point builder to our fields.

use std::fmt::Write as _;

/// The measurement the points go to.
pub const MEASUREMENT: &str = "setpoint";

/// The fields of a setpoint message that are stored: the wire contract's
/// view for the recorder.
pub use crate::wire::views::StoredView as StoredSetpoint;

/// A tag value or key, escaped.
fn tag(out: &mut String, s: &str) {
    for c in s.chars() {
        if matches!(c, ',' | '=' | ' ') {
            out.push('\\');
        }
        // Line breaks cannot be escaped in a tag: replaced.
        out.push(if c == '\n' || c == '\r' { ' ' } else { c });
    }
}

/// A string field value, quoted and escaped.
fn string_field(out: &mut String, s: &str) {
    out.push('"');
    for c in s.chars() {
        if matches!(c, '"' | '\\') {
            out.push('\\');
        }
        out.push(c);
    }
    out.push('"');
}

/// One line (with its newline) for a message `m` of vehicle `vehicle` at
/// `time_ns` since the Unix epoch. Non-finite numbers are left out (the
/// protocol has no NaN).
pub fn point(vehicle: &str, m: &StoredSetpoint, time_ns: u64) -> String {
    let mut out = String::with_capacity(256);
    out.push_str(MEASUREMENT);
    out.push_str(",vehicle=");
    tag(&mut out, vehicle);
    let _ = write!(out, " seq={}i,status=", m.seq);
    string_field(&mut out, &m.status);
    if let Some(mode) = &m.mode {
        out.push_str(",mode=");
        string_field(&mut out, mode);
    }
    for (name, v) in [
        ("time_unix_s", Some(m.time_unix_s)),
        ("heating_setpoint_c", Some(m.heating_setpoint_c)),
        ("cooling_setpoint_c", Some(m.cooling_setpoint_c)),
        ("t_cab_target_c", m.t_cab_target_c),
        ("t_cab_c", m.t_cab_c),
        ("t_cab_measured_c", m.t_cab_measured_c),
        ("rh_measured_pct", m.rh_measured_pct),
        ("p_tot_w", m.p_tot_w),
        ("p_baseline_w", m.p_baseline_w),
        ("pmv", m.pmv),
    ] {
        if let Some(v) = v.filter(|v| v.is_finite()) {
            let _ = write!(out, ",{name}={}", ryu::Buffer::new().format_finite(v));
        }
    }
    let _ = writeln!(out, " {time_ns}");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_point_escapes_its_tag_and_strings_and_skips_what_is_not_finite() {
        let m = StoredSetpoint {
            schema: "hvac-setpoint/setpoint/1".into(),
            vehicle: "b".into(),
            seq: 7,
            time_unix_s: 1.5,
            status: "ok \"quoted\" \\".into(),
            heating_setpoint_c: 20.25,
            cooling_setpoint_c: 26.0,
            t_cab_target_c: None,
            t_cab_c: Some(f64::NAN),
            mode: Some("heating".into()),
            t_cab_measured_c: Some(-3.0),
            rh_measured_pct: None,
            p_tot_w: Some(1e10),
            p_baseline_w: None,
            pmv: None,
        };
        assert_eq!(
            point("bus 1,a=b", &m, 1_700_000_000_123_456_789),
            "setpoint,vehicle=bus\\ 1\\,a\\=b seq=7i,status=\"ok \\\"quoted\\\" \\\\\",mode=\"heating\",\
time_unix_s=1.5,heating_setpoint_c=20.25,cooling_setpoint_c=26.0,t_cab_measured_c=-3.0,p_tot_w=10000000000.0 \
1700000000123456789\n"
        );
    }
}
