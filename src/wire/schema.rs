//! The setpoint message's schema: a family name and a major version,
//! `hvac-setpoint/setpoint/1`. A reader accepts its own major version and
//! refuses any other rather than guess at it; minor additions (new
//! fields) carry no version and are ignored by older readers.

use thiserror::Error;

/// The schema family.
pub const FAMILY: &str = "hvac-setpoint/setpoint/";
/// The major version this build writes and reads.
pub const MAJOR: u32 = 1;
/// The schema string this build writes (`FAMILY` + `MAJOR`).
pub const SCHEMA: &str = "hvac-setpoint/setpoint/1";

/// A message of a schema this build does not read.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("schema {found:?} is not {FAMILY}{MAJOR} (update hvac-setpoint to read it)")]
pub struct SchemaError {
    pub found: String,
}

/// Whether `schema` is of this build's family and major version.
pub fn check(schema: &str) -> Result<(), SchemaError> {
    match schema.strip_prefix(FAMILY).map(str::parse::<u32>) {
        Some(Ok(MAJOR)) => Ok(()),
        _ => Err(SchemaError {
            found: schema.to_owned(),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_written_schema_is_the_family_and_major_and_reads_back() {
        assert_eq!(SCHEMA, format!("{FAMILY}{MAJOR}"));
        assert_eq!(check(SCHEMA), Ok(()));
        for bad in [
            "hvac-setpoint/setpoint/2",
            "hvac-setpoint/setpoint/",
            "hvac-setpoint/setpoint/1.1",
            "hvac-setpoint/status/1",
            "",
        ] {
            assert!(check(bad).is_err(), "{bad}");
        }
    }
}
