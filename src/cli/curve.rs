//! `hvac-setpoint curve`: the single-input setpoint curve T_set = f(T_amb)
//! for HVAC controllers that take nothing else, derived from the year's
//! hourly optimal states ([`crate::study::savings::curve`]); a thin front that
//! writes it as CSV and as a `[fallback]` table for the daemon.

use std::path::{Path, PathBuf};

use std::io::Write;

use clap::Args;

use super::outputs::Outputs;
use crate::daemon::config::FallbackConfig;
use crate::physics::config::{BusConfig, Heating};
use crate::physics::model::BusModel;
use crate::solver::PmvWindow;
use crate::study::config::StudyConfig;
use crate::study::savings::curve;
use crate::study::savings::policies::{FamilyRef, PolicyStats, price};
use crate::study::{self, concepts::Family};
use crate::table::Table;
use crate::table::grid::AxisName;

#[derive(Debug, Args)]
#[command(after_long_help = "\
What it does:
  1. Every service hour of the weather year becomes a scenario, as in
     `hvac-setpoint study` (same study file, passengers, doors, sun).
  2. For the comfort window --window of the setpoint table, every hour is
     solved for its passive state and the cabin temperatures at the
     window's lower and upper PMV limits (its optimal heating and cooling
     setpoints), radiant panels off.
  3. The hours are put into bins by ambient temperature, one per ambient
     breakpoint of the table (each hour to the nearest). Each bin gets the
     lowest heating setpoint at which the hours the optimum heats reach the
     window's lower PMV limit on average, and the highest cooling setpoint
     at which the hours it cools stay at its upper limit on average; a bin
     without heating (cooling) hours gets a setpoint that heats (cools)
     none of them. At a fixed cabin temperature the heat does not depend on
     the COP and the energy rises with the heating setpoint and falls with
     the cooling setpoint, so these are the least-energy setpoints for
     either concept: --concept changes the energy reported, not the curve.
  4. The curve is applied to the year as a controller would apply it
     (linear between breakpoints, held beyond them; the cabin held at the
     heating setpoint when the passive cabin is colder, at the cooling
     setpoint when it is warmer) and compared with the exact hourly
     optimum: annual mean power and PPD (the paper's Sec. 4.3 means), the
     hours more than 0.1 PMV outside the window.

Outputs:
  --out FILE    t_amb_c,heating_setpoint_c,cooling_setpoint_c, one row per
                ambient breakpoint that has hours (°C, 0.01 K: heating
                setpoints rounded up, cooling down)
  --toml FILE   a complete [fallback] table for the daemon's config (this
                curve; grace_s and unknown_ambient kept from
                --daemon-config); default: --out with its extension
                replaced by .toml (curve.csv → curve.toml, curve →
                curve.toml)

Both paths are checked before the year is solved: refused are a folder, a
folder that does not exist or cannot be written, the two outputs being
one file (also under another name or through a link), an --out ending in
.toml without --toml (its TOML would be itself), and an --out that is a
device or FIFO without --toml (no name is derived from /dev/null). Then
both are written or neither: each to a temporary file in its target's
folder, renamed into place once both are complete. A device or FIFO
(/dev/null, /dev/stdout) is written directly, before the renames: with
`--toml /dev/full` the CSV is not written either. A link is followed (the
file it points to is replaced, the link stays).

Examples:
  hvac-setpoint curve --window B --out curve.csv
  hvac-setpoint curve --window operator --concept ptc --out ptc.csv --toml ptc-fallback.toml
  hvac-setpoint curve --window B --out /dev/null --toml fallback.toml
  hvac-setpoint curve --window B --weather zurich_tmy.csv --lat 47.37 --lon 8.54 --out zurich.csv")]
