//! The Zenoh key space of the contract. Every key of a bus lies under its
//! vehicle's space `bus/{vehicle}/`; the daemon publishes its setpoints,
//! answers its status and holds its liveliness token on fixed keys there,
//! and reads the per-door passenger counters of an automatic passenger
//! counting system under `apc/door/`. The fleet subscribes with the
//! vehicle chunk as a wildcard (`bus/*/hvac/setpoint`) and reads the
//! vehicle back from each key.
//!
//! A vehicle id is one key chunk, and it is also an InfluxDB tag and a
//! line of a terminal table: [`check_vehicle`] says which ids every part
//! of the product can carry.

use thiserror::Error;

/// The placeholder a template has for the vehicle id.
pub const VEHICLE: &str = "{vehicle}";

/// A key template of the contract: a key expression with one chunk
/// [`VEHICLE`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Template(&'static str);

impl Template {
    /// The setpoint messages ([`crate::wire::SetpointMessage`]), published
    /// by the daemon's advanced publisher (its cache and heartbeats live
    /// under this key's `@adv/` chunk).
    pub const SETPOINT: Template = Template("bus/{vehicle}/hvac/setpoint");
    /// The daemon's status queryable (the latest message, the energy
    /// tally, the counters).
    pub const STATUS: Template = Template("bus/{vehicle}/hvac/status");
    /// The daemon's liveliness token, present while it runs.
    pub const ALIVE: Template = Template("bus/{vehicle}/hvac/alive");
    /// The per-door passenger counters the daemon reads (JSON
    /// `{"in": n, "out": m}`; the last chunk is the door's number).
    pub const DOOR_COUNTS: Template = Template("bus/{vehicle}/apc/door/*");
    /// The keys a gateway publishes model inputs on, one per input name
    /// (`bus/{vehicle}/in/ambient`): the shape the examples and tests use.
    /// The daemon's `[inputs.*] key` may name any key; this is the
    /// recommended one.
    pub const INPUT: Template = Template("bus/{vehicle}/in/{input}");
    /// Depot preconditioning, read by the daemon: whether the bus is
    /// plugged in (JSON `true` / `false`), the default source of
    /// `[depot.plugged_in]`.
    pub const PLUGGED_IN: Template = Template("bus/{vehicle}/hvac/plugged_in");
    /// Depot preconditioning, read by the daemon: the next departure, an
    /// RFC 3339 time as a JSON string (`"2026-12-24T05:10:00+01:00"`).
    pub const DEPARTURE: Template = Template("bus/{vehicle}/hvac/departure");
    /// Depot preconditioning, published by the daemon: the plan
    /// ([`crate::wire::precondition::PreconditionMessage`]).
    pub const PRECONDITION: Template = Template("bus/{vehicle}/hvac/precondition");

    /// The daemon's own keys, with the name of the `[output]` key of
    /// `config/daemon.toml` that may repeat each.
    pub const DAEMON_OUTPUTS: [(&'static str, Template); 3] = [
        ("output.key", Template::SETPOINT),
        ("output.status_key", Template::STATUS),
        ("output.liveliness_key", Template::ALIVE),
    ];

    /// The template as written, with `{vehicle}`.
    pub const fn as_str(self) -> &'static str {
        self.0
    }

    /// The key of one vehicle.
    pub fn key(self, vehicle: &str) -> String {
        self.0.replace(VEHICLE, vehicle)
    }

    /// The key expression of every vehicle (`bus/*/hvac/setpoint`).
    pub fn all(self) -> String {
        self.key("*")
    }

    /// The vehicle of a key of this template (the template's other chunks
    /// must match to the letter; a `*` of the template matches one
    /// non-empty chunk).
    pub fn vehicle_of(self, key: &str) -> Result<&str, KeyError> {
        let mut vehicle = None;
        let mut chunks = key.split('/');
        for t in self.0.split('/') {
            let Some(c) = chunks.next() else {
                return Err(self.mismatch(key));
            };
            match t {
                VEHICLE if !c.is_empty() => vehicle = Some(c),
                "*" if !c.is_empty() => {}
                t if t == c => {}
                _ => return Err(self.mismatch(key)),
            }
        }
        match (chunks.next(), vehicle) {
            (None, Some(v)) => Ok(v),
            _ => Err(self.mismatch(key)),
        }
    }

    fn mismatch(self, key: &str) -> KeyError {
        KeyError::Shape {
            key: key.to_owned(),
            template: self.0,
        }
    }
}

impl std::fmt::Display for Template {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.0)
    }
}

#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum KeyError {
    #[error("key {key}: not {template}")]
    Shape { key: String, template: &'static str },
    #[error(
        "{name} = {configured:?}: the fleet reads this on {template} only (the wire contract, docs/fleet.md); \
         set it to {template:?} or leave it out"
    )]
    NotTheContract {
        name: String,
        configured: String,
        template: &'static str,
    },
}

