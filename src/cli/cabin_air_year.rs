//! `hvac-setpoint study --cabin-air`: the paper's dry cabin against the
//! humid, ventilated one, with fixed and with demand-controlled fresh air,
//! for every climate (issue 24's part 5); a thin front over
//! [`crate::study::cabin_air`] that writes its tables and figure.

use std::io::Write;
use std::path::Path;

use anyhow::Context;

use super::study::StudyArgs;
use crate::physics::config::BusConfig;
use crate::study::cabin_air::{self, report, report::files};

pub fn run(a: &StudyArgs) -> anyhow::Result<()> {
    a.year.check()?;
    let (study_file, bus_file) = (a.year.study_file(), a.year.bus_file());
    let climates_file = crate::defaults::find("climates.toml", a.climates_file.as_deref(), "--climates-file");
    let baselines_file =
        (!a.no_baselines).then(|| crate::defaults::find("baselines.toml", a.baselines.as_deref(), "--baselines"));
    for (role, f) in [
        ("study file", Some(&study_file)),
        ("bus file", Some(&bus_file)),
        ("climates file", Some(&climates_file)),
        ("baselines file", baselines_file.as_ref()),
    ] {
        if let Some(f) = f {
            super::defaults::using(role, f);
        }
    }
    let baselines = match &baselines_file {
        Some(f) => crate::baseline::BaselinesConfig::load(&f.path)?.baselines,
        None => Vec::new(),
    };
    let study = crate::study::config::StudyConfig::load(&study_file.path)?;
    let bus = BusConfig::load(&bus_file.path)?;
    let s = cabin_air::run(
        &climates_file.path,
        &a.weather,
        a.quick,
        &study,
        &bus,
        &bus_file.path,
        &baselines,
    )?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("cannot create {}", a.out.display()))?;
    let out = a.out.as_path();
    write(out, files::TABLE, &report::table_csv(&s))?;
    write(out, files::MONTHLY, &report::monthly_csv(&s))?;
    write(out, files::SUMMARY_MD, &report::summary_md(&s))?;
    let json = report::summary_json(&s);
    write(out, files::SUMMARY_JSON, &(serde_json::to_string_pretty(&json)? + "\n"))?;
    let svg = report::figure_svg(&s).map_err(|m| anyhow::anyhow!("plot {}: {m}", files::FIGURE))?;
    write(out, files::FIGURE, &svg)?;
    let mut w = super::stdout();
    writeln!(
        w,
        "Cabin air ({} climates, PMV ±{}): MWh per bus and year, dry / fixed / demand fresh air",
        s.climates.len(),
        s.window.max
    )?;
    for c in &s.climates {
        let e: Vec<String> = c
            .variants
            .iter()
            .filter(|v| cabin_air::VARIANTS.contains(&v.variant.as_str()))
            .map(|v| {
                let unmet = if v.unmet_h > 0 {
                    format!(" ({} h unmet)", v.unmet_h)
                } else {
                    String::new()
                };
                format!("{:.2}{unmet}", v.energy_kwh / 1000.0)
            })
            .collect();
        writeln!(w, "  {:<28} {}; {:.1} s", c.name, e.join(" / "), c.runtime_s)?;
        for (b, saving) in c.baselines.iter().zip(report::baseline_savings(c)) {
            writeln!(
                w,
                "    against {:<24} dry {:+.1} %, with fresh air {:+.1} % (demand against the baseline's fixed rate)",
                b.name, saving.0, saving.1
            )?;
        }
    }
    writeln!(
        w,
        "  → {d}/{}, {d}/{}, {d}/{}",
        files::TABLE,
        files::SUMMARY_MD,
        files::FIGURE,
        d = out.display()
    )?;
    writeln!(w, "runtime_s {:.2}", s.runtime_s)?;
    w.flush()?;
    Ok(())
}

fn write(dir: &Path, name: &str, text: &str) -> anyhow::Result<()> {
    let p = dir.join(name);
    std::fs::write(&p, text).with_context(|| format!("cannot write {}", p.display()))
}
