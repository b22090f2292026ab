//! The setpoint message's schema: a family name and a major version,
//! `hvac-setpoint/setpoint/1`. A reader accepts its own major version and
//! refuses any other rather than guess at it; minor additions (new
//! fields) carry no version and are ignored by older readers. The depot
//! preconditioning plan is a family of its own,
//! `hvac-setpoint/precondition/1`, versioned the same way.

use thiserror::Error;

/// The schema family.
pub const FAMILY: &str = "hvac-setpoint/setpoint/";
/// The major version this build writes and reads.
pub const MAJOR: u32 = 1;
/// The schema string this build writes (`FAMILY` + `MAJOR`).
pub const SCHEMA: &str = "hvac-setpoint/setpoint/1";

/// The depot preconditioning plan's family, major version and schema
/// string (`Template::PRECONDITION`).
pub const PRECONDITION_FAMILY: &str = "hvac-setpoint/precondition/";
pub const PRECONDITION_MAJOR: u32 = 1;
pub const PRECONDITION_SCHEMA: &str = "hvac-setpoint/precondition/1";

/// A message of a schema this build does not read.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("schema {found:?} is not {expected} (update hvac-setpoint to read it)")]
pub struct SchemaError {
    pub found: String,
    /// The schema this build reads there.
    pub expected: &'static str,
}

/// Whether `schema` is of this build's setpoint family and major version.
pub fn check(schema: &str) -> Result<(), SchemaError> {
    check_family(schema, FAMILY, MAJOR, SCHEMA)
}

/// Whether `schema` is `family` at `major` (`expected` is the two written
/// out, for the message).
pub fn check_family(schema: &str, family: &str, major: u32, expected: &'static str) -> Result<(), SchemaError> {
    match schema.strip_prefix(family).map(str::parse::<u32>) {
        Some(Ok(m)) if m == major => Ok(()),
        _ => Err(SchemaError {
            found: schema.to_owned(),
            expected,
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
        assert_eq!(
            PRECONDITION_SCHEMA,
            format!("{PRECONDITION_FAMILY}{PRECONDITION_MAJOR}")
        );
        let pre = |s| check_family(s, PRECONDITION_FAMILY, PRECONDITION_MAJOR, PRECONDITION_SCHEMA);
        assert_eq!(pre(PRECONDITION_SCHEMA), Ok(()));
        assert!(pre(SCHEMA).is_err() && pre("hvac-setpoint/precondition/2").is_err());
        assert!(check(PRECONDITION_SCHEMA).is_err());
    }
}
