//! The fleet view's state, without I/O: one row per bus, built from the
//! setpoint messages ([`Template::SETPOINT`], read through the wire
//! contract's [`RowView`]) and the liveliness tokens ([`Template::ALIVE`])
//! a watcher hears, rendered as a text table
//! for a terminal or as one JSON line per update. The table carries no
//! control character from a message: what a daemon (or anyone who can
//! publish) writes into a status, a mode or a vehicle id is shown escaped,
//! never acted on by the terminal.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::fmt::Write as _;

use serde::Serialize;
use thiserror::Error;

use crate::wire::views::{RowView, View, ViewError};
use crate::wire::{KeyError, Template};

#[derive(Debug, Error, PartialEq)]
pub enum RowError {
    #[error(transparent)]
    Key(#[from] KeyError),
    #[error("{key}: {source}")]
    View { key: String, source: ViewError },
}

/// One bus as last heard.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    pub vehicle: String,
    /// The latest message's status (null before any message).
    pub status: Option<String>,
    pub mode: Option<String>,
    pub heating_setpoint_c: Option<f64>,
    pub cooling_setpoint_c: Option<f64>,
    pub t_cab_measured_c: Option<f64>,
    pub p_tot_w: Option<f64>,
    pub p_baseline_w: Option<f64>,
    /// The latest message's sequence number (the daemon's `seq`).
    pub seq: Option<u64>,
    /// The latest message's source timestamp (Unix s): the sample's, or
    /// the message's `time_unix_s` where the sample had none.
    pub time_unix_s: Option<f64>,
    /// Messages heard (live, history and recovered).
    pub messages: u64,
    /// Messages the subscriber knows it missed and could not recover.
    pub missed: u64,
    /// The bus's liveliness token is present.
    pub alive: bool,
    /// Its token was there and went away.
    pub gone: bool,
    /// Daemons publishing as this vehicle at once (1 as it should be; 0
    /// before a message): more than one is a configuration error, their
    /// messages interleave.
    pub publishers: usize,
}

impl Row {
    fn new(vehicle: &str) -> Row {
        Row {
            vehicle: vehicle.to_owned(),
            status: None,
            mode: None,
            heating_setpoint_c: None,
            cooling_setpoint_c: None,
            t_cab_measured_c: None,
            p_tot_w: None,
            p_baseline_w: None,
            seq: None,
            time_unix_s: None,
            messages: 0,
            missed: 0,
            alive: false,
            gone: false,
            publishers: 0,
        }
    }

    /// Seconds since the latest message's source time (null before one).
    pub fn age_s(&self, now_unix_s: f64) -> Option<f64> {
        self.time_unix_s.map(|t| (now_unix_s - t).max(0.0))
    }
}

/// What changed a row.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Change {
    Setpoint,
    Alive,
    Gone,
    Missed,
}

/// A row after an update, as one JSON line carries it.
#[derive(Debug, Serialize)]
pub struct Update<'a> {
    pub event: Change,
    #[serde(flatten)]
    pub row: &'a Row,
    pub age_s: Option<f64>,
}

/// Every bus heard, by vehicle.
#[derive(Debug, Default)]
pub struct Fleet {
    rows: BTreeMap<String, Row>,
}

impl Fleet {
    pub fn rows(&self) -> impl Iterator<Item = &Row> {
        self.rows.values()
    }

    pub fn get(&self, vehicle: &str) -> Option<&Row> {
        self.rows.get(vehicle)
    }

    fn row(&mut self, vehicle: &str) -> &mut Row {
        self.rows.entry(vehicle.to_owned()).or_insert_with(|| Row::new(vehicle))
    }

