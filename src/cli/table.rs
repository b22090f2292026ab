//! `hvac-setpoint table build|query|inspect`: the offline setpoint table.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, anyhow, bail};
use clap::{Args, Subcommand};
use serde::Serialize;

use crate::table::air::AirSetpoint;
use crate::table::grid::{AxisName, GridConfig};
use crate::table::{Setpoint, Table, TableInputs, build, file};

/// The default table shipped in `lookup/`.
pub const DEFAULT_TABLE: &str = "lookup/default.table";

#[derive(Debug, Subcommand)]
pub enum TableCommand {
    /// Solve the bus over the grid of a grid config and write the table.
    ///
    /// Uses all cores; shows a progress bar on a terminal. The same configs
    /// give the same bytes on every run and machine.
    ///
    /// Before it starts, the build prints its estimate: the grid points,
    /// the file's size to the byte, the memory, and the time, from 64
    /// points of the grid solved on one thread (their mean time per point
    /// × the points ÷ the worker threads). It refuses a table over 256 MiB
    /// (the largest table the daemon, `table query` and `curve` read) and,
    /// unless --force, a build estimated at over 10 minutes.
    ///
    /// For a bus in another climate, `--weather FILE` (PVGIS, TMY3, TMY2 or
    /// EPW) takes the GHI decomposition's sun altitudes from that year
    /// (median altitude of its daylight hours per GHI bin) and extends the
    /// ambient axis to its coldest and hottest hour; `--unit` (and
    /// `--backup`) price the states with that HVAC unit's COP curves and
    /// capacities, so a query flags what the unit cannot deliver. Both are
    /// recorded in the table (`table inspect` shows them).
    Build(BuildArgs),
    /// Interpolate the table at one operating point.
    ///
    /// Inputs outside the grid are clamped to its edge and reported in
    /// `outside_grid`.
    Query(QueryArgs),
    /// Describe a table file: axes, fields, windows, provenance, size.
    Inspect {
        /// The table file (default: the first of lookup/default.table,
        /// /usr/local/share/hvac-setpoint/default.table).
        file: Option<PathBuf>,
    },
}

