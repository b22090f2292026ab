//! The HVAC unit a table prices with (`table build --unit`, format 2):
//! the unit file embedded in the header, checked against its hash, resolved
//! against the embedded bus file into the system whose COP curves and
//! capacities the queries use.

use std::path::Path;

use super::file;
use crate::hvac::{HvacSystem, HvacUnit};
use crate::physics::config::BusConfig;

/// The system of a table's unit: the unit's heating (a resistive unit is a
/// PTC heater) and, if it has one, its cooling (else the bus file's AC
/// with the bus file's limit), and the optional backup heater.
pub fn unit_system(u: &file::UnitInfo, bus: &BusConfig) -> Result<HvacSystem, String> {
    let check = |text: &str, sha: &str, what: &str| {
        if file::sha256_hex(text.as_bytes()) == sha {
            Ok(())
        } else {
            Err(format!("embedded {what} does not match its hash"))
        }
    };
    check(&u.unit_toml, &u.unit_sha256, "unit file")?;
    let unit = HvacUnit::from_toml_str(&u.unit_toml, Path::new(&u.unit_file), bus).map_err(|e| e.to_string())?;
    let backup = match (&u.backup_toml, &u.backup_sha256, &u.backup_file) {
        (Some(t), Some(h), Some(f)) => {
            check(t, h, "backup unit file")?;
            Some(HvacUnit::from_toml_str(t, Path::new(f), bus).map_err(|e| e.to_string())?)
        }
        (None, None, None) => None,
        _ => return Err("backup unit: file name, text and hash must come together".into()),
    };
    if unit.cooling.is_some() {
        return HvacSystem::from_units(&unit, backup.as_ref(), &unit);
    }
    let mut sys = HvacSystem::from_units(&unit, backup.as_ref(), &unit_with_bus_cooling(&unit, bus))?;
    sys.cool = crate::hvac::Capacity {
        q_rated_w: bus.hvac.q_cool_max_w,
        ..crate::hvac::Capacity::UNLIMITED
    };
    Ok(sys)
}

/// A heating-only unit completed with the bus file's AC curve.
fn unit_with_bus_cooling(unit: &HvacUnit, bus: &BusConfig) -> HvacUnit {
    let mut u = unit.clone();
    u.cooling = Some((bus.hvac.air_conditioner.clone(), crate::hvac::Capacity::UNLIMITED));
    u
}
