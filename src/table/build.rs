//! Building a setpoint table: solve the bus at every grid point (all cores,
//! rayon) for every window and radiant branch, in grid order, so the same
//! configs always give the same bytes. Optionally for one climate (its GHI
//! decomposition and ambient range, [`super::climate`]) and priced with one
//! HVAC unit (its COP and capacities; the stored states do not depend on
//! it).

use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use thiserror::Error;

use super::file::{AxisInfo, ClimateInfo, TableFile, TableHeader, UnitInfo, sha256_hex};
use super::grid::{AxisName, LoadedGrid};
use super::interp::RectGrid;
use super::{NB, field_list};
use crate::physics::cabin_air_config::AirOverride;
use crate::physics::config::Heating;
use crate::physics::ghi::GhiDecomposition;
use crate::physics::model::{BusModel, ModelError, Scenario};
use crate::solver::{ScenarioSolver, SolveError};

#[derive(Debug, Error)]
pub enum BuildError {
    #[error("{grid}: cannot build the bus model: {source}")]
    Model { grid: String, source: ModelError },
    #[error("grid point {point}: {source}")]
    Solve { point: String, source: SolveError },
    #[error("{file}: {message}")]
    Unit { file: String, message: String },
}

/// The scenario at a grid point: axes first, then defaults, then the GHI
/// decomposition for DNI, DHI and (unless given) the sun altitude.
pub fn scenario_at(loaded: &LoadedGrid, coords: &[f64]) -> Scenario {
    let g = &loaded.grid;
    let value = |name: AxisName| {
        g.axes
            .iter()
            .position(|a| a.name == name)
            .map(|d| coords[d])
            .or(g.defaults.get(name))
    };
    scenario_of(value, &g.ghi)
}

/// The scenario of the axes' and defaults' `value`s (absent: 0), the GHI
/// decomposed by `ghi` for DNI, DHI and (unless given) the sun altitude:
/// at a grid point here, at a query's inputs in `humidity`.
pub(super) fn scenario_of(value: impl Fn(AxisName) -> Option<f64>, ghi: &GhiDecomposition) -> Scenario {
    let irr = ghi.decompose(value(AxisName::GhiWM2).unwrap_or(0.0), value(AxisName::SunAltitudeDeg));
    Scenario {
        t_amb_c: value(AxisName::TAmbC).unwrap_or(0.0),
        dni_w_m2: irr.dni_w_m2,
        dhi_w_m2: irr.dhi_w_m2,
        sun_altitude_deg: irr.sun_altitude_deg,
        passengers: value(AxisName::Passengers).unwrap_or(0.0),
        door_open_frac: value(AxisName::DoorOpenFrac).unwrap_or(0.0),
        zeta_sh: value(AxisName::ZetaSh).unwrap_or(0.0),
    }
}

/// The bus model a table is built with: the grid's heating concept, and
/// no capacity limits (the table stores the heat needed; queries flag a
/// point beyond the bus file's limits).
/// A grid point as an error names it (`t_amb_c = -10, ghi_w_m2 = 0, …`).
pub(super) fn point_name(g: &super::grid::GridConfig, coords: &[f64]) -> String {
    g.axes
        .iter()
        .zip(coords)
        .map(|(a, v)| format!("{} = {v}", a.name.as_str()))
        .collect::<Vec<_>>()
        .join(", ")
}

pub fn table_model(loaded: &LoadedGrid) -> Result<BusModel, BuildError> {
    let mut bus = loaded.bus.clone();
    bus.hvac.heating = loaded.grid.heating;
    bus.hvac.q_heat_max_w = None;
    bus.hvac.q_cool_max_w = None;
    bus.hvac.p_rh_max_w = None;
    BusModel::new(bus).map_err(|source| BuildError::Model {
        grid: loaded.path.display().to_string(),
        source,
    })
}

/// The outdoor air at a grid point: its ambient humidity where that is an
/// axis, else the bus file's (`cabin_air.rh_amb_pct`).
pub fn outdoor_at(loaded: &LoadedGrid, coords: &[f64]) -> AirOverride {
    let rh = loaded
        .grid
        .axes
        .iter()
        .position(|a| a.name == AxisName::RhAmbPct)
        .map(|d| coords[d]);
    AirOverride::weather(rh, None)
}

/// One grid point's records, window by window, each [`NB`] values per
/// branch, and the cabin air's block records where the bus models it
/// ([`super::air`]).
pub(super) fn record(
    model: &BusModel,
    loaded: &LoadedGrid,
    sc: &Scenario,
    outdoor: AirOverride,
    branches: usize,
) -> Result<(Vec<f32>, Option<Vec<f32>>), SolveError> {
    let windows = &loaded.grid.windows;
    if super::air::modelled(&model.config) {
        let (rec, air) = super::air::record(model, sc, windows, branches, outdoor)?;
        return Ok((rec, Some(air)));
    }
    let mut rec = vec![0.0f32; windows.len() * branches * NB];
    let solver = ScenarioSolver::new(model, sc)?;
    for b in 0..branches {
        let rh_on = b == 1;
        let p = solver.passive(rh_on)?;
        for (w, win) in windows.iter().enumerate() {
            let h = solver.at_pmv(win.pmv_min, rh_on)?;
            let c = solver.at_pmv(win.pmv_max, rh_on)?;
            let o = (w * branches + b) * NB;
            rec[o..o + NB].copy_from_slice(&super::record_values(&p, &h, &c));
        }
    }
    Ok((rec, None))
}

