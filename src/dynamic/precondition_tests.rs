//! The preconditioning plan: a local optimum (no neighbour that starts
//! longer or shorter, or holds a warmer or cooler setpoint, reaches the
//! same departure comfort for less), within the charger's limit; and the
//! errors for requests that cannot be planned.

use std::path::Path;

use super::*;
use crate::hvac::HvacSystem;
use crate::physics::model::BusModel;
use crate::solver::PmvWindow;

fn request(t_amb_c: f64, departure_in_min: f64, grid_kw: f64) -> Request {
    Request {
        t_amb_c,
        dni_w_m2: 0.0,
        dhi_w_m2: 0.0,
        sun_altitude_deg: 0.0,
        ghi_w_m2: 0.0,
        zeta_sh: 0.5,
        departure_in_min,
        grid_kw,
        service_heat_c: 21.0,
        service_cool_c: 27.0,
    }
}

fn with_bus<T>(f: impl FnOnce(&DynamicBus) -> T) -> T {
    let model = BusModel::bundled();
    let hvac = HvacSystem::from_bus(&model.config, model.config.hvac.heating);
    let bus = DynamicBus::new(&model, &hvac, PmvWindow::DEFAULT).unwrap();
    f(&bus)
}

#[test]
fn no_neighbour_of_the_plan_reaches_departure_comfort_for_less() {
    with_bus(|bus| {
        let cfg = DepotConfig::bundled();
        let req = request(0.0, 180.0, 20.0);
        let p = plan(bus, &cfg, &req).unwrap();
        let b = p.best;
        assert!(b.in_window, "{b:?}");
        assert!(b.battery_kwh_saved > 0.0, "{p:?}");
        assert!(b.start_before_departure_min < 180.0, "{b:?}");
        let (m, t) = (b.start_before_departure_min as usize, b.setpoint_c.unwrap());
        let step = cfg.search.setpoint_step_k;
        let mut neighbours = Vec::new();
        for dm in [-15i64, -5, -1, 1, 5, 15] {
            let mm = m as i64 + dm;
            if (0..=180).contains(&mm) {
                neighbours.push((mm as usize, t));
            }
        }
        for dt in [-step, -0.5 * step, 0.5 * step, step] {
            neighbours.push((m, t + dt));
            neighbours.push(((m + 15).min(180), t + dt));
        }
        for (mm, tt) in neighbours {
            let o = evaluate(bus, &cfg, &req, mm, Some(tt)).unwrap();
            assert!(o.peak_grid_w <= 20_000.0 + 1e-6, "{o:?}");
            if o.in_window {
                assert!(
                    o.objective_kwh >= b.objective_kwh - 1e-9,
                    "start {mm} min at {tt:.1} °C: J {:.4} < the plan's {:.4} kWh ({o:?})",
                    o.objective_kwh,
                    b.objective_kwh
                );
            }
        }
    });
}

#[test]
fn the_charger_s_limit_holds_for_the_plan_and_the_practice() {
    with_bus(|bus| {
        let cfg = DepotConfig::bundled();
        let strong = plan(bus, &cfg, &request(-5.0, 240.0, 20.0)).unwrap();
        let weak = plan(bus, &cfg, &request(-5.0, 240.0, 4.0)).unwrap();
        for o in [
            Some(&weak.best),
            weak.practice_fixed_power.as_ref(),
            weak.practice_setpoint_hour.as_ref(),
        ]
        .into_iter()
        .flatten()
        {
            assert!(o.peak_grid_w <= 4_000.0 + 1e-6, "{o:?}");
        }
        // The weak charger binds: it must start earlier, or cannot reach
        // the window at all.
        assert!(strong.best.peak_grid_w > 4_000.0, "{strong:?}");
        assert!(
            !weak.best.in_window || weak.best.start_before_departure_min > strong.best.start_before_departure_min,
            "weak {:?} strong {:?}",
            weak.best,
            strong.best
        );
    });
}

#[test]
fn a_departure_in_the_past_or_no_charger_is_refused() {
    with_bus(|bus| {
        let cfg = DepotConfig::bundled();
        assert_eq!(
            plan(bus, &cfg, &request(0.0, -5.0, 20.0)).unwrap_err(),
            PreconditionError::Departure(-5.0)
        );
        assert_eq!(
            plan(bus, &cfg, &request(0.0, 60.0, 0.0)).unwrap_err(),
            PreconditionError::Grid(0.0)
        );
    });
}

#[test]
fn a_bad_depot_file_names_the_key() {
    let text = include_str!("../../config/depot.toml").replace("block_h = 4.0", "block_h = 0.0");
    let e = DepotConfig::from_toml_str(&text, Path::new("d.toml")).unwrap_err();
    assert!(e.to_string().contains("service.block_h"), "{e}");
    let text = include_str!("../../config/depot.toml").replace("weight = 0.1", "weight = 0.1\nprice = 3");
    let e = DepotConfig::from_toml_str(&text, Path::new("d.toml")).unwrap_err();
    assert!(e.to_string().contains("price"), "{e}");
}
