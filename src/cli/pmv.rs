//! `hvac-setpoint pmv`: the batch comfort calculator on stdin/stdout.

use crate::comfort::batch::run_pmv_batch;

pub fn run() -> anyhow::Result<()> {
    let summary = run_pmv_batch(std::io::stdin().lock(), std::io::stdout().lock())?;
    if summary.outside_iso_ranges > 0 {
        eprintln!(
            "hvac-setpoint: note: {} of {} rows lie outside the ranges of EN ISO 7730 Clause 4 (computed anyway)",
            summary.outside_iso_ranges, summary.rows
        );
    }
    Ok(())
}