#[derive(Debug, Args)]
pub struct BuildArgs {
    /// Grid config: axes, windows, the bus file (default: the first of
    /// config/grid.toml, /etc/hvac-setpoint/grid.toml, the built-in copy;
    /// see `hvac-setpoint defaults`).
    #[arg(long)]
    pub grid: Option<PathBuf>,
    /// Bus parameter file to build the table for, in place of the one the
    /// grid config names (e.g. a file of config/vehicles/). The grid's
    /// passengers axis must end at or below its capacity.
    #[arg(long)]
    pub bus: Option<PathBuf>,
    /// Build even if the estimate says it takes over 10 minutes. (A table
    /// over 256 MiB is refused anyway: nothing reads one.)
    #[arg(long)]
    pub force: bool,
    /// Output table file. Its folder must exist; an existing file there is
    /// replaced atomically (a reader sees the old or the new table, never
    /// half of one). Anything but a regular file is refused.
    #[arg(long, default_value = DEFAULT_TABLE)]
    pub out: PathBuf,
    /// Weather year of the bus's climate (PVGIS CSV, NREL TMY3, TMY2 or
    /// EnergyPlus EPW) for the GHI decomposition and the ambient range.
    #[arg(long)]
    pub weather: Option<PathBuf>,
    /// Latitude (degrees north) of --weather, if its file names none.
    #[arg(long, allow_hyphen_values = true, requires = "weather")]
    pub lat: Option<f64>,
    /// Longitude (degrees east) of --weather, if its file names none.
    #[arg(long, allow_hyphen_values = true, requires = "weather")]
    pub lon: Option<f64>,
    /// HVAC unit file (config/hvac/*.toml) to price with: its heating
    /// (and cooling, else the bus file's AC) COP curves and capacities.
    #[arg(long)]
    pub unit: Option<PathBuf>,
    /// PTC backup heater file (a resistive unit) covering what --unit
    /// cannot heat.
    #[arg(long, requires = "unit")]
    pub backup: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct QueryArgs {
    /// The table file (default: the first of lookup/default.table,
    /// /usr/local/share/hvac-setpoint/default.table).
    #[arg(long)]
    pub table: Option<PathBuf>,
    /// Ambient air temperature (°C).
    #[arg(long, allow_hyphen_values = true)]
    pub ambient: f64,
    /// Global horizontal irradiance (W/m²).
    #[arg(long, default_value_t = 0.0)]
    pub ghi: f64,
    /// Passengers on board.
    #[arg(long, default_value_t = 0.0)]
    pub passengers: f64,
    /// Fraction of time the doors are open, 0…1.
    #[arg(long, default_value_t = 0.0)]
    pub door: f64,
    /// Sun altitude (°), if the table has that axis.
    #[arg(long, allow_hyphen_values = true)]
    pub sun_altitude: Option<f64>,
    /// Shading fraction, if the table has that axis.
    #[arg(long)]
    pub shade: Option<f64>,
    /// Ambient relative humidity (%), if the table has that axis (a table
    /// of a bus whose cabin humidity is computed; without the axis, the
    /// bus file's `cabin_air.rh_amb_pct`).
    #[arg(long)]
    pub rh_amb: Option<f64>,
    /// Comfort window by name (see `table inspect`); default: the table's
    /// window with the limits of EN ISO 7730 category B (PMV −0.5…+0.5),
    /// the window `solve` uses and the shipped daemon config serves.
    #[arg(long)]
    pub window: Option<String>,
    /// Also refuse the table unless it matches this grid config (and its bus).
    #[arg(long)]
    pub grid: Option<PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// The JSON of `table query`: the setpoint plus what it was asked and with.
#[derive(Serialize)]
pub struct QueryReport<'a> {
    #[serde(flatten)]
    pub setpoint: &'a Setpoint,
    pub window: &'a str,
    pub inputs: TableInputs,
    /// Axis names whose input was outside the grid (clamped).
    pub outside_grid: Vec<&'static str>,
    /// The cabin air of the answer (a table whose bus models it): the
    /// fresh-air command, the cabin's RH and CO2, named as in `solve --json`.
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub cabin_air: Option<AirSetpoint>,
    pub table_identity: &'a str,
    /// The table file read.
    pub table_file: String,
}

/// Axis names flagged outside in a setpoint.
pub fn outside_axes(table: &Table, sp: &Setpoint) -> Vec<&'static str> {
    table
        .axes()
        .enumerate()
        .filter(|(d, _)| sp.outside[*d])
        .map(|(_, a)| a.as_str())
        .collect()
}

pub fn run(cmd: TableCommand) -> anyhow::Result<()> {
    match cmd {
        TableCommand::Build(a) => {
            let t0 = Instant::now();
            let grid = crate::defaults::find("grid.toml", a.grid.as_deref(), "--grid");
            let loaded = super::defaults::load_grid_with_bus(&grid, a.bus.as_deref())?;
            let mut opts = build::BuildOptions::default();
            if let Some(w) = &a.weather {
                opts.climate = Some(
                    crate::table::climate::prepare(&loaded, w, a.lat, a.lon).map_err(|m| anyhow!("--weather {m}"))?,
                );
            }
            if let Some(u) = &a.unit {
                let read = |p: &Path| {
                    crate::physics::config::read_file(p, "pass an existing file with --unit / --backup")
                        .map_err(|e| anyhow!("{e}"))
                };
                let unit_toml = read(u)?;
                let backup_toml = a.backup.as_deref().map(read).transpose()?;
                opts.unit = Some(file::UnitInfo {
                    unit_file: u.display().to_string(),
                    unit_sha256: file::sha256_hex(unit_toml.as_bytes()),
                    unit_toml,
                    backup_file: a.backup.as_ref().map(|b| b.display().to_string()),
                    backup_sha256: backup_toml.as_ref().map(|t| file::sha256_hex(t.as_bytes())),
                    backup_toml,
                });
            }
            let estimate = crate::table::estimate::estimate(&loaded, &opts, rayon::current_num_threads())?;
            eprintln!("hvac-setpoint: estimate: {}", estimate.line());
            if let Some(why) = estimate.refusal(a.force) {
                bail!(
                    "refusing to build the table of {}: {why}. Use fewer breakpoints (or windows) in the grid \
                     config: the file takes 4 bytes per value, points × windows × radiant branches × 9 values",
                    grid.path.display()
                );
            }
            let table = build::build_with(&loaded, &opts, true)?;
            let bytes = file::encode(&table);
            // Never write a table the daemon would refuse.
            Table::from_bytes(&bytes).context("the table just built fails its own checks (a bug: please report it)")?;
            write_atomically(&a.out, &bytes)?;
            eprintln!(
                "wrote {} ({} grid points × {} windows, {:.1} MB) in {:.1} s",
                a.out.display(),
                table.data.len() / table.header.fields.len() / table.header.windows.len(),
                table.header.windows.len(),
                bytes.len() as f64 / 1e6,
                t0.elapsed().as_secs_f64()
            );
            Ok(())
        }
        TableCommand::Query(a) => query(a),
        TableCommand::Inspect { file } => {
            let found = crate::defaults::find_table(file.as_deref(), "FILE").map_err(|m| anyhow!(m))?;
            inspect(&found.path)
        }
    }
}

