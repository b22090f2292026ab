//! Loading what a daemon config brings, all of it checked together so that
//! a start or a reload (SIGHUP) is all or nothing: the config file, the
//! table it names (its bytes and its data, see `Table::load`), the window
//! it serves, the CAN mapping through the DBC, the baseline it compares
//! with, and the depot planner's files. Used by `serve` and by `replay`.

use std::path::Path;
use std::sync::Arc;

use crate::bounded_io::{caps, read_text_capped};
use crate::daemon::can_mapping::{CanMapping, MappingError};
use crate::daemon::config::DaemonConfig;
use crate::daemon::depot::planner::DepotAssets;
use crate::daemon::error::DaemonError;
use crate::daemon::pipeline::baseline::LiveBaseline;
use crate::daemon::pipeline::humidity::HumidityShift;
use crate::table::Table;

/// A loaded configuration.
pub struct Loaded {
    pub cfg: Arc<DaemonConfig>,
    pub table: Arc<Table>,
    pub mapping: Arc<CanMapping>,
    /// The text of `zenoh.config_file`, if any (a reload compares it: the
    /// Zenoh session is configured at start only).
    pub zenoh_file: Option<String>,
    /// The baseline of `[baseline]`, on the table's model.
    pub baseline: Option<Arc<LiveBaseline>>,
    /// The planner's files of `[depot]`, when it is enabled.
    pub depot: Option<Arc<DepotAssets>>,
    /// The cabin-humidity correction on the table's model
    /// (`[feedback.humidity_correction]`), built here, off the loop.
    pub humidity: HumidityShift,
}

/// Load and check the daemon config at `path` with everything it names.
pub fn load_all(path: &Path) -> Result<Loaded, DaemonError> {
    let cfg = DaemonConfig::load(path)?;
    let config = || path.to_owned();
    let table = Table::load(&cfg.table).map_err(|source| DaemonError::Table {
        config: config(),
        source,
    })?;
    table.window_index(&cfg.window).map_err(|source| DaemonError::Window {
        config: config(),
        source,
    })?;
    let mapping = CanMapping::new(&cfg).map_err(|e| match e {
        MappingError::Dbc(source) => DaemonError::Dbc {
            config: config(),
            source,
        },
        MappingError::Signal(message) => DaemonError::Mapping {
            config: config(),
            message,
        },
    })?;
    let zenoh_file = match &cfg.zenoh.config_file {
        Some(f) => Some(
            read_text_capped(f, caps::CONFIG_BYTES, "Zenoh config").map_err(|source| DaemonError::ZenohFile {
                path: f.clone(),
                source,
            })?,
        ),
        None => None,
    };
    let baseline = match &cfg.baseline {
        Some(b) => Some(Arc::new(LiveBaseline::load(&b.file, &b.name, &table).map_err(
            |source| DaemonError::Baseline {
                config: config(),
                source,
            },
        )?)),
        None => None,
    };
    let depot = match cfg.depot.enabled {
        true => Some(Arc::new(DepotAssets::load(&cfg.depot).map_err(|message| {
            DaemonError::Depot {
                config: config(),
                message,
            }
        })?)),
        false => None,
    };
    let humidity = HumidityShift::for_table(&table, &cfg.feedback.humidity_correction);
    Ok(Loaded {
        depot,
        humidity,
        cfg: Arc::new(cfg),
        table: Arc::new(table),
        mapping: Arc::new(mapping),
        zenoh_file,
        baseline,
    })
}

impl Loaded {
    /// The restart-only keys that `new` changes against `self` (see
    /// `DaemonConfig::restart_only_changes`), the Zenoh file's contents
    /// included.
    pub fn restart_only_changes(&self, new: &Loaded) -> Vec<String> {
        let mut keys = self.cfg.restart_only_changes(&new.cfg);
        if self.zenoh_file != new.zenoh_file && !keys.iter().any(|k| k == "zenoh.config_file") {
            keys.push("zenoh.config_file (its contents)".into());
        }
        keys
    }
}
