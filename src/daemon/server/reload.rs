//! SIGHUP: the configuration, table and DBC read and checked again on a
//! blocking thread (a table takes tens of ms to load and check, more on a
//! slow CPU, and the publish deadline must not wait for it), then applied
//! as a whole or refused as a whole — also when it changes a key only a
//! restart can apply. SIGHUPs during a reload are coalesced into one more.

use tracing::{error, info};

use super::{Daemon, cm1_interval};
use crate::daemon::counters::Counters;
use crate::daemon::error::DaemonError;
use crate::daemon::load::{Loaded, load_all};

impl Daemon {
    /// SIGHUP: read and check everything on a blocking thread (one at a
    /// time; a SIGHUP meanwhile asks for one more after it).
    pub fn on_reload(&mut self) {
        if self.reloading.is_some() {
            self.reload_again = true;
            return;
        }
        let path = self.config_path.clone();
        self.reloading = Some(tokio::task::spawn_blocking(move || load_all(&path)));
    }

    /// A reload was read and checked: apply it all, or refuse it all.
    pub fn on_reload_loaded(&mut self, loaded: Result<Loaded, DaemonError>) {
        let result = loaded.and_then(|new| {
            let keys = self.loaded.restart_only_changes(&new);
            if !keys.is_empty() {
                return Err(DaemonError::RestartOnly {
                    config: self.config_path.clone(),
                    keys: keys.join(", "),
                });
            }
            self.pipeline
                .reload(new.cfg.clone(), new.table.clone())
                .map_err(|source| DaemonError::Window {
                    config: self.config_path.clone(),
                    source,
                })?;
            Ok(new)
        });
        match result {
            Ok(new) => {
                *self.mapping.write().unwrap_or_else(|p| p.into_inner()) = new.mapping.clone();
                self.pipeline.set_baseline(new.baseline.clone());
                self.pipeline.set_humidity_shift(new.humidity.clone());
                if let Some(depot) = &mut self.depot {
                    depot.reconfigure(&new.cfg.depot);
                }
                Counters::inc(&self.counters.reloads_ok);
                info!(identity = %new.table.identity, window = %new.cfg.window, "reloaded configuration and table");
                if new.cfg.output.cm1.period_ms != self.cm1_period_ms {
                    self.cm1_period_ms = new.cfg.output.cm1.period_ms;
                    self.cm1_timer = cm1_interval(self.cm1_period_ms);
                }
                self.loaded = new;
            }
            Err(e) => {
                Counters::inc(&self.counters.reloads_failed);
                error!(error = %e, "reload refused, the old configuration keeps serving (reloads_failed)");
            }
        }
        if std::mem::take(&mut self.reload_again) {
            self.on_reload();
        }
    }
}