/// Write `bytes` to `out` so that a reader (the daemon on SIGHUP) sees
/// the old file or the whole new one, never half of it, and a crash or a
/// power cut leaves one of the two: a temporary file with a unique name
/// in the target's folder (`tempfile`; removed if anything fails), synced,
/// renamed over the target, and the folder synced. The folder must exist,
/// and an existing target must be a regular file (never a device, a FIFO
/// or a folder, which a rename would replace).
pub fn write_atomically(out: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    let shown = out.display();
    let dir = match out.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        bail!(
            "--out {shown}: the folder {} does not exist; create it first (mkdir -p) or choose another path",
            dir.display()
        );
    }
    let existing = match std::fs::symlink_metadata(out) {
        Ok(m) if !m.file_type().is_file() => bail!(
            "--out {shown} exists and is not a regular file (a device, FIFO, folder or link); \
             refusing to replace it: choose a file path"
        ),
        Ok(m) => Some(m.permissions()),
        Err(_) => None,
    };
    // A new table gets the permissions of any new file (the umask's), a
    // replaced one keeps its own; never the temporary file's 0600.
    use std::os::unix::fs::PermissionsExt;
    let mut tmp = tempfile::Builder::new()
        .prefix(".hvac-table-")
        .suffix(".partial")
        .permissions(std::fs::Permissions::from_mode(0o666))
        .tempfile_in(dir)
        .with_context(|| format!("--out {shown}: cannot create a temporary file in {}", dir.display()))?;
    if let Some(p) = existing {
        tmp.as_file()
            .set_permissions(p)
            .with_context(|| format!("--out {shown}: cannot set the permissions of {}", tmp.path().display()))?;
    }
    tmp.write_all(bytes)
        .and_then(|()| tmp.as_file().sync_all())
        .with_context(|| format!("--out {shown}: cannot write {}", tmp.path().display()))?;
    tmp.persist(out)
        .map_err(|e| anyhow!("--out {shown}: cannot rename the new table into place: {}", e.error))?;
    std::fs::File::open(dir)
        .and_then(|d| d.sync_all())
        .with_context(|| format!("--out {shown}: cannot sync the folder {}", dir.display()))?;
    Ok(())
}

