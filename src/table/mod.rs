//! The offline stage's product: a precomputed setpoint table over a grid of
//! operating conditions (paper Sec. 6, outlook), and the interpolator the
//! online daemon queries.
//!
//! For every grid point and comfort window the table stores, for the
//! radiant panels off and (if installed) on, only quantities that are
//! smooth in the inputs: the passive cabin temperature and its PMV, the
//! heating setpoint (T_cab at PMV = Ψ_min) with the HVAC heat it takes —
//! negative where the bus would be warmer than that passively — and the
//! cooling setpoint (PMV = Ψ_max) with its heat. The discrete choices (mode,
//! panels on or off) are made after interpolation from interpolated
//! quantities, exactly as the root-finding solver makes them (Sec. 3.2):
//! heating when the heat at the heating setpoint is positive, cooling when
//! the heat at the cooling setpoint is negative, otherwise passive; the
//! cheaper branch wins. So switching boundaries stay sharp.

mod accumulate;
pub mod air;
pub mod build;
pub mod climate;
pub mod estimate;
pub mod file;
pub mod grid;
pub mod humidity;
pub mod interp;
pub mod pricing;
mod query;
pub mod validate;

use std::path::Path;

use serde::Serialize;
use thiserror::Error;

use crate::hvac::HvacSystem;
use crate::physics::config::{BusConfig, Heating};
use crate::physics::cop::CopModel;
use crate::solver::Mode;
use file::{FileError, TableFile, TableHeader};
use grid::{AxisName, LoadedGrid};
use interp::{MAX_AXES, RectGrid};

/// Per-branch values that do not depend on the window (stored again with
/// each window, so that one query reads one contiguous record per corner).
pub const POINT_FIELDS: [(&str, &str); 3] = [("passive_t_cab_c", "°C"), ("passive_pmv", "1"), ("passive_p_rh_w", "W")];
/// Per-branch values stored for each window.
pub const WINDOW_FIELDS: [(&str, &str); 6] = [
    ("heating_setpoint_c", "°C"),
    ("q_heat_w", "W"),
    ("p_rh_heat_w", "W"),
    ("cooling_setpoint_c", "°C"),
    ("q_cool_w", "W"),
    ("p_rh_cool_w", "W"),
];
pub(crate) const NP: usize = POINT_FIELDS.len();
const NW: usize = WINDOW_FIELDS.len();
/// Values per branch in a record.
pub(crate) const NB: usize = NP + NW;

#[derive(Debug, Error)]
pub enum TableError {
    #[error("{path}: cannot read: {source}")]
    Read { path: String, source: std::io::Error },
    #[error("{path}: cannot write: {source}")]
    Write { path: String, source: std::io::Error },
    #[error("{path}: {source}")]
    File { path: String, source: FileError },
    #[error("{path}: does not match the grid config {grid}: {what}")]
    Mismatch { path: String, grid: String, what: String },
    #[error("no window {name:?} in the table; it has {available}")]
    NoWindow { name: String, available: String },
    #[error(
        "the table has no window with the default limits PMV {min:+}…{max:+} (EN ISO 7730 category B); \
         pass --window NAME, one of {available}"
    )]
    NoDefaultWindow { min: f64, max: f64, available: String },
}

/// The inputs of one query, in model units. Inputs that are not axes of
/// the table are ignored (the table was built with its defaults).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TableInputs {
    pub t_amb_c: f64,
    pub ghi_w_m2: f64,
    pub passengers: f64,
    pub door_open_frac: f64,
    pub sun_altitude_deg: Option<f64>,
    pub zeta_sh: Option<f64>,
    /// Ambient relative humidity (%), read where the table has that axis.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rh_amb_pct: Option<f64>,
}

impl TableInputs {
    /// The four inputs of the shipped tables' axes, without the sun's
    /// altitude or the shading fraction.
    pub fn new(t_amb_c: f64, ghi_w_m2: f64, passengers: f64, door_open_frac: f64) -> Self {
        TableInputs {
            t_amb_c,
            ghi_w_m2,
            passengers,
            door_open_frac,
            sun_altitude_deg: None,
            zeta_sh: None,
            rh_amb_pct: None,
        }
    }
}

/// The interpolated operating point, named as in `solve --json`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Setpoint {
    /// Optimal cabin air temperature.
    pub t_cab_c: f64,
    /// Hold at least this (heat below it) …
    pub heating_setpoint_c: f64,
    /// … and at most this (cool above it).
    pub cooling_setpoint_c: f64,
    /// Where the cabin settles with the HVAC idle.
    pub passive_t_cab_c: f64,
    pub mode: Mode,
    pub rh_on: bool,
    pub q_hvac_w: f64,
    pub p_hvac_w: f64,
    pub p_rh_w: f64,
    pub p_tot_w: f64,
    pub pmv: f64,
    pub ppd: f64,
    /// Both branches' total power (the choice's evidence).
    pub p_tot_rh_off_w: f64,
    pub p_tot_rh_on_w: Option<f64>,
    /// The needed heat exceeds a capacity limit of the bus file.
    pub exceeds_capacity: bool,
    /// Per axis (in the table's axis order): the input was clamped.
    #[serde(skip)]
    pub outside: [bool; MAX_AXES],
}

