//! The baseline controller (a setpoint curve held by heating or cooling)
//! against direct solves at the same cabin temperature, with and without
//! the panels.

use super::*;

#[test]
fn fixed_22_reproduces_direct_solves_at_22() {
    let r = quick();
    let b = savings(r);
    let bi = b.baselines.iter().position(|x| x.name == "fixed 22 °C").unwrap();
    let (hp, ptc) = (&r.concepts[1], &r.concepts[0]);
    assert!(hp.family == Family::HpAc && ptc.family == Family::PtcAc);
    let (fhp, fptc) = (family_index(b, Family::HpAc), family_index(b, Family::PtcAc));
    let (mut heating, mut cooling) = (0, 0);
    for (k, s) in r.set.scenarios.iter().enumerate() {
        let h = b.hours[k].baselines[bi][fhp].expect("solved");
        let p = b.hours[k].baselines[bi][fptc].expect("solved");
        // The same balance at T_cab = 22 °C, solved directly.
        let direct = solver::state_at_t_cab(&hp.model, &s.scenario, 22.0, false).unwrap();
        assert!((h.t_cab_c - 22.0).abs() < 1e-9, "{}", h.t_cab_c);
        assert!((h.p_tot_w - direct.p_tot_w).abs() <= 1e-9 * direct.p_tot_w.max(1.0));
        assert!((h.pmv - direct.pmv).abs() < 1e-12 && (h.ppd - direct.ppd).abs() < 1e-9);
        let direct_ptc = solver::state_at_t_cab(&ptc.model, &s.scenario, 22.0, false).unwrap();
        assert!((p.p_tot_w - direct_ptc.p_tot_w).abs() <= 1e-9 * direct_ptc.p_tot_w.max(1.0));
        match direct.mode {
            Mode::Heating => heating += 1,
            Mode::Cooling => cooling += 1,
            Mode::Passive => {}
        }
        // An independent path every 10th hour: the optimisation solver
        // (COBYLA over the coupled Newton balance) asked for exactly the
        // baseline's PMV must land at 22 °C with the same power.
        if k % 10 == 0 {
            let w = PmvWindow::new(h.pmv, h.pmv).unwrap();
            let o = solver::solve(
                &hp.model,
                &s.scenario,
                w,
                SolveOptions {
                    method: Method::Optimize,
                    radiant: RadiantChoice::Off,
                },
            )
            .unwrap()
            .best;
            assert!((o.t_cab_c - 22.0).abs() <= 0.01, "scenario {k}: T_cab {}", o.t_cab_c);
            assert!(
                (o.p_tot_w - h.p_tot_w).abs() <= (1e-3 * h.p_tot_w).max(1.0),
                "scenario {k}: {} vs {}",
                o.p_tot_w,
                h.p_tot_w
            );
        }
    }
    assert!(
        heating > 50 && cooling > 20,
        "{heating} heating, {cooling} cooling hours"
    );

    // `solve --t-cab 22` prints the same state for a scenario of the set.
    let s = &r.set.scenarios[40].scenario;
    let out = bin()
        .args(["solve", "--json", "--hvac", "hp", "--t-cab", "22"])
        .args(["--ambient", &s.t_amb_c.to_string(), "--dni", &s.dni_w_m2.to_string()])
        .args(["--dhi", &s.dhi_w_m2.to_string()])
        .arg(format!("--sun-altitude={}", s.sun_altitude_deg))
        .args([
            "--passengers",
            &s.passengers.to_string(),
            "--door",
            &s.door_open_frac.to_string(),
        ])
        .args(["--shade", &s.zeta_sh.to_string()])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let h = b.hours[40].baselines[bi][fhp].unwrap();
    assert!((j["t_cab_c"].as_f64().unwrap() - 22.0).abs() < 1e-9);
    assert!((j["p_tot_w"].as_f64().unwrap() - h.p_tot_w).abs() <= 1e-9 * h.p_tot_w.max(1.0));
    assert!((j["pmv"].as_f64().unwrap() - h.pmv).abs() < 1e-12);
    assert_eq!(j["held_t_cab_c"].as_f64(), Some(22.0));
}

#[test]
fn a_baseline_may_run_the_panels_while_heating() {
    // The same curve with the panels off and "when_heating": on the +RH
    // concepts the panels run in heating hours (the HVAC makes up the
    // rest, the air held at the same setpoint, so the mean radiant
    // temperature and the PMV rise); the concepts without panels do not
    // change.
    let d = scratch("panels");
    let file = d.join("panels.toml");
    let entry = |name: &str, panels: &str| {
        format!(
            "[[baseline]]\nname = \"{name}\"\nsource = \"test: the fixed 22 °C curve\"\n\
             radiant_panels = \"{panels}\"\ncurve = [[0.0, 22.0, 22.0]]\n"
        )
    };
    std::fs::write(
        &file,
        format!(
            "[comparison]\ntable = \"lookup/default.table\"\nwindow = \"B\"\n{}{}",
            entry("off", "off"),
            entry("panels", "when_heating")
        ),
    )
    .unwrap();
    std::env::set_current_dir(root()).unwrap();
    let r = study::run(&StudyOptions {
        baselines_file: Some(file),
        ..options(true)
    })
    .unwrap();
    let b = savings(&r);
    // The same state up to the PMV iteration's last bits (its warm start
    // depends on what the solver evaluated before).
    let same = |x: &Hour, y: &Hour| {
        x.mode == y.mode
            && x.rh_on == y.rh_on
            && (x.p_tot_w - y.p_tot_w).abs() <= 1e-9 * x.p_tot_w.max(1.0)
            && (x.pmv - y.pmv).abs() < 1e-9
    };
    let (mut on, mut heating) = (0, 0);
    for f in Family::ALL {
        let fi = family_index(b, f);
        for h in &b.hours {
            let (off, pan) = (h.baselines[0][fi].unwrap(), h.baselines[1][fi].unwrap());
            assert!((off.t_cab_c - pan.t_cab_c).abs() < 1e-9);
            if !b.families[fi].radiant || off.mode != Mode::Heating {
                assert!(same(&off, &pan), "{}: {off:?} vs {pan:?}", f.label());
                continue;
            }
            heating += 1;
            if pan.rh_on {
                on += 1;
                assert!(pan.pmv > off.pmv, "{}: PMV {} vs {}", f.label(), pan.pmv, off.pmv);
                assert!(pan.q_hvac_w < off.q_hvac_w && pan.q_hvac_w >= 0.0);
            } else {
                assert!(same(&off, &pan), "{}: {off:?} vs {pan:?}", f.label());
            }
        }
    }
    assert!(on > heating / 2, "panels on in {on} of {heating} heating hours");
}