/// What a table is built for beyond its grid config.
#[derive(Debug, Clone, Default)]
pub struct BuildOptions {
    /// The climate and the decomposition from its weather year
    /// ([`super::climate::prepare`]).
    pub climate: Option<(ClimateInfo, crate::physics::ghi::GhiDecomposition)>,
    /// The HVAC unit to price with (its heating concept is the table's).
    pub unit: Option<UnitInfo>,
}

/// Build the table of a loaded grid config. `progress` shows a bar on a
/// terminal.
pub fn build(loaded: &LoadedGrid, progress: bool) -> Result<TableFile, BuildError> {
    build_with(loaded, &BuildOptions::default(), progress)
}

/// What a build works on: the grid as the climate adjusts it, the heating
/// concept the table records, the model it solves and the radiant
/// branches. Shared with the estimate (`super::estimate`).
pub(super) struct Plan {
    pub loaded: LoadedGrid,
    pub heating: Heating,
    pub model: BusModel,
    pub branches: Vec<String>,
}

pub(super) fn plan(loaded: &LoadedGrid, opts: &BuildOptions) -> Result<Plan, BuildError> {
    let loaded = match &opts.climate {
        Some((info, ghi)) => super::climate::apply(loaded, info, Some(ghi)),
        None => loaded.clone(),
    };
    let heating = match &opts.unit {
        Some(u) => {
            let system = super::pricing::unit_system(u, &loaded.bus).map_err(|message| BuildError::Unit {
                file: u.unit_file.clone(),
                message,
            })?;
            system.cop.heating
        }
        None => loaded.grid.heating,
    };
    let model = table_model(&loaded)?;
    let branches: Vec<String> = if model.has_radiant_heaters() {
        vec!["off".into(), "on".into()]
    } else {
        vec!["off".into()]
    };
    Ok(Plan {
        loaded,
        heating,
        model,
        branches,
    })
}

/// The header of the table a plan builds.
pub(super) fn header(plan: &Plan, opts: &BuildOptions) -> TableHeader {
    let (loaded, g) = (&plan.loaded, &plan.loaded.grid);
    TableHeader {
        tool_version: env!("CARGO_PKG_VERSION").to_string(),
        axes: g
            .axes
            .iter()
            .map(|a| AxisInfo {
                name: a.name,
                unit: a.name.unit().to_string(),
                breakpoints: a.breakpoints.clone(),
            })
            .collect(),
        fields: field_list(&plan.branches),
        branches: plan.branches.clone(),
        windows: g.windows.clone(),
        heating: plan.heating,
        defaults: g.defaults,
        ghi: g.ghi.clone(),
        bus_sha256: sha256_hex(loaded.bus_toml.as_bytes()),
        bus_toml: loaded.bus_toml.clone(),
        grid_sha256: sha256_hex(loaded.grid_toml.as_bytes()),
        grid_toml: loaded.grid_toml.clone(),
        climate: opts.climate.as_ref().map(|c| c.0.clone()),
        unit: opts.unit.clone(),
    }
}

/// [`build`] for a climate and a unit.
pub fn build_with(loaded: &LoadedGrid, opts: &BuildOptions, progress: bool) -> Result<TableFile, BuildError> {
    let plan = plan(loaded, opts)?;
    let (loaded, model) = (&plan.loaded, &plan.model);
    let g = &loaded.grid;
    let nb = plan.branches.len();
    let grid = RectGrid::new(g.axes.iter().map(|a| a.breakpoints.clone()).collect());
    let bar = if progress {
        ProgressBar::new(grid.points() as u64)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} points, {elapsed} elapsed, ETA {eta}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_message("building table");
    let records: Vec<(Vec<f32>, Option<Vec<f32>>)> = (0..grid.points())
        .into_par_iter()
        .map(|i| {
            let mut coords = vec![0.0; grid.dims()];
            grid.point(i, &mut coords);
            let sc = scenario_at(loaded, &coords);
            let r = record(model, loaded, &sc, outdoor_at(loaded, &coords), nb).map_err(|source| BuildError::Solve {
                point: point_name(g, &coords),
                source,
            });
            bar.inc(1);
            r
        })
        .collect::<Result<_, _>>()?;
    bar.finish_and_clear();
    // Window-major: all points of window 0, then window 1, …
    let per_window = nb * NB;
    let mut data = Vec::with_capacity(records.len() * g.windows.len() * per_window);
    for w in 0..g.windows.len() {
        for (r, _) in &records {
            data.extend_from_slice(&r[w * per_window..(w + 1) * per_window]);
        }
    }
    let air = super::air::modelled(&model.config).then(|| {
        let per_window = nb * super::air::NA;
        let mut air = Vec::with_capacity(records.len() * g.windows.len() * per_window);
        for w in 0..g.windows.len() {
            for (_, a) in &records {
                let a = a.as_deref().unwrap_or_default();
                air.extend_from_slice(&a[w * per_window..(w + 1) * per_window]);
            }
        }
        super::file::AirBlock {
            fields: super::air::field_list(&plan.branches),
            data: air,
        }
    });
    Ok(TableFile {
        header: header(&plan, opts),
        data,
        air,
    })
}