/// A loaded table, ready to query.
#[derive(Debug, Clone)]
pub struct Table {
    pub header: TableHeader,
    /// SHA-256 (hex) of the file body: the table's identity.
    pub identity: String,
    grid: RectGrid,
    data: Vec<f32>,
    record_len: usize,
    branches: usize,
    cop: CopModel,
    limits: [f64; 3],
    /// The unit of the header (`table build --unit`), pricing with its
    /// capacities; `None`: the bus file's curves and limits.
    system: Option<HvacSystem>,
    /// What queries need, worked out at load time.
    plan: query::QueryPlan,
    /// The cabin air's block, where the bus models it ([`air`]).
    air: Option<air::AirData>,
}

/// The data layout: window-major, then grid point (row-major), then one
/// record of [`NB`] values per radiant branch ([`POINT_FIELDS`] then
/// [`WINDOW_FIELDS`]). The field list names one window's record.
pub(crate) fn field_list(branches: &[String]) -> Vec<file::FieldInfo> {
    let mut f = Vec::new();
    for b in branches {
        for (n, u) in POINT_FIELDS.iter().chain(WINDOW_FIELDS.iter()) {
            f.push(file::FieldInfo {
                name: format!("{b}.{n}"),
                unit: (*u).into(),
            });
        }
    }
    f
}

/// One record's values at a branch's passive, heating and cooling states
/// ([`POINT_FIELDS`] then [`WINDOW_FIELDS`]).
pub(crate) fn record_values(p: &crate::solver::State, h: &crate::solver::State, c: &crate::solver::State) -> [f32; NB] {
    [
        p.t_cab_c as f32,
        p.pmv as f32,
        p.p_rh_w as f32,
        h.t_cab_c as f32,
        h.q_hvac_w as f32,
        h.p_rh_w as f32,
        c.t_cab_c as f32,
        c.q_hvac_w as f32,
        c.p_rh_w as f32,
    ]
}