    /// A setpoint sample on `key` with its source timestamp (Unix s). An
    /// older message than the row's (a history reply after the live one)
    /// counts but does not overwrite it.
    pub fn on_setpoint(&mut self, key: &str, payload: &[u8], source_unix_s: Option<f64>) -> Result<&Row, RowError> {
        let vehicle = Template::SETPOINT.vehicle_of(key)?;
        let v = RowView::parse(payload).map_err(|source| RowError::View {
            key: key.to_owned(),
            source,
        })?;
        let r = self.row(vehicle);
        r.messages += 1;
        let t = source_unix_s.unwrap_or(v.time_unix_s);
        // A daemon's restart starts its seq at 0 again: newer by time.
        if r.time_unix_s.is_none_or(|old| t >= old) {
            r.status = Some(v.status);
            r.mode = v.mode;
            r.heating_setpoint_c = Some(v.heating_setpoint_c);
            r.cooling_setpoint_c = Some(v.cooling_setpoint_c);
            r.t_cab_measured_c = v.t_cab_measured_c;
            r.p_tot_w = v.p_tot_w;
            r.p_baseline_w = v.p_baseline_w;
            r.seq = Some(v.seq);
            r.time_unix_s = Some(t);
        }
        Ok(r)
    }

    /// A liveliness token on `key` appeared (`present`) or went away.
    pub fn on_alive(&mut self, key: &str, present: bool) -> Result<(Change, &Row), RowError> {
        let r = self.row(Template::ALIVE.vehicle_of(key)?);
        r.alive = present;
        r.gone = !present;
        Ok((if present { Change::Alive } else { Change::Gone }, r))
    }

    /// `n` daemons publish as `vehicle` (see [`super::publishers`]).
    pub fn set_publishers(&mut self, vehicle: &str, n: usize) -> &Row {
        let r = self.row(vehicle);
        r.publishers = n;
        r
    }

    /// `n` samples of `vehicle` missed for good.
    pub fn on_missed(&mut self, vehicle: &str, n: u64) -> &Row {
        let r = self.row(vehicle);
        r.missed += n;
        r
    }

    /// The table for a terminal: a header and one line per bus.
    pub fn render(&self, now_unix_s: f64) -> String {
        let mut out = String::new();
        let _ = writeln!(
            out,
            "{:<14} {:<9} {:<8} {:>6} {:>6} {:>7} {:>8} {:>8} {:>7} {:>6}  link",
            "vehicle", "status", "mode", "heat°C", "cool°C", "cabin°C", "P W", "base W", "age s", "missed"
        );
        let num = |x: Option<f64>, prec: usize| x.map_or("-".to_owned(), |v| format!("{v:.prec$}"));
        for r in self.rows() {
            let link = if r.alive {
                "alive"
            } else if r.gone {
                "GONE"
            } else {
                "-"
            };
            let link = if r.publishers > 1 {
                Cow::Owned(format!("{link} SHARED ID: {} daemons", r.publishers))
            } else {
                Cow::Borrowed(link)
            };
            let _ = writeln!(
                out,
                "{:<14} {:<9} {:<8} {:>6} {:>6} {:>7} {:>8} {:>8} {:>7} {:>6}  {}",
                printable(&r.vehicle),
                printable(r.status.as_deref().unwrap_or("-")),
                printable(r.mode.as_deref().unwrap_or("-")),
                num(r.heating_setpoint_c, 1),
                num(r.cooling_setpoint_c, 1),
                num(r.t_cab_measured_c, 1),
                num(r.p_tot_w, 0),
                num(r.p_baseline_w, 0),
                num(r.age_s(now_unix_s), 1),
                r.missed,
                link
            );
        }
        out
    }
}

/// `s` for a terminal: control characters (escape sequences, carriage
/// returns, bells) and the invisible direction and width marks written as
/// `\u{..}` escapes, the rest as it is.
pub fn printable(s: &str) -> Cow<'_, str> {
    let hidden = |c: char| {
        c.is_control()
            || matches!(c, '\u{200B}'..='\u{200F}' | '\u{202A}'..='\u{202E}' | '\u{2066}'..='\u{2069}' | '\u{FEFF}')
    };
    if !s.chars().any(hidden) {
        return Cow::Borrowed(s);
    }
    let mut out = String::with_capacity(s.len() + 8);
    for c in s.chars() {
        if hidden(c) {
            let _ = write!(out, "\\u{{{:x}}}", u32::from(c));
        } else {
            out.push(c);
        }
    }
    Cow::Owned(out)
}

