//! The test cases: model inputs as the frames that carry them, sent
//! until the daemon publishes a setpoint that uses them, and the table's
//! own answer for the same inputs.

use super::*;

/// The model inputs one test case sends, as physical values.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Case {
    pub(crate) ambient_c: f64,
    pub(crate) intensity_pct: f64,
    pub(crate) sensor_max_mw_cm2: f64,
    pub(crate) passengers: f64,
}

/// Winter, little sun, few passengers: heating; summer, sunny and full:
/// cooling. Off the table's grid points on every axis; every value exact in
/// its signal's resolution.
pub(crate) const WINTER: Case = Case {
    ambient_c: -8.46875,
    intensity_pct: 12.4,
    sensor_max_mw_cm2: 100.0,
    passengers: 12.0,
};
pub(crate) const SUMMER: Case = Case {
    ambient_c: 31.59375,
    intensity_pct: 71.6,
    sensor_max_mw_cm2: 100.0,
    passengers: 87.0,
};

/// Frames for a test case, encoded through the DBC, and what the daemon
/// should make of them.
pub(crate) trait CaseFrames {
    fn frames(&self, c: &Case) -> [RawFrame; 4];
    fn inputs(&self, c: &Case) -> [f64; 4];
    fn bucket(&self, raw: &RawFrame) -> &'static str;
}

impl CaseFrames for Dbc {
    /// AMB, AMB2, DC1 (all doors closed) and PC for a case.
    fn frames(&self, c: &Case) -> [RawFrame; 4] {
        [
            self.frame("AMB", &[("AmbientAirTemp", c.ambient_c)]),
            self.frame(
                "AMB2",
                &[
                    ("SolarIntensity", c.intensity_pct),
                    ("SolarSensorMax", c.sensor_max_mw_cm2),
                ],
            ),
            self.frame("DC1", &[("PositionOfDoors", 2.0)]),
            self.frame("PC", &[("PassengerCountType", 0.0), ("PatronCount", c.passengers)]),
        ]
    }

    /// The conditioned inputs the daemon should use for a case, from the
    /// frames as decoded (τ = 0): ambient, GHI = intensity/100 · max · 10
    /// W/m² (1 mW/cm² = 10 W/m²), passengers, door-open fraction 0.
    fn inputs(&self, c: &Case) -> [f64; 4] {
        let fr = self.frames(c);
        let intensity = self.value(&fr[1], "AMB2", "SolarIntensity");
        let max_w_m2 = self.value(&fr[1], "AMB2", "SolarSensorMax") * 10.0;
        [
            self.value(&fr[0], "AMB", "AmbientAirTemp"),
            intensity / 100.0 * max_w_m2,
            self.value(&fr[3], "PC", "PatronCount"),
            0.0,
        ]
    }

    /// Which counter bucket the daemon should put a frame in, decoded as
    /// the daemon reads it (through socketcan and back).
    fn bucket(&self, raw: &RawFrame) -> &'static str {
        let received = RawFrame::from(CanFrame::try_from(*raw).unwrap());
        match self.0.decode(&received, |_, _| {}) {
            DecodeOutcome::Decoded { .. } => "frames_decoded",
            DecodeOutcome::UnknownId => "frames_unknown_id",
            DecodeOutcome::WrongDlc { .. } => "frames_bad_dlc",
            DecodeOutcome::ErrorFrame => "frames_error",
            DecodeOutcome::RemoteFrame => "frames_remote",
            DecodeOutcome::Invalid => "frames_unsupported",
        }
    }
}

pub(crate) const INPUT_KEYS: [&str; 4] = ["t_amb_c", "ghi_w_m2", "passengers", "door_open_frac"];

/// A setpoint computed from exactly these inputs, all fresh.
pub(crate) fn uses_inputs(v: &Value, want: &[f64; 4]) -> bool {
    v["status"] == "ok"
        && INPUT_KEYS
            .iter()
            .zip(want)
            .all(|(k, w)| v["inputs"][*k]["value"].as_f64().is_some_and(|x| (x - w).abs() < 1e-9))
}

/// Send a case's frames every 200 ms until the daemon publishes an ok
/// setpoint from exactly those inputs.
pub(crate) fn drive(d: &mut Daemon, bus: &mut Bus, rx: &mpsc::Receiver<Msg>, dbc: &Dbc, c: &Case) -> Value {
    let frames = dbc.frames(c);
    let want = dbc.inputs(c);
    let t0 = Instant::now();
    loop {
        for fr in &frames {
            bus.send(fr);
        }
        if let Some(v) = next_where(rx, Duration::from_millis(200), |v| uses_inputs(v, &want)) {
            return v;
        }
        d.assert_running();
        assert!(
            t0.elapsed() < SLOW,
            "no ok setpoint from the inputs {want:?} within {SLOW:?}\n{}",
            d.log()
        );
    }
}

/// `hvac-setpoint table query --json` (window B, as the daemon config).
pub(crate) fn table_query(inputs: &[f64; 4]) -> Value {
    let out = Command::new(BIN)
        .current_dir(ROOT)
        .args(["table", "query", "--json", "--window", "B", "--table"])
        .arg(format!("{ROOT}/lookup/default.table"))
        .arg(format!("--ambient={}", inputs[0]))
        .arg(format!("--ghi={}", inputs[1]))
        .arg(format!("--passengers={}", inputs[2]))
        .arg(format!("--door={}", inputs[3]))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "table query failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}
