//! File descriptors: the daemon raises its soft `RLIMIT_NOFILE` to the
//! hard limit at start (the unit's `LimitNOFILE` sets both), and checks
//! that the limit covers what the configured connection limits can take
//! plus a reserve for its own needs (the CAN sockets, the files a reload
//! opens, the notify socket, the runtime's own), so that the network can
//! never take the descriptors a reload or a CAN reopen needs. A limit too
//! low for the configuration is logged with the number to set.

use tracing::{info, warn};

use crate::daemon::config::ZenohConfig;

/// Descriptors kept for the daemon's own needs: the tokio and Zenoh
/// runtimes' epoll and event descriptors (about 20), the CAN reader and
/// writer sockets, a reload's config, table and DBC files, the notify and
/// log descriptors, with room to spare.
pub const RESERVED_FDS: u64 = 64;

/// What the configured limits can take at most: Zenoh's pending
/// handshakes and its sessions' links, and per guarded listener its
/// waiting connections plus two descriptors per relayed one (the client's
/// and the loopback to Zenoh; Zenoh's end is one of its links).
pub fn needed(z: &ZenohConfig, guarded_listeners: usize) -> u64 {
    let zenoh = z.accept_pending + z.max_sessions * z.max_links;
    let guard = guarded_listeners as u64 * (z.guard.max_pending + 2 * z.guard.max_connections);
    RESERVED_FDS + zenoh + guard
}

/// Raise the soft limit to the hard one and check it against `needed`.
/// Returns the soft limit in force.
pub fn raise_and_check(needed: u64) -> u64 {
    let limit = match rlimit::increase_nofile_limit(u64::MAX) {
        Ok(n) => n,
        Err(e) => {
            warn!(error = %e, "cannot read or raise RLIMIT_NOFILE");
            return 0;
        }
    };
    if limit < needed {
        warn!(
            limit,
            needed,
            "RLIMIT_NOFILE is below what the [zenoh] connection limits can take plus the daemon's reserve: \
             raise LimitNOFILE (systemd) or lower zenoh.max_sessions / zenoh.guard.*"
        );
    } else {
        info!(limit, needed, "file descriptors");
    }
    limit
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::daemon::config::{DaemonConfig, edit_bundled};
    use std::path::Path;

    #[test]
    fn the_shipped_limits_fit_the_units_limit() {
        let cfg = DaemonConfig::from_toml_str(&edit_bundled(&[]), Path::new("daemon.toml")).unwrap();
        // Two guarded listeners, as a fleet config might have.
        let n = needed(&cfg.zenoh, 2);
        assert_eq!(n, 64 + 16 + 32 + 2 * (32 + 128));
        let unit = include_str!("../../../systemd/hvac-setpoint.service");
        let limit: u64 = unit
            .lines()
            .find_map(|l| l.strip_prefix("LimitNOFILE="))
            .expect("the unit sets LimitNOFILE")
            .trim()
            .parse()
            .unwrap();
        assert!(n <= limit, "{n} > LimitNOFILE={limit}");
    }
}