/// One JSON line for an update of `row`.
pub fn json_line(event: Change, row: &Row, now_unix_s: f64) -> String {
    serde_json::to_string(&Update {
        event,
        row,
        age_s: row.age_s(now_unix_s),
    })
    .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::Template;

    fn msg(seq: u64, t: f64, status: &str) -> Vec<u8> {
        format!(
            r#"{{"schema":"hvac-setpoint/setpoint/1","vehicle":"x","seq":{seq},"time_unix_s":{t},"status":"{status}",
            "heating_setpoint_c":20.5,"cooling_setpoint_c":24.0,"mode":"heating","t_cab_measured_c":null,
            "p_tot_w":5100.0,"p_baseline_w":7000.0,"extra":[1,2]}}"#
        )
        .into_bytes()
    }

    #[test]
    fn a_row_follows_the_newest_message_and_its_token() {
        let mut f = Fleet::default();
        let k = &Template::SETPOINT.key("b1");
        let r = f.on_setpoint(k, &msg(5, 100.0, "ok"), Some(100.5)).unwrap().clone();
        assert_eq!(
            (r.seq, r.time_unix_s, r.status.as_deref()),
            (Some(5), Some(100.5), Some("ok"))
        );
        assert_eq!(
            (r.p_tot_w, r.p_baseline_w, r.t_cab_measured_c),
            (Some(5100.0), Some(7000.0), None)
        );
        // An older one (history after live) is counted, not shown.
        let r = f.on_setpoint(k, &msg(3, 98.0, "degraded"), Some(98.0)).unwrap().clone();
        assert_eq!((r.seq, r.messages, r.status.as_deref()), (Some(5), 2, Some("ok")));
        // Without a sample timestamp the message's own time stands in.
        let r = f.on_setpoint(k, &msg(6, 101.0, "stopped"), None).unwrap().clone();
        assert_eq!((r.seq, r.time_unix_s), (Some(6), Some(101.0)));
        assert_eq!(r.age_s(103.5), Some(2.5));
        let (c, r) = f.on_alive(&Template::ALIVE.key("b1"), true).unwrap();
        assert_eq!((c, r.alive, r.gone), (Change::Alive, true, false));
        let (c, r) = f.on_alive(&Template::ALIVE.key("b1"), false).unwrap();
        assert_eq!((c, r.alive, r.gone), (Change::Gone, false, true));
        assert_eq!(r.status.as_deref(), Some("stopped"));
        let line: serde_json::Value = serde_json::from_str(&json_line(Change::Gone, r, 103.5)).unwrap();
        assert_eq!(line["event"], "gone");
        assert_eq!(line["vehicle"], "b1");
        assert_eq!(line["gone"], true);
        assert_eq!(line["age_s"], 2.5);
        let table = f.render(103.5);
        assert!(table.lines().nth(1).unwrap().contains("GONE"), "{table}");
        assert_eq!(f.on_missed("b1", 3).missed, 3);
    }

    #[test]
    fn bad_payloads_and_other_schemas_are_refused() {
        let mut f = Fleet::default();
        let k = &Template::SETPOINT.key("b1");
        assert!(matches!(
            f.on_setpoint(k, b"{", None),
            Err(RowError::View {
                source: ViewError::Payload(_),
                ..
            })
        ));
        assert!(matches!(
            f.on_setpoint(k, b"\xff\x00", None),
            Err(RowError::View {
                source: ViewError::Payload(_),
                ..
            })
        ));
        let v2 = String::from_utf8(msg(1, 1.0, "ok"))
            .unwrap()
            .replace("/setpoint/1", "/setpoint/2");
        assert!(matches!(
            f.on_setpoint(k, v2.as_bytes(), None),
            Err(RowError::View {
                source: ViewError::Schema(_),
                ..
            })
        ));
        assert!(f.get("b1").is_none(), "a refused message makes no row");
    }
}