fn query(a: QueryArgs) -> anyhow::Result<()> {
    let found = crate::defaults::find_table(a.table.as_deref(), "--table").map_err(|m| anyhow!(m))?;
    if !a.json {
        super::defaults::using("table", &found);
    }
    let table = Table::load(&found.path)?;
    if let Some(g) = &a.grid {
        let loaded = GridConfig::load(g)?;
        table.check_matches(&loaded, &found.path.display().to_string())?;
    }
    let window = match &a.window {
        Some(n) => table.window_index(n)?,
        None => table.default_window_index()?,
    };
    let inputs = TableInputs {
        t_amb_c: a.ambient,
        ghi_w_m2: a.ghi,
        passengers: a.passengers,
        door_open_frac: a.door,
        sun_altitude_deg: a.sun_altitude,
        zeta_sh: a.shade,
        rh_amb_pct: a.rh_amb,
    };
    if let Some(v) = a.rh_amb
        && !(0.0..=100.0).contains(&v)
    {
        bail!("--rh-amb {v} is not a relative humidity in 0…100 %");
    }
    if a.rh_amb.is_some() && !table.axes().any(|x| x == AxisName::RhAmbPct) {
        bail!(
            "--rh-amb: {} has no rh_amb_pct axis, so the outdoor humidity would change nothing (a dry table's \
             comfort is at the bus file's comfort.phi_cab_pct; a cabin-air table without the axis is at its \
             cabin_air.rh_amb_pct). Leave --rh-amb out, or build a table with the axis (config/grid-cabin-air.toml)",
            found.path.display()
        );
    }
    for (name, v) in [
        ("--ambient", a.ambient),
        ("--ghi", a.ghi),
        ("--passengers", a.passengers),
        ("--door", a.door),
    ] {
        if !v.is_finite() {
            bail!("{name} {v} is not a finite number");
        }
    }
    let sp = table.query(&inputs, window);
    let air = table.query_air(&inputs, window, &sp);
    let wname = &table.header.windows[window].name;
    let outside = outside_axes(&table, &sp);
    let mut out = super::stdout();
    if a.json {
        let report = QueryReport {
            setpoint: &sp,
            window: wname,
            inputs,
            outside_grid: outside,
            cabin_air: air,
            table_identity: &table.identity,
            table_file: found.path.display().to_string(),
        };
        serde_json::to_writer_pretty(&mut out, &report)?;
        writeln!(out)?;
    } else {
        writeln!(
            out,
            "window {wname}: {} , cabin {:.2} °C (heat below {:.2}, cool above {:.2}, passive {:.2}), radiant heaters {}",
            sp.mode,
            sp.t_cab_c,
            sp.heating_setpoint_c,
            sp.cooling_setpoint_c,
            sp.passive_t_cab_c,
            if sp.rh_on { "on" } else { "off" }
        )?;
        writeln!(
            out,
            "power {:.0} W (HVAC {:.0} W for {:.0} W of heat, panels {:.0} W); PMV {:+.2}, PPD {:.1} %",
            sp.p_tot_w, sp.p_hvac_w, sp.q_hvac_w, sp.p_rh_w, sp.pmv, sp.ppd
        )?;
        if let Some(c) = &air {
            let co2 = c.co2_ppm.map_or("undetermined (no outdoor air enters)".into(), |v| {
                format!("{v:.0} ppm (limit {:.0})", c.co2_limit_ppm)
            });
            writeln!(
                out,
                "cabin air: fresh air {:.0} m³/h (unit {:.0}, doors {:.0}), RH {:.0} % (outdoors {:.0} %), CO2 {co2}",
                c.fresh_air_m3_h, c.v_fresh_m3_h, c.door_air_m3_h, c.rh_cab_pct, c.rh_amb_pct
            )?;
        }
        if sp.exceeds_capacity {
            writeln!(
                out,
                "beyond the unit's capacity: it runs at full capacity and the cabin falls short of the window"
            )?;
        }
        if !outside.is_empty() {
            writeln!(out, "outside the grid (clamped): {}", outside.join(", "))?;
        }
    }
    out.flush()?;
    Ok(())
}

/// The bus file's capacity limits as `inspect` shows them.
fn bus_limits(h: &file::TableHeader) -> String {
    match crate::physics::config::BusConfig::from_toml_str(&h.bus_toml, Path::new("<embedded bus config>")) {
        Ok(b) => match (b.hvac.q_heat_max_w, b.hvac.q_cool_max_w) {
            (None, None) => "no capacity limit".into(),
            (hq, cq) => format!(
                "heating ≤ {}, cooling ≤ {}",
                hq.map_or("∞".into(), |q| format!("{q:.0} W")),
                cq.map_or("∞".into(), |q| format!("{q:.0} W"))
            ),
        },
        Err(_) => "limits unreadable".into(),
    }
}