pub struct CurveArgs {
    /// Comfort window of the table, by name (see `hvac-setpoint table
    /// inspect`), e.g. B for PMV ±0.5.
    #[arg(long)]
    pub window: String,
    /// Output CSV file (see "Outputs" in --help).
    #[arg(long)]
    pub out: PathBuf,
    /// Output [fallback] TOML file (default: --out with its extension
    /// replaced by .toml).
    #[arg(long)]
    pub toml: Option<PathBuf>,
    /// Heating concept the energy is reported for (the curve is the same).
    #[arg(long, value_enum, default_value_t = ConceptArg::Hp)]
    pub concept: ConceptArg,
    /// Setpoint table whose window and ambient breakpoints are used
    /// (default: the first of lookup/default.table,
    /// /usr/local/share/hvac-setpoint/default.table).
    #[arg(long)]
    pub table: Option<PathBuf>,
    /// Daemon config whose [fallback] grace_s and unknown_ambient the TOML
    /// keeps (default: the first of config/daemon.toml,
    /// /etc/hvac-setpoint/daemon.toml, the built-in copy).
    #[arg(long)]
    pub daemon_config: Option<PathBuf>,
    /// Weather file: PVGIS CSV, NREL TMY3 CSV, TMY2 or EnergyPlus EPW (the
    /// format is recognised from the content); default: the study file's.
    #[arg(long)]
    pub weather: Option<PathBuf>,
    #[command(flatten)]
    pub year: super::year::YearArgs,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ConceptArg {
    /// HP-AC: heat pump heating.
    Hp,
    /// PTC-AC: resistive heating, COP 1.
    Ptc,
}

/// `grace_s` and `unknown_ambient` of a daemon config's [fallback].
fn daemon_fallback(path: &Path) -> anyhow::Result<FallbackConfig> {
    let text = crate::physics::config::read_file(path, "pass an existing file with --daemon-config")?;
    let value: toml::Value = toml::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    let fallback = value
        .get("fallback")
        .cloned()
        .ok_or_else(|| anyhow::anyhow!("{}: no [fallback] table", path.display()))?;
    fallback
        .try_into()
        .map_err(|e| anyhow::anyhow!("{}: [fallback]: {e}", path.display()))
}

/// The CSV's and the TOML's paths, checked (see "Outputs" in --help).
fn outputs(a: &CurveArgs) -> anyhow::Result<(PathBuf, Outputs)> {
    let toml = match &a.toml {
        Some(t) => t.clone(),
        None => {
            let special = std::fs::metadata(&a.out).is_ok_and(|m| !m.is_file() && !m.is_dir());
            if special {
                anyhow::bail!(
                    "--out {} is not a regular file, so no TOML name is derived from it: pass --toml FILE \
                     (/dev/null too, to drop the TOML)",
                    a.out.display()
                );
            }
            let derived = a.out.with_extension("toml");
            if derived == a.out {
                anyhow::bail!(
                    "--out {}: the TOML's default name (--out with the extension .toml) is that file itself; \
                     give the CSV another name (e.g. {}) or pass --toml FILE",
                    a.out.display(),
                    a.out.with_extension("csv").display()
                );
            }
            derived
        }
    };
    let flag = if a.toml.is_some() { "--toml" } else { "the TOML" };
    let planned = Outputs::plan(vec![(Some("--out"), a.out.clone()), (Some(flag), toml.clone())])?;
    Ok((toml, planned))
}

pub fn run(a: CurveArgs) -> anyhow::Result<()> {
    a.year.check()?;
    let (toml_path, outputs) = outputs(&a)?;
    let table_file = crate::defaults::find_table(a.table.as_deref(), "--table").map_err(|m| anyhow::anyhow!(m))?;
    let daemon_file = crate::defaults::find("daemon.toml", a.daemon_config.as_deref(), "--daemon-config");
    let (study_file, bus_file) = (a.year.study_file(), a.year.bus_file());
    for (role, f) in [
        ("table", &table_file),
        ("daemon config", &daemon_file),
        ("study file", &study_file),
        ("bus file", &bus_file),
    ] {
        super::defaults::using(role, f);
    }
    let mut out = super::stdout();
    let (heating, family) = match a.concept {
        ConceptArg::Hp => (Heating::Hp, Family::HpAc),
        ConceptArg::Ptc => (Heating::Ptc, Family::PtcAc),
    };
    let table = Table::load(&table_file.path)?;
    let wi = table
        .window_index(&a.window)
        .map_err(|e| anyhow::anyhow!("--window: {e}"))?;
    let spec = &table.header.windows[wi];
    let window = PmvWindow::new(spec.pmv_min, spec.pmv_max)?;
    let breakpoints = table
        .header
        .axes
        .iter()
        .find(|x| x.name == AxisName::TAmbC)
        .map(|x| x.breakpoints.clone())
        .ok_or_else(|| anyhow::anyhow!("{}: the table has no t_amb_c axis", table_file.path.display()))?;
    let fallback = daemon_fallback(&daemon_file.path)?;
    let study_cfg = StudyConfig::load(&study_file.path)?;
    super::year::check_weather_file(&study_cfg, &study_file, a.weather.as_deref())?;
    let bus = BusConfig::load(&bus_file.path)?;
    let model = BusModel::new(bus)
        .and_then(|m| m.with_radiant_heaters(0.0, m.t_rh_target_c))
        .map_err(|e| anyhow::anyhow!("{}: {e}", bus_file.path.display()))?
        .with_heating(heating);
    let opts = a.year.options(a.weather.clone());
    let (set, _, hours_by_month) = study::scenarios(&opts, &study_cfg, &model)?;
    let scenarios = &set.scenarios;
    let hours = curve::window_hours(&model, scenarios, window);
    let derived = curve::derive(&model, scenarios, &hours, &spec.name, window, &breakpoints)
        .map_err(|e| anyhow::anyhow!("deriving the curve: {e}"))?;
    if derived.bins.is_empty() {
        anyhow::bail!("no hour of the weather year could be solved; nothing to derive");
    }

    // The year with the curve against the exact optimum.
    let fam = FamilyRef {
        family,
        concept: 0,
        label: family.label().into(),
        cop: model.cop.clone(),
        radiant: false,
    };
    let with_curve =
        crate::study::savings::hourly::curve_hours(&model, &derived.curve(), std::slice::from_ref(&fam), scenarios);
    let (mut opt, mut cur) = (PolicyStats::default(), PolicyStats::default());
    let (mut opt_far, mut cur_far) = (
        crate::study::aggregate::MonthlyMean::default(),
        crate::study::aggregate::MonthlyMean::default(),
    );
    let far = |pmv: f64| {
        if pmv < window.min - 0.1 || pmv > window.max + 0.1 {
            1.0
        } else {
            0.0
        }
    };
    for ((s, w), c) in scenarios.iter().zip(&hours).zip(&with_curve) {
        if let (Some(w), Ok(c)) = (w, c) {
            let o = price(&w.optimum, &fam.cop, s.scenario.t_amb_c);
            opt.add(s.month, &o);
            cur.add(s.month, &c[0]);
            opt_far.add(s.month, far(o.pmv));
            cur_far.add(s.month, far(c[0].pmv));
        }
    }

    let service_hours: u64 = hours_by_month.iter().sum();
    let provenance = vec![
        format!(
            "Derived by `hvac-setpoint curve --window {} --concept {}` (hvac-setpoint {}):",
            spec.name,
            match a.concept {
                ConceptArg::Hp => "hp",
                ConceptArg::Ptc => "ptc",
            },
            env!("CARGO_PKG_VERSION")
        ),
        format!(
            "weather {}, {} service hours ({}), bus {}, window {} (PMV {} … {}) of {}.",
            set.place.weather_file.display(),
            service_hours,
            study_file.path.display(),
            bus_file.path.display(),
            spec.name,
            spec.pmv_min,
            spec.pmv_max,
            table_file.path.display()
        ),
        "Per ambient bin: the least-energy heating and cooling setpoints that keep the window's".into(),
        "PMV limits on average over the hours that need heating or cooling.".into(),
        format!(
            "grace_s and unknown_ambient are kept from {}.",
            daemon_file.path.display()
        ),
    ];
    let csv = derived.to_csv();
    let toml = derived.to_fallback_toml(&provenance, fallback.grace_s, fallback.unknown_ambient);
    outputs.write(&[csv.as_bytes(), toml.as_bytes()])?;
    writeln!(
        out,
        "derived curve, window {} (PMV {} … {}), {} of {} service hours, {} ambient breakpoints {} … {} °C{}",
        spec.name,
        spec.pmv_min,
        spec.pmv_max,
        scenarios.len() - derived.skipped_hours,
        scenarios.len(),
        derived.bins.len(),
        derived.bins[0].t_amb_c,
        derived.bins[derived.bins.len() - 1].t_amb_c,
        if derived.bins.iter().any(|b| b.clash) {
            " (some bins: heating above cooling, cooling raised to it)"
        } else {
            ""
        }
    )?;
    writeln!(
        out,
        "{} over the year        mean power   mean PPD   hours > 0.1 PMV outside the window",
        fam.label
    )?;
    for (name, st, f) in [("exact hourly optimum", &opt, &opt_far), ("this curve", &cur, &cur_far)] {
        writeln!(
            out,
            "  {name:<22} {:8.0} W   {:6.2} %   {:5.1} %",
            st.p_tot_w.annual(),
            st.ppd_pct.annual(),
            100.0 * f.annual()
        )?;
    }
    writeln!(out, "→ {} and {}", a.out.display(), toml_path.display())?;
    out.flush()?;
    Ok(())
}
