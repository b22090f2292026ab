//! The dynamic bus: one service day of 18 h at the controller's 1 s step
//! (64,800 steps: ROS2 step, the unit's PI, the PMV of the passengers
//! counted), doors opening 25 s at a stop every 2 min, passengers
//! changing every 10 min, the ambient temperature changing hourly as the
//! weather files give it; with a fixed setpoint and with the daemon's own
//! pipeline on the shipped table as the policy. Target: ≤ 20 ms a day.
//! Also a year of the bundled weather year's service days (365 days,
//! closed loop, one baseline curve; target ≤ 10 s) and a depot
//! preconditioning plan (departure in 2 h at 0 °C; target ≤ 1 s).
//! Run with `cargo bench --bench dynamic`.

use criterion::{Criterion, black_box, criterion_group, criterion_main};
use hvac_setpoint::baseline::BaselinesConfig;
use hvac_setpoint::closed_loop::daemon_policy::Daemon;
use hvac_setpoint::closed_loop::year::{YearPolicy, YearPolicyKind, run_year};
use hvac_setpoint::daemon::config::DaemonConfig;
use hvac_setpoint::dynamic::policy::{Fixed, Panels};
use hvac_setpoint::dynamic::precondition::{DepotConfig, Request, plan};
use hvac_setpoint::dynamic::run::{Conditions, DynamicBus, Moment, Policy, RunOptions, Start, simulate};
use hvac_setpoint::hvac::HvacSystem;
use hvac_setpoint::physics::model::{BusModel, Scenario};
use hvac_setpoint::solver::PmvWindow;
use hvac_setpoint::study::StudyOptions;
use hvac_setpoint::study::config::StudyConfig;
use hvac_setpoint::table::Table;

struct Route;

impl Conditions for Route {
    fn at(&mut self, t_s: f64) -> Result<Moment, String> {
        let open = (t_s % 120.0) < 25.0;
        Ok(Moment {
            outdoor: Default::default(),
            scenario: Scenario {
                // Hourly, as the weather files give it.
                t_amb_c: -5.0 + 8.0 * ((t_s / 3600.0).floor() / 18.0),
                dni_w_m2: 150.0,
                dhi_w_m2: 60.0,
                sun_altitude_deg: 20.0,
                passengers: 20.0 + ((t_s / 600.0).floor() % 5.0) * 8.0,
                door_open_frac: if open { 1.0 } else { 0.0 },
                zeta_sh: 0.5,
            },
            ghi_w_m2: 110.0,
        })
    }
}

fn day(bus: &DynamicBus, policy: &mut dyn Policy) -> f64 {
    simulate(
        bus,
        &mut Route,
        policy,
        Start::Soaked,
        RunOptions {
            duration_s: 18.0 * 3600.0,
            record_every: None,
            step_s: None,
            ..RunOptions::default()
        },
    )
    .unwrap()
    .summary
    .energy_kwh
}

fn benches(c: &mut Criterion) {
    let model = BusModel::bundled();
    let hvac = HvacSystem::from_bus(&model.config, model.config.hvac.heating);
    let bus = DynamicBus::new(&model, &hvac, PmvWindow::DEFAULT).unwrap();
    let mut g = c.benchmark_group("service_day_18h_1s");
    g.sample_size(10);
    g.bench_function("fixed_20c_panels_when_heating", |b| {
        b.iter(|| {
            let mut p = Fixed {
                t_cab_c: 20.0,
                panels: Panels::WhenHeating,
            };
            black_box(day(&bus, &mut p))
        })
    });
    g.bench_function("fixed_20c_panels_off", |b| {
        b.iter(|| {
            let mut p = Fixed {
                t_cab_c: 20.0,
                panels: Panels::Never,
            };
            black_box(day(&bus, &mut p))
        })
    });
    let cfg = DaemonConfig::load("config/daemon.toml").unwrap();
    let table = Table::load("lookup/default.table").unwrap();
    g.bench_function("daemon_pipeline", |b| {
        b.iter(|| {
            let mut p = Daemon::new(cfg.clone(), table.clone()).unwrap();
            black_box(day(&bus, &mut p))
        })
    });
    g.finish();

    let mut g = c.benchmark_group("dynamic_long");
    g.sample_size(10);
    let depot = DepotConfig::bundled();
    let req = Request {
        t_amb_c: 0.0,
        dni_w_m2: 0.0,
        dhi_w_m2: 0.0,
        sun_altitude_deg: 0.0,
        ghi_w_m2: 0.0,
        zeta_sh: 0.5,
        departure_in_min: 120.0,
        grid_kw: 20.0,
        service_heat_c: 21.0,
        service_cool_c: 27.0,
    };
    g.bench_function("precondition_plan_2h_0c", |b| {
        b.iter(|| black_box(plan(&bus, &depot, &req).unwrap().best.objective_kwh))
    });
    let study = StudyConfig::load("config/study.toml").unwrap();
    let opts = StudyOptions {
        study_file: "config/study.toml".into(),
        bus_file: "config/bus.toml".into(),
        ..Default::default()
    };
    let (set, _, _) = hvac_setpoint::study::scenarios(&opts, &study, &model).unwrap();
    let baselines = BaselinesConfig::load("config/baselines.toml").unwrap();
    let b0 = &baselines.baselines[0];
    let policies = [YearPolicy {
        name: b0.name.clone(),
        kind: YearPolicyKind::Curve {
            curve: b0.curve.clone(),
            panels: b0.radiant_panels.into(),
        },
    }];
    g.bench_function("year_of_service_days_one_baseline", |b| {
        b.iter(|| {
            black_box(
                run_year(&bus, &set.scenarios, &policies, None, 1).unwrap()[0]
                    .dynamic
                    .energy_kwh,
            )
        })
    });
    g.finish();
}

criterion_group!(dynamic_benches, benches);
criterion_main!(dynamic_benches);
