//! The ten-second summary of a setpoint timeline (`hvac-setpoint replay`):
//! how long the HVAC heated, cooled or idled and in which status, the range
//! of the setpoints, the energy the optimal setpoints drew against the
//! configured baseline, and how long each input was stale or stood in for
//! by its default. Each message's state holds until the next message,
//! except across a gap of the log ([`Digest::gap`]): a gap is not service
//! time, and the summary says how long the gaps were. The series it keeps
//! is what `day_plot` draws.

use std::io::Write;

use crate::daemon::status::EnergyTally;
use crate::solver::Mode;
use crate::wire::setpoint::{InputUsed, SetpointMessage, Status};

/// One message, as plotted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point {
    /// Seconds since the first message.
    pub t_s: f64,
    pub t_amb_c: Option<f64>,
    pub ghi_w_m2: Option<f64>,
    pub passengers: Option<f64>,
    pub door_open_frac: Option<f64>,
    pub heating_setpoint_c: f64,
    pub cooling_setpoint_c: f64,
    pub t_cab_c: Option<f64>,
    pub p_tot_w: Option<f64>,
    pub p_baseline_w: Option<f64>,
}

/// The summary, built message by message.
#[derive(Debug, Clone, Default)]
pub struct Digest {
    t0_unix_s: Option<f64>,
    last: Option<SetpointMessage>,
    /// Seconds heating, cooling, passive, and without a mode (fallback).
    pub mode_s: [f64; 4],
    /// Seconds ok, degraded, fallback.
    pub status_s: [f64; 3],
    /// Seconds each input (ambient, irradiance, passengers, doors) was
    /// stale, and stood in for by its default.
    pub stale_s: [f64; 4],
    pub defaulted_s: [f64; 4],
    pub heating_range_c: Option<(f64, f64)>,
    pub cooling_range_c: Option<(f64, f64)>,
    pub energy: EnergyTally,
    pub baseline: Option<String>,
    pub messages: u64,
    pub series: Vec<Point>,
    /// Seconds of gaps in the log (not service time, in no other figure).
    pub gap_s: f64,
    /// Gap time not yet taken out of a hold (the gap lies before the next
    /// message).
    gap_pending_s: f64,
}

fn widen(r: &mut Option<(f64, f64)>, v: f64) {
    if v.is_finite() {
        *r = Some(r.map_or((v, v), |(lo, hi)| (lo.min(v), hi.max(v))));
    }
}

impl Digest {
    /// Add the next message of the timeline.
    pub fn add(&mut self, m: &SetpointMessage) {
        if m.status == Status::Stopped {
            return;
        }
        let t0 = *self.t0_unix_s.get_or_insert(m.time_unix_s);
        if let Some(prev) = self.last.take() {
            let dt_s = m.time_unix_s - prev.time_unix_s;
            // The gap lies between these two messages: not service time.
            let gap_s = self.gap_pending_s.clamp(0.0, dt_s.max(0.0));
            self.hold(&prev, dt_s - gap_s);
        }
        self.gap_pending_s = 0.0;
        self.messages += 1;
        widen(&mut self.heating_range_c, m.heating_setpoint_c);
        widen(&mut self.cooling_range_c, m.cooling_setpoint_c);
        if self.baseline.is_none() {
            self.baseline = m.baseline.clone();
        }
        let i = &m.inputs;
        self.series.push(Point {
            t_s: m.time_unix_s - t0,
            t_amb_c: i.t_amb_c.value,
            ghi_w_m2: i.ghi_w_m2.value,
            passengers: i.passengers.value,
            door_open_frac: i.door_open_frac.value,
            heating_setpoint_c: m.heating_setpoint_c,
            cooling_setpoint_c: m.cooling_setpoint_c,
            t_cab_c: m.t_cab_c,
            p_tot_w: m.p_tot_w,
            p_baseline_w: m.p_baseline_w,
        });
        self.last = Some(m.clone());
    }

    /// A gap of `gap_s` in the log before the next message (as replay
    /// reports it): left out of the time the state before it holds.
    pub fn gap(&mut self, gap_s: f64) {
        if gap_s.is_finite() && gap_s > 0.0 {
            self.gap_s += gap_s;
            self.gap_pending_s += gap_s;
        }
    }

    /// Account `dt_s` of `m`'s state.
    fn hold(&mut self, m: &SetpointMessage, dt_s: f64) {
        if !(dt_s > 0.0 && dt_s.is_finite()) {
            return;
        }
        let mode = match m.mode {
            Some(Mode::Heating) => 0,
            Some(Mode::Cooling) => 1,
            Some(Mode::Passive) => 2,
            None => 3,
        };
        self.mode_s[mode] += dt_s;
        match m.status {
            Status::Ok => self.status_s[0] += dt_s,
            Status::Degraded => self.status_s[1] += dt_s,
            Status::Fallback | Status::Stopped => self.status_s[2] += dt_s,
        }
        let i = &m.inputs;
        let inputs: [&InputUsed; 4] = [&i.t_amb_c, &i.ghi_w_m2, &i.passengers, &i.door_open_frac];
        for (k, u) in inputs.into_iter().enumerate() {
            if u.stale {
                self.stale_s[k] += dt_s;
            }
            if u.defaulted {
                self.defaulted_s[k] += dt_s;
            }
        }
        self.energy.add(dt_s, m.p_tot_w, m.p_baseline_w);
    }

    /// Seconds the timeline covers (first to last message).
    pub fn span_s(&self) -> f64 {
        self.status_s.iter().sum()
    }