/// A configured key template (`output.key` of `config/daemon.toml`, by
/// its dotted `name`) checked against the contract's: anything else would
/// publish where `fleet watch`, `fleet record` and `fleet serve` never
/// look.
pub fn check_configured(name: &str, configured: &str, template: Template) -> Result<(), KeyError> {
    if configured == template.0 {
        Ok(())
    } else {
        Err(KeyError::NotTheContract {
            name: name.to_owned(),
            configured: configured.to_owned(),
            template: template.0,
        })
    }
}

/// Why a vehicle id cannot be carried.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("vehicle = {id:?}: {why}")]
pub struct VehicleError {
    pub id: String,
    pub why: &'static str,
}

/// Longest vehicle id (bytes): a fleet number or a registration plate
/// fits many times over.
pub const VEHICLE_MAX_LEN: usize = 64;

/// Whether `id` can be a vehicle: one Zenoh key chunk that the fleet's
/// wildcard `*` matches (not empty, none of `/ * $ ? #`, not starting with
/// `@`, which Zenoh reserves for verbatim chunks that `*` does not match),
/// without `\` (the escape character of InfluxDB's tags) or control
/// characters (they would reach a terminal), at most
/// [`VEHICLE_MAX_LEN`] bytes.
pub fn check_vehicle(id: &str) -> Result<(), VehicleError> {
    let why = if id.is_empty() {
        Some("must not be empty")
    } else if id.len() > VEHICLE_MAX_LEN {
        Some("is longer than 64 bytes")
    } else if id.contains(['/', '*', '$', '?', '#']) {
        Some("must be one key chunk, without / * $ ? # (it goes into Zenoh keys)")
    } else if id.starts_with('@') {
        Some(
            "must not start with @ (Zenoh's wildcard * does not match such a chunk: the fleet would never see the bus)",
        )
    } else if id.contains('\\') {
        Some("must not contain \\ (InfluxDB's tag escape)")
    } else if id.chars().any(char::is_control) {
        Some("must not contain control characters")
    } else {
        None
    };
    why.map_or(Ok(()), |why| Err(VehicleError { id: id.to_owned(), why }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_key_names_its_vehicle_and_only_its_own_shape_does() {
        let t = Template::SETPOINT;
        assert_eq!(t.key("bus-4201"), "bus/bus-4201/hvac/setpoint");
        assert_eq!(t.all(), "bus/*/hvac/setpoint");
        assert_eq!(t.vehicle_of("bus/bus-4201/hvac/setpoint"), Ok("bus-4201"));
        for bad in [
            "bus//hvac/setpoint",
            "car/x/hvac/setpoint",
            "bus/x/hvac",
            "bus/x/hvac/setpoint/extra",
            "bus/x/hvac/alive",
            "",
        ] {
            assert!(t.vehicle_of(bad).is_err(), "{bad}");
        }
        assert_eq!(Template::ALIVE.vehicle_of("bus/b/hvac/alive"), Ok("b"));
        assert_eq!(Template::DOOR_COUNTS.vehicle_of("bus/b/apc/door/2"), Ok("b"));
        assert!(Template::DOOR_COUNTS.vehicle_of("bus/b/apc/door/").is_err());
        for t in [Template::PLUGGED_IN, Template::DEPARTURE, Template::PRECONDITION] {
            assert_eq!(t.vehicle_of(&t.key("b")), Ok("b"));
            assert!(t.as_str().starts_with("bus/{vehicle}/hvac/"));
        }
        assert_eq!(Template::PRECONDITION.all(), "bus/*/hvac/precondition");
        assert!(Template::PRECONDITION.vehicle_of("bus/b/hvac/setpoint").is_err());
        for (name, t) in Template::DAEMON_OUTPUTS {
            assert!(name.starts_with("output."));
            assert_eq!(t.vehicle_of(&t.key("v")), Ok("v"));
            assert!(t.as_str().starts_with("bus/{vehicle}/"));
        }
    }

    #[test]
    fn only_the_contracts_keys_are_accepted_from_a_config() {
        assert!(check_configured("output.key", "bus/{vehicle}/hvac/setpoint", Template::SETPOINT).is_ok());
        let e = check_configured("output.key", "fleet/{vehicle}/setpoint", Template::SETPOINT).unwrap_err();
        let m = e.to_string();
        assert!(
            m.contains("output.key") && m.contains("bus/{vehicle}/hvac/setpoint"),
            "{m}"
        );
    }

    #[test]
    fn vehicle_ids_the_fleet_cannot_carry_are_refused() {
        for ok in ["bus-4201", "b1", "Bus 12", "Ruter_1100", "bus.7"] {
            assert!(check_vehicle(ok).is_ok(), "{ok}");
        }
        for bad in ["", "a/b", "a*", "$x", "a?", "#1", "@42", "bus\\", "a\nb", "\u{1b}[2J"] {
            assert!(check_vehicle(bad).is_err(), "{bad:?}");
        }
        assert!(check_vehicle(&"x".repeat(65)).is_err());
    }
}
