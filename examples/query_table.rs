//! Load the shipped setpoint table (`lookup/default.table`) and query it at
//! a few operating conditions, as the bus daemon does for every new input:
//! the cabin setpoints (heat below, cool above), the operating mode, the
//! electric power and the passengers' PMV, interpolated from the table's
//! grid in about a hundred nanoseconds per query.
//!
//! `Table::load` checks the file (checksum, layout, every value against
//! physics); `Table::default_window_index` picks the comfort window of EN
//! ISO 7730 category B (PMV −0.5…+0.5); `Table::query` interpolates. An
//! input outside the table's grid is clamped to it and flagged.
//!
//! ```text
//! cargo run --release --example query_table
//! cargo run --release --example query_table -- lookup/default.table -10,0,60,0.2 30,800,20,0.05
//! ```
//!
//! Arguments (each optional): a table file, then conditions as
//! `AMBIENT_C,GHI_W_M2,PASSENGERS,DOOR_OPEN_FRACTION`.

use hvac_setpoint::table::{Table, TableInputs};

/// A winter night, a mild morning, a summer afternoon, a crowded hot stop.
const CONDITIONS: [[f64; 4]; 4] = [
    [-10.0, 0.0, 40.0, 0.1],
    [5.0, 200.0, 30.0, 0.1],
    [25.0, 600.0, 20.0, 0.05],
    [32.0, 800.0, 70.0, 0.3],
];

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut path = concat!(env!("CARGO_MANIFEST_DIR"), "/lookup/default.table").to_owned();
    let mut conditions = Vec::new();
    for arg in std::env::args().skip(1) {
        if arg.contains(',') {
            let v: Vec<f64> = arg.split(',').map(str::parse).collect::<Result<_, _>>()?;
            let c: [f64; 4] = v
                .try_into()
                .map_err(|_| format!("{arg}: give AMBIENT_C,GHI_W_M2,PASSENGERS,DOOR_OPEN_FRACTION"))?;
            conditions.push(c);
        } else {
            path = arg;
        }
    }
    if conditions.is_empty() {
        conditions.extend(CONDITIONS);
    }

    let table = Table::load(&path)?;
    let window = table.default_window_index()?;
    let w = &table.header.windows[window];
    let axes: Vec<&str> = table.axes().map(|a| a.as_str()).collect();
    println!("table   {path}");
    println!(
        "        {} grid points over {}; window {} (PMV {:+} to {:+})",
        table.points(),
        axes.join(", "),
        w.name,
        w.pmv_min,
        w.pmv_max
    );
    println!();
    println!("    T∞ °C  GHI W/m²  passengers  doors |  mode     T_cab  heat<  cool> °C | P_tot W     PMV    PPD %");
    for [t_amb_c, ghi_w_m2, passengers, door_open_frac] in conditions {
        let sp = table.query(&TableInputs::new(t_amb_c, ghi_w_m2, passengers, door_open_frac), window);
        let clamped = if sp.outside.iter().any(|&o| o) {
            "  (clamped to the grid)"
        } else {
            ""
        };
        println!(
            "  {t_amb_c:7.1}  {ghi_w_m2:8.0}  {passengers:10.0}  {door_open_frac:5.2} |  {:<7} {:6.2} {:6.2} {:6.2}    | {:7.1}  {:+.3}  {:6.2}{clamped}",
            sp.mode.to_string(),
            sp.t_cab_c,
            sp.heating_setpoint_c,
            sp.cooling_setpoint_c,
            sp.p_tot_w,
            sp.pmv,
            sp.ppd
        );
    }
    Ok(())
}
