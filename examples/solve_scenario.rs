//! Solve one operating scenario of the bundled bus (`config/bus.toml`) for
//! the minimum electric power that keeps the passengers' mean PMV inside
//! EN ISO 7730 category B (−0.5…+0.5), and print every heat flow of the
//! steady state (eqs. 1–16 of the model), the power and the comfort.
//!
//! It is what `hvac-setpoint solve` does, through the library: load and
//! validate a bus file (`BusConfig::load`), build the model once
//! (`BusModel::new`: the geometry and view factors), describe the
//! conditions (`Scenario`) and solve (`solver::solve`). The result's
//! `State` holds the temperatures, the heat flows, the power and the PMV.
//!
//! ```text
//! cargo run --release --example solve_scenario -- --ambient -5 --passengers 40 --door 0.15
//! ```
//!
//! Options (each optional): `--ambient °C`, `--dni W/m²`, `--dhi W/m²`,
//! `--sun-altitude °`, `--passengers N`, `--door FRACTION`, `--bus FILE`;
//! the defaults are those of `hvac-setpoint solve` (0 °C, no sun, 30
//! passengers, doors open 10 % of the time).

use std::path::PathBuf;

use hvac_setpoint::physics::config::BusConfig;
use hvac_setpoint::physics::model::{BusModel, Scenario};
use hvac_setpoint::solver::{self, PmvWindow, SolveOptions, State};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut bus = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/config/bus.toml"));
    let (mut ambient, mut dni, mut dhi, mut altitude, mut passengers, mut door) = (0.0, 0.0, 0.0, 0.0, 30.0, 0.1);
    let mut args = std::env::args().skip(1);
    while let Some(flag) = args.next() {
        let value = args.next().ok_or_else(|| format!("{flag} needs a value"))?;
        let number = || value.parse::<f64>().map_err(|e| format!("{flag} {value}: {e}"));
        match flag.as_str() {
            "--ambient" => ambient = number()?,
            "--dni" => dni = number()?,
            "--dhi" => dhi = number()?,
            "--sun-altitude" => altitude = number()?,
            "--passengers" => passengers = number()?,
            "--door" => door = number()?,
            "--bus" => bus = PathBuf::from(value),
            _ => return Err(format!("unknown option {flag}").into()),
        }
    }

    // The expensive part (passenger placement, view factors to the
    // ceiling panels) happens once here; each solve then takes microseconds.
    let model = BusModel::new(BusConfig::load(&bus)?)?;
    let scenario = Scenario {
        t_amb_c: ambient,
        dni_w_m2: dni,
        dhi_w_m2: dhi,
        sun_altitude_deg: altitude,
        passengers,
        door_open_frac: door,
        // The bus file's shading fraction for a time of year not given.
        zeta_sh: model.zeta_sh(None),
    };
    // Root finding on the PMV limits, the radiant panels tried on and off.
    let solution = solver::solve(&model, &scenario, PmvWindow::DEFAULT, SolveOptions::default())?;
    print_state(&bus, &scenario, &solution.best);
    Ok(())
}

fn print_state(bus: &std::path::Path, sc: &Scenario, s: &State) {
    println!("bus file        {}", bus.display());
    println!(
        "scenario        T∞ {:.1} °C, DNI {:.0} / DHI {:.0} W/m², sun {:.1}°, {:.1} passengers, doors open {:.0} %",
        sc.t_amb_c,
        sc.dni_w_m2,
        sc.dhi_w_m2,
        sc.sun_altitude_deg,
        sc.passengers,
        100.0 * sc.door_open_frac
    );
    println!(
        "operating mode  {}, radiant panels {}",
        s.mode,
        if s.rh_on { "on" } else { "off" }
    );
    println!();
    println!("temperatures (°C)");
    println!("  T_cab     {:8.2}  cabin air", s.t_cab_c);
    if let Some(t_rh) = s.t_rh_c {
        println!("  T_rh      {t_rh:8.2}  radiant panels");
    }
    println!("  T_si      {:8.2}  inner shell", s.t_si_c);
    println!("  T_so      {:8.2}  outer shell", s.t_so_c);
    println!("  T_mr      {:8.2}  passengers' mean radiant temperature", s.t_mr_c);
    println!();
    let f = &s.flows;
    println!("heat flows (W)");
    for (symbol, value, eq, what) in [
        ("Q_pass", f.q_pass_w, "1", "passengers' metabolic heat"),
        ("Q_h,rh", f.q_h_rh_w, "2", "panels → cabin air, convection"),
        ("Q_h,si", f.q_h_si_w, "3", "cabin air → inner shell, convection"),
        ("Q_h,so", f.q_h_so_w, "4", "outer shell → ambient, convection"),
        ("Q_k", f.q_k_w, "5", "conduction through the shell"),
        ("Q_door", f.q_door_w, "6", "open doors"),
        ("Q_sol,so", f.q_sol_so_w, "10", "sun on the outer shell"),
        ("Q_sol,cab", f.q_sol_cab_w, "11", "sun into the cabin air"),
        ("Q_sol,si", f.q_sol_si_w, "12", "sun on the inner shell"),
        ("Q_r,so", f.q_r_so_w, "13", "outer shell → ambient, radiation"),
        ("Q_r,rh", f.q_r_rh_w, "14", "panels → inner shell, radiation"),
        ("Q_hvac", s.q_hvac_w, "16", "HVAC heat (positive heats)"),
    ] {
        println!("  {symbol:<10}{value:10.1}  eq. {eq:<3} {what}");
    }
    println!(
        "  balance of eq. (16), rows cabin/panels/inner/outer: {:.1e} {:.1e} {:.1e} {:.1e} W",
        s.residuals_w[0], s.residuals_w[1], s.residuals_w[2], s.residuals_w[3]
    );
    println!();
    println!("electric power (W)");
    match s.cop {
        Some(cop) => println!("  P_hvac    {:10.1}  at COP {cop:.2}", s.p_hvac_w),
        None => println!("  P_hvac    {:10.1}", s.p_hvac_w),
    }
    println!("  P_rh      {:10.1}  radiant panels", s.p_rh_w);
    println!("  P_tot     {:10.1}  minimum total power", s.p_tot_w);
    println!();
    println!(
        "comfort         PMV {:+.3}, PPD {:.1} %, clothing {:.2} clo",
        s.pmv, s.ppd, s.clo
    );
}
