//! How much heat an HVAC unit can move at an ambient temperature: a rated
//! capacity times a fraction that depends on T∞ (piecewise linear between
//! the points of the unit's file, held at the end values beyond them), and
//! zero outside the unit's operating range (a heat pump's cut-out below
//! some ambient temperature, an AC's above). A unit without a rated
//! capacity is unlimited, as in the paper's model.

use serde::{Deserialize, Serialize};

/// A unit's capacity in one mode (heating or cooling).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Capacity {
    /// Rated capacity (W) at fraction 1; `None` is unlimited.
    #[serde(default)]
    pub q_rated_w: Option<f64>,
    /// [T∞ °C, fraction of q_rated_w] points, T∞ strictly increasing; an
    /// empty list is a fraction of 1 everywhere.
    #[serde(default)]
    pub fraction_by_t_amb_c: Vec<[f64; 2]>,
    /// The unit does not run below this ambient temperature (°C).
    #[serde(default)]
    pub t_amb_min_c: Option<f64>,
    /// The unit does not run above this ambient temperature (°C).
    #[serde(default)]
    pub t_amb_max_c: Option<f64>,
}

impl Capacity {
    /// No limit.
    pub const UNLIMITED: Capacity = Capacity {
        q_rated_w: None,
        fraction_by_t_amb_c: Vec::new(),
        t_amb_min_c: None,
        t_amb_max_c: None,
    };

    /// What is wrong, for the caller to name with the file and key.
    pub fn validate(&self) -> Result<(), String> {
        if let Some(q) = self.q_rated_w
            && !(q.is_finite() && q >= 0.0)
        {
            return Err(format!("q_rated_w = {q}: must be a finite power, 0 or more"));
        }
        for w in self.fraction_by_t_amb_c.windows(2) {
            if w[1][0].partial_cmp(&w[0][0]) != Some(std::cmp::Ordering::Greater) {
                return Err(format!(
                    "fraction_by_t_amb_c: the temperatures must increase ({} then {})",
                    w[0][0], w[1][0]
                ));
            }
        }
        for p in &self.fraction_by_t_amb_c {
            if !(p[0].is_finite() && p[1].is_finite() && p[1] >= 0.0) {
                return Err(format!(
                    "fraction_by_t_amb_c point {p:?}: needs a finite temperature and a fraction ≥ 0"
                ));
            }
        }
        if let (Some(lo), Some(hi)) = (self.t_amb_min_c, self.t_amb_max_c)
            && lo.partial_cmp(&hi) != Some(std::cmp::Ordering::Less)
        {
            return Err(format!("t_amb_min_c = {lo} must be below t_amb_max_c = {hi}"));
        }
        for v in [self.t_amb_min_c, self.t_amb_max_c].into_iter().flatten() {
            if !v.is_finite() {
                return Err(format!("operating limit {v} °C is not a finite temperature"));
            }
        }
        Ok(())
    }

    /// Whether the unit may run at `t_amb_c`.
    pub fn runs_at(&self, t_amb_c: f64) -> bool {
        self.t_amb_min_c.is_none_or(|lo| t_amb_c >= lo) && self.t_amb_max_c.is_none_or(|hi| t_amb_c <= hi)
    }

    /// The capacity fraction at `t_amb_c` (inside the operating range).
    pub fn fraction(&self, t_amb_c: f64) -> f64 {
        let t = &self.fraction_by_t_amb_c;
        if t.is_empty() {
            return 1.0;
        }
        let i = t.partition_point(|p| p[0] <= t_amb_c);
        if i == 0 {
            return t[0][1];
        }
        if i == t.len() {
            return t[t.len() - 1][1];
        }
        let (a, b) = (t[i - 1], t[i]);
        a[1] + (b[1] - a[1]) * (t_amb_c - a[0]) / (b[0] - a[0])
    }

    /// The most heat (W) the unit can move at `t_amb_c`: ∞ when unlimited,
    /// 0 outside its operating range.
    ///
    /// A 20 kW heat pump that gives 60 % of it at −20 °C and all of it from
    /// +7 °C, and cuts out below −25 °C:
    ///
    /// ```
    /// use hvac_setpoint::hvac::Capacity;
    ///
    /// let hp = Capacity {
    ///     q_rated_w: Some(20_000.0),
    ///     fraction_by_t_amb_c: vec![[-20.0, 0.6], [7.0, 1.0]],
    ///     t_amb_min_c: Some(-25.0),
    ///     t_amb_max_c: None,
    /// };
    /// assert_eq!(hp.validate(), Ok(()));
    /// assert_eq!(hp.max_w(10.0), 20_000.0);
    /// assert!((hp.max_w(-6.5) - 16_000.0).abs() < 1e-9); // halfway: 80 %
    /// assert_eq!(hp.max_w(-22.0), 12_000.0); // held at the end value
    /// assert_eq!(hp.max_w(-30.0), 0.0); // cut out
    /// assert_eq!(Capacity::UNLIMITED.max_w(-30.0), f64::INFINITY);
    /// ```
    pub fn max_w(&self, t_amb_c: f64) -> f64 {
        if !self.runs_at(t_amb_c) {
            return 0.0;
        }
        match self.q_rated_w {
            None => f64::INFINITY,
            Some(q) => q * self.fraction(t_amb_c),
        }
    }

    /// The same curve with another rated capacity (the sizing sweep).
    pub fn with_rated_w(&self, q_rated_w: f64) -> Capacity {
        Capacity {
            q_rated_w: Some(q_rated_w),
            ..self.clone()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hp() -> Capacity {
        Capacity {
            q_rated_w: Some(30_000.0),
            fraction_by_t_amb_c: vec![[-20.0, 0.5], [0.0, 1.0], [10.0, 1.2]],
            t_amb_min_c: Some(-25.0),
            t_amb_max_c: None,
        }
    }

    #[test]
    fn interpolates_holds_and_cuts_out() {
        let c = hp();
        assert_eq!(c.max_w(0.0), 30_000.0);
        assert_eq!(c.max_w(-10.0), 22_500.0);
        assert_eq!(c.max_w(30.0), 36_000.0);
        assert_eq!(c.max_w(-22.0), 15_000.0);
        assert_eq!(c.max_w(-25.5), 0.0);
        assert_eq!(Capacity::UNLIMITED.max_w(-60.0), f64::INFINITY);
        assert_eq!(c.with_rated_w(10_000.0).max_w(0.0), 10_000.0);
    }

    #[test]
    fn bad_curves_are_refused() {
        let mut c = hp();
        c.fraction_by_t_amb_c = vec![[0.0, 1.0], [0.0, 1.0]];
        assert!(c.validate().unwrap_err().contains("increase"));
        let mut c = hp();
        c.q_rated_w = Some(-1.0);
        assert!(c.validate().is_err());
        let mut c = hp();
        c.t_amb_max_c = Some(-30.0);
        assert!(c.validate().is_err());
        assert!(hp().validate().is_ok());
    }
}
