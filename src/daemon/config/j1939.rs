//! `[j1939]`: the daemon as a J1939 node: the NAME it claims its source
//! address with (SAE J1939-81), the address it prefers, the range it may
//! move to when a node with a lower NAME holds that address, and what it
//! does when another node also sends CM1 (`cm1_policy`). Every key has a
//! serde default equal to the shipped value (config/daemon.toml says where
//! each comes from), so that a `daemon.toml` from before still loads; the
//! address defaults to `output.cm1.source_address` where an older file
//! sets that. Part of `config`, which re-exports these types.

use serde::Deserialize;

use crate::can::address_claim::{MAX_ADDRESS, Name, NameFields};

/// What the daemon does about other nodes that send CM1 (or HVAC_SETPOINT).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Cm1Policy {
    /// No CM1 from the daemon while another commander spoke in the last
    /// `cm1_yield_s`.
    Yield,
    /// Keep sending; log and count the other commanders.
    Warn,
}

/// `[j1939.name]`: the fields of the 64-bit NAME.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NameConfig {
    pub arbitrary_address_capable: bool,
    pub industry_group: u8,
    pub vehicle_system_instance: u8,
    pub vehicle_system: u8,
    pub function: u8,
    pub function_instance: u8,
    pub ecu_instance: u8,
    pub manufacturer_code: u16,
    pub identity_number: u32,
}

impl Default for NameConfig {
    /// The shipped values (reasons in config/daemon.toml).
    fn default() -> Self {
        NameConfig {
            arbitrary_address_capable: true,
            industry_group: 1,
            vehicle_system_instance: 0,
            vehicle_system: 0,
            function: 21,
            function_instance: 1,
            ecu_instance: 0,
            manufacturer_code: 0,
            identity_number: 0,
        }
    }
}

impl NameConfig {
    pub fn fields(&self) -> NameFields {
        NameFields {
            arbitrary_address_capable: self.arbitrary_address_capable,
            industry_group: self.industry_group,
            vehicle_system_instance: self.vehicle_system_instance,
            vehicle_system: self.vehicle_system,
            function: self.function,
            function_instance: self.function_instance,
            ecu_instance: self.ecu_instance,
            manufacturer_code: self.manufacturer_code,
            identity_number: self.identity_number,
        }
    }

    /// The NAME (the config checks that every field fits).
    pub fn name(&self) -> Name {
        self.fields().name().unwrap_or(Name(u64::MAX))
    }
}

/// `[j1939]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct J1939Config {
    #[serde(default)]
    pub name: NameConfig,
    /// The preferred source address (None: `output.cm1.source_address`,
    /// else 0x27); see [`crate::daemon::config::DaemonConfig::j1939_address`].
    #[serde(default)]
    pub address: Option<u8>,
    /// Where an arbitrary-address-capable NAME moves to, inclusive.
    #[serde(default = "default_range")]
    pub address_range: [u8; 2],
    #[serde(default = "default_policy")]
    pub cm1_policy: Cm1Policy,
    /// Under `yield`: the daemon's CM1 is held back this long (s) after
    /// another commander's last frame.
    #[serde(default = "default_yield_s")]
    pub cm1_yield_s: f64,
}

fn default_range() -> [u8; 2] {
    [0x80, 0xF7]
}
fn default_policy() -> Cm1Policy {
    Cm1Policy::Yield
}
fn default_yield_s() -> f64 {
    5.0
}

impl Default for J1939Config {
    fn default() -> Self {
        J1939Config {
            name: NameConfig::default(),
            address: None,
            address_range: default_range(),
            cm1_policy: default_policy(),
            cm1_yield_s: default_yield_s(),
        }
    }
}

/// The address shipped files used before `[j1939]` existed.
pub const DEFAULT_ADDRESS: u8 = 0x27;

/// The checks of `[j1939]` with `output.cm1.source_address` (an error
/// naming the key; the caller adds the file).
pub(crate) fn validate(j: &J1939Config, cm1_source_address: Option<u8>) -> Result<(), String> {
    j.name.fields().name().map_err(|e| format!("j1939.name.{e}"))?;
    let bad = |k: &str, a: u8| format!("{k} = {a}: a J1939 source address is 0..=253 (254 null, 255 global)");
    if let Some(a) = j.address
        && a > MAX_ADDRESS
    {
        return Err(bad("j1939.address", a));
    }
    if let Some(a) = cm1_source_address
        && a > MAX_ADDRESS
    {
        return Err(bad("output.cm1.source_address", a));
    }
    if let (Some(a), Some(c)) = (j.address, cm1_source_address)
        && a != c
    {
        return Err(format!(
            "output.cm1.source_address = {c:#04X} differs from j1939.address = {a:#04X}: the daemon has one address; \
             remove output.cm1.source_address"
        ));
    }
    let [lo, hi] = j.address_range;
    if lo > hi || hi > MAX_ADDRESS {
        return Err(format!(
            "j1939.address_range = [{lo}, {hi}]: give [lowest, highest] within 0..=253"
        ));
    }
    if !j.cm1_yield_s.is_finite() || j.cm1_yield_s < 0.0 {
        return Err(format!("j1939.cm1_yield_s = {} must be 0 or more", j.cm1_yield_s));
    }
    Ok(())
}