fn inspect(file: &Path) -> anyhow::Result<()> {
    let t0 = Instant::now();
    let table = Table::load(file)?;
    let load_ms = t0.elapsed().as_secs_f64() * 1e3;
    let size = std::fs::metadata(file).map(|m| m.len()).unwrap_or(0);
    let h = &table.header;
    let mut out = super::stdout();
    writeln!(
        out,
        "{}: setpoint table, format {}",
        file.display(),
        if table.has_cabin_air() {
            file::FORMAT_VERSION
        } else {
            file::DRY_FORMAT_VERSION
        }
    )?;
    writeln!(out, "  identity      sha256 {}", table.identity)?;
    writeln!(out, "  built by      hvac-setpoint {}", h.tool_version)?;
    writeln!(
        out,
        "  heating       {:?}; radiant branches {:?}",
        h.heating, h.branches
    )?;
    match &h.climate {
        Some(c) => {
            writeln!(
                out,
                "  climate       {} ({}, {}, sha256 {}), {:.3}° N {:.3}° E{}; {} hours, T∞ {:.1} … {:.1} °C",
                c.site.as_deref().unwrap_or("unnamed site"),
                c.format,
                c.weather_file,
                c.weather_sha256,
                c.lat_deg,
                c.lon_deg,
                c.utc_offset_h.map_or(String::new(), |o| format!(", UTC{o:+}")),
                c.hours,
                c.t_amb_min_c,
                c.t_amb_max_c
            )?;
            writeln!(
                out,
                "                GHI decomposition from this year's sun altitudes; ambient axis reaches its range"
            )?;
        }
        None => writeln!(
            out,
            "  climate       none given: the grid config's [ghi] decomposition and axes"
        )?,
    }
    match (&h.unit, table.system()) {
        (Some(u), Some(sys)) => {
            let cap = |c: &crate::hvac::Capacity, at: f64| match c.q_rated_w {
                None => "unlimited".to_string(),
                Some(_) => format!("{:.1} kW at {at} °C", c.max_w(at) / 1000.0),
            };
            let cut = |c: &crate::hvac::Capacity| {
                let mut v = Vec::new();
                if let Some(t) = c.t_amb_min_c {
                    v.push(format!("off below {t} °C"));
                }
                if let Some(t) = c.t_amb_max_c {
                    v.push(format!("off above {t} °C"));
                }
                if v.is_empty() {
                    String::new()
                } else {
                    format!(", {}", v.join(", "))
                }
            };
            writeln!(
                out,
                "  unit          {} (sha256 {}): heating {}, COP {:.2} at a 20 K lift, {}{}",
                u.unit_file,
                u.unit_sha256,
                match sys.cop.heating {
                    crate::physics::config::Heating::Hp => "heat pump",
                    crate::physics::config::Heating::Ptc => "PTC",
                },
                sys.cop.heating_cop(20.0),
                cap(&sys.heat, 0.0),
                cut(&sys.heat)
            )?;
            writeln!(
                out,
                "                cooling COP {:.2} at 35 °C outside / 25 °C inside, {}{}",
                sys.cop.cooling_cop(-10.0),
                cap(&sys.cool, 35.0),
                cut(&sys.cool)
            )?;
            if let (Some(b), Some(bc)) = (&u.backup_file, &sys.backup) {
                writeln!(out, "                backup heater {b}, {}", cap(bc, 0.0))?;
            }
        }
        _ => writeln!(
            out,
            "  unit          none given: the bus file's [hvac] curves and limits ({})",
            match (table.header.heating, bus_limits(h)) {
                (crate::physics::config::Heating::Hp, l) => format!("heat pump, {l}"),
                (crate::physics::config::Heating::Ptc, l) => format!("PTC heating, {l}"),
            }
        )?,
    }
    writeln!(
        out,
        "  size          {:.2} MB, {} points × {} fields (f32), loaded and checked in {load_ms:.1} ms",
        size as f64 / 1e6,
        table.points(),
        h.fields.len()
    )?;
    writeln!(out, "  axes")?;
    for a in &h.axes {
        writeln!(
            out,
            "    {:<17} {:>3} breakpoints {:?} {}",
            a.name.as_str(),
            a.breakpoints.len(),
            a.breakpoints,
            a.unit
        )?;
    }
    writeln!(out, "  windows")?;
    for w in &h.windows {
        writeln!(out, "    {:<10} PMV {:+} … {:+}", w.name, w.pmv_min, w.pmv_max)?;
    }
    writeln!(
        out,
        "  fields per branch (window-independent): {}",
        crate::table::POINT_FIELDS.map(|f| f.0).join(", ")
    )?;
    writeln!(
        out,
        "  fields per window and branch: {}",
        crate::table::WINDOW_FIELDS.map(|f| f.0).join(", ")
    )?;
    writeln!(
        out,
        "  data          every value checked: finite, in its physical range, monotone in the PMV window"
    )?;
    writeln!(out, "  bus config    sha256 {}", h.bus_sha256)?;
    writeln!(out, "  grid config   sha256 {}", h.grid_sha256)?;
    out.flush()?;
    Ok(())
}