impl Table {
    /// Load and check a table file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, TableError> {
        let path = path.as_ref();
        let bytes = crate::bounded_io::read_capped(path, crate::bounded_io::caps::TABLE_BYTES, "setpoint table")
            .map_err(|source| TableError::Read {
                path: path.display().to_string(),
                source,
            })?;
        Self::from_bytes(&bytes).map_err(|source| TableError::File {
            path: path.display().to_string(),
            source,
        })
    }

    /// Check and decode table bytes.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, FileError> {
        let (file, identity) = file::decode(bytes)?;
        Self::from_file(file, identity)
    }

    pub(crate) fn from_file(file: TableFile, identity: String) -> Result<Self, FileError> {
        let TableFile { header, data, air } = file;
        let bad = |m: String| FileError::Inconsistent(m);
        if header.axes.is_empty() || header.axes.len() > MAX_AXES {
            return Err(bad(format!("{} axes (1 to {MAX_AXES} allowed)", header.axes.len())));
        }
        for a in &header.axes {
            if a.breakpoints.is_empty() || a.breakpoints.windows(2).any(|w| w[1] <= w[0] || w[1].is_nan()) {
                return Err(bad(format!(
                    "axis {} breakpoints are empty or not increasing",
                    a.name.as_str()
                )));
            }
        }
        let branches = header.branches.len();
        if !(header.branches == ["off"] || header.branches == ["off", "on"]) {
            return Err(bad(format!("branches {:?}", header.branches)));
        }
        if header.windows.is_empty() {
            return Err(bad("no windows".into()));
        }
        let expected = field_list(&header.branches);
        if header.fields != expected {
            return Err(bad("field list does not match this version's layout".into()));
        }
        let grid = RectGrid::new(header.axes.iter().map(|a| a.breakpoints.clone()).collect());
        let record_len = expected.len();
        if data.len() != header.windows.len() * grid.points() * record_len {
            return Err(bad(format!(
                "{} values for {} windows × {} points × {} fields",
                data.len(),
                header.windows.len(),
                grid.points(),
                record_len
            )));
        }
        let bus = BusConfig::from_toml_str(&header.bus_toml, Path::new("<bus config embedded in the table>"))
            .map_err(|e| bad(e.to_string()))?;
        if file::sha256_hex(header.bus_toml.as_bytes()) != header.bus_sha256 {
            return Err(bad("embedded bus config does not match its hash".into()));
        }
        let cop = CopModel {
            heating: header.heating,
            heat_pump: bus.hvac.heat_pump.clone(),
            air_conditioner: bus.hvac.air_conditioner.clone(),
        };
        let air = air
            .map(|block| air::AirData::check(block, &header, grid.points(), &bus))
            .transpose()
            .map_err(FileError::Data)?;
        validate::check(&header, &grid, &data, air.as_ref().map(|a| &a.data[..])).map_err(FileError::Data)?;
        let limits = [
            bus.hvac.q_heat_max_w.unwrap_or(f64::INFINITY),
            bus.hvac.q_cool_max_w.unwrap_or(f64::INFINITY),
            bus.hvac.p_rh_max_w.unwrap_or(f64::INFINITY),
        ];
        let system = match &header.unit {
            None => None,
            Some(u) => Some(pricing::unit_system(u, &bus).map_err(bad)?),
        };
        let mut plan = query::QueryPlan::new(&header, &grid, record_len);
        plan.rh_amb_default_pct = bus.cabin_air.as_ref().map_or(f64::NAN, |a| a.rh_amb_pct);
        Ok(Table {
            air,
            plan,
            header,
            identity,
            grid,
            data,
            record_len,
            branches,
            cop,
            limits,
            system,
        })
    }

    /// Refuse a table whose axes, windows, heating or configs differ from
    /// a grid config's.
    pub fn check_matches(&self, loaded: &LoadedGrid, table_path: &str) -> Result<(), TableError> {
        let mismatch = |what: String| TableError::Mismatch {
            path: table_path.to_string(),
            grid: loaded.path.display().to_string(),
            what,
        };
        // A climate table's ambient axis reaches its year's range.
        let extended;
        let loaded = match &self.header.climate {
            Some(c) => {
                extended = climate::apply(loaded, c, None);
                &extended
            }
            None => loaded,
        };
        let g = &loaded.grid;
        if g.axes.len() != self.header.axes.len() {
            return Err(mismatch(format!(
                "{} axes in the table, {} in the grid config",
                self.header.axes.len(),
                g.axes.len()
            )));
        }
        for (a, b) in self.header.axes.iter().zip(&g.axes) {
            if a.name != b.name || a.breakpoints != b.breakpoints {
                return Err(mismatch(format!(
                    "axis {} (table) vs {} (grid): names or breakpoints differ",
                    a.name.as_str(),
                    b.name.as_str()
                )));
            }
        }
        if self.header.windows != g.windows {
            return Err(mismatch("the comfort windows differ".into()));
        }
        if self.header.unit.is_none() && self.header.heating != g.heating {
            return Err(mismatch("the heating concept differs".into()));
        }
        if self.header.grid_sha256 != file::sha256_hex(loaded.grid_toml.as_bytes()) {
            return Err(mismatch("the grid config text differs (rebuild the table)".into()));
        }
        if self.header.bus_sha256 != file::sha256_hex(loaded.bus_toml.as_bytes()) {
            return Err(mismatch("the bus config differs (rebuild the table)".into()));
        }
        Ok(())
    }

    /// The relative humidity (%) the table's comfort model holds the
    /// cabin at where it is fixed: the bus file's `comfort.phi_cab_pct`,
    /// kept in the header.
    pub fn comfort_rh_pct(&self) -> Option<f64> {
        let bus: toml::Table = self.header.bus_toml.parse().ok()?;
        let v = bus.get("comfort")?.get("phi_cab_pct")?;
        v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
    }

    pub fn axes(&self) -> impl Iterator<Item = AxisName> + '_ {
        self.header.axes.iter().map(|a| a.name)
    }

    pub fn heating(&self) -> Heating {
        self.header.heating
    }

    /// Index of a window by name.
    pub fn window_index(&self, name: &str) -> Result<usize, TableError> {
        self.header
            .windows
            .iter()
            .position(|w| w.name == name)
            .ok_or_else(|| TableError::NoWindow {
                name: name.to_string(),
                available: self.window_names(),
            })
    }

    /// The index of the window with the default limits
    /// ([`PmvWindow::DEFAULT`](crate::solver::PmvWindow::DEFAULT)), whatever
    /// its name.
    pub fn default_window_index(&self) -> Result<usize, TableError> {
        let d = crate::solver::PmvWindow::DEFAULT;
        self.header
            .windows
            .iter()
            .position(|w| w.pmv_min == d.min && w.pmv_max == d.max)
            .ok_or_else(|| TableError::NoDefaultWindow {
                min: d.min,
                max: d.max,
                available: self.window_names(),
            })
    }

    fn window_names(&self) -> String {
        let names: Vec<&str> = self.header.windows.iter().map(|w| w.name.as_str()).collect();
        names.join(", ")
    }

    /// Grid points and file-body bytes (for `inspect`).
    pub fn points(&self) -> usize {
        self.grid.points()
    }

    /// The unit the table prices with, if it was built with one.
    pub fn system(&self) -> Option<&HvacSystem> {
        self.system.as_ref()
    }
}