    /// The summary as text.
    pub fn write_text(&self, w: &mut impl Write) -> std::io::Result<()> {
        let span = self.span_s();
        let h = |s: f64| s / 3600.0;
        let pct = |s: f64| if span > 0.0 { 100.0 * s / span } else { 0.0 };
        if self.gap_s > 0.0 {
            writeln!(
                w,
                "summary: {:.2} h of setpoints ({} messages); {} of gaps in the log, not counted",
                h(span),
                self.messages,
                duration(self.gap_s)
            )?;
        } else {
            writeln!(w, "summary: {:.2} h of setpoints ({} messages)", h(span), self.messages)?;
        }
        writeln!(
            w,
            "  mode      heating {:.2} h ({:.0} %), cooling {:.2} h ({:.0} %), passive {:.2} h ({:.0} %), none (fallback) {:.2} h",
            h(self.mode_s[0]),
            pct(self.mode_s[0]),
            h(self.mode_s[1]),
            pct(self.mode_s[1]),
            h(self.mode_s[2]),
            pct(self.mode_s[2]),
            h(self.mode_s[3])
        )?;
        writeln!(
            w,
            "  status    ok {:.0} %, degraded {:.0} %, fallback {:.0} %",
            pct(self.status_s[0]),
            pct(self.status_s[1]),
            pct(self.status_s[2])
        )?;
        let range = |r: Option<(f64, f64)>| r.map_or("-".to_string(), |(a, b)| format!("{a:.1} … {b:.1} °C"));
        writeln!(
            w,
            "  setpoints heat below {}, cool above {}",
            range(self.heating_range_c),
            range(self.cooling_range_c)
        )?;
        let e = &self.energy;
        match (&self.baseline, e.saving_pct()) {
            (Some(name), Some(saving)) => writeln!(
                w,
                "  energy    {:.2} kWh with these setpoints, {:.2} kWh with the baseline \"{name}\": {saving:.1} % less (over {:.2} h)",
                e.e_optimal_wh / 1000.0,
                e.e_baseline_wh / 1000.0,
                h(e.covered_s)
            )?,
            (Some(name), None) => writeln!(
                w,
                "  energy    no interval with both powers known (baseline \"{name}\")"
            )?,
            (None, _) => writeln!(
                w,
                "  energy    no baseline configured ([baseline] in the daemon config)"
            )?,
        }
        let names = ["ambient", "irradiance", "passengers", "doors"];
        let notes: Vec<String> = names
            .iter()
            .enumerate()
            .filter(|(k, _)| self.stale_s[*k] > 0.0)
            .map(|(k, n)| {
                let share = pct(self.stale_s[k]);
                let share = match share {
                    s if s < 0.1 => "< 0.1".to_string(),
                    s if s < 1.0 => format!("{s:.1}"),
                    s => format!("{s:.0}"),
                };
                if self.defaulted_s[k] > 0.0 {
                    format!("{n} stale {share} % (its default used)")
                } else {
                    format!("{n} stale {share} %")
                }
            })
            .collect();
        if notes.is_empty() {
            writeln!(w, "  inputs    all fresh throughout")?;
        } else {
            writeln!(w, "  inputs    {}", notes.join(", "))?;
        }
        Ok(())
    }
}

/// A duration for people: seconds, hours, or days beyond a year.
fn duration(s: f64) -> String {
    if s < 3600.0 {
        format!("{s:.0} s")
    } else if s < 365.0 * 86_400.0 {
        format!("{:.2} h", s / 3600.0)
    } else {
        format!("{:.3e} days", s / 86_400.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::daemon::counters::Counters;
    use crate::daemon::event::{InputId, Reading};
    use crate::daemon::pipeline::Pipeline;
    use crate::table::Table;
    use std::sync::Arc;

    #[test]
    fn hours_energy_and_ranges_add_up() {
        let text = crate::daemon::config::edit_bundled(&[("tau_s = 60.0", "tau_s = 0.0")]);
        let cfg =
            crate::daemon::config::DaemonConfig::from_toml_str(&text, std::path::Path::new("daemon.toml")).unwrap();
        let table = Table::load(concat!(env!("CARGO_MANIFEST_DIR"), "/lookup/default.table")).unwrap();
        let mut p = Pipeline::new(Arc::new(cfg), Arc::new(table), Arc::new(Counters::default()), 0.0).unwrap();
        let mut d = Digest::default();
        // 100 s of a cold morning, a message every second.
        for t in 0..=100 {
            let t = t as f64;
            p.on_reading(t, InputId::Ambient, Reading::Value(-5.0));
            p.on_reading(
                t,
                InputId::Passengers(crate::daemon::event::PassengerCount::OnBoard),
                Reading::Value(30.0),
            );
            p.on_reading(t, InputId::Doors, Reading::Value(2.0));
            if let Some(m) = p.poll(t, 1.7e9 + t) {
                d.add(&m);
            }
        }
        assert!(d.messages >= 100);
        assert!((d.span_s() - 100.0).abs() < 1e-9, "{}", d.span_s());
        assert!((d.mode_s[0] - 100.0).abs() < 1e-9, "all heating: {:?}", d.mode_s);
        // The irradiance is stale all along (no sensor): its default used.
        assert!((d.defaulted_s[1] - 100.0).abs() < 1e-9);
        assert_eq!(d.energy.e_baseline_wh, 0.0, "no baseline set");
        let (lo, hi) = d.heating_range_c.unwrap();
        assert!(lo <= hi && lo > 15.0 && hi < 25.0);
        let mut text = Vec::new();
        d.write_text(&mut text).unwrap();
        let text = String::from_utf8(text).unwrap();
        assert!(
            text.contains("heating 0.03 h (100 %)") && text.contains("irradiance stale 100 % (its default used)"),
            "{text}"
        );
    }
}
