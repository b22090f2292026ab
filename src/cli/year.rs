//! The weather year's place and files, one set of flags for `study` and
//! `curve`: where the hours fall (latitude, longitude, the local civil
//! time's standard UTC offset and summer-time rule, each defaulting to the
//! weather file's header or the study file) and which study and bus files
//! the year's scenarios are built from; checked before any file is read.

use std::path::{Path, PathBuf};

use crate::defaults::Found;
use crate::study::StudyOptions;
use crate::study::config::{DstRule, StudyConfig};

#[derive(Debug, clap::Args)]
pub struct YearArgs {
    /// Latitude (degrees north); default: the weather file's header, or the
    /// study file's location.
    #[arg(long, allow_hyphen_values = true)]
    pub lat: Option<f64>,
    /// Longitude (degrees east); default as for --lat.
    #[arg(long, allow_hyphen_values = true)]
    pub lon: Option<f64>,
    /// Standard-time UTC offset of the local civil time (hours), for the
    /// service hours and day types; default: the weather file's own time
    /// zone (TMY2, TMY3, EPW), else the study file's.
    #[arg(long, allow_hyphen_values = true)]
    pub utc_offset: Option<f64>,
    /// Summer-time rule of the local civil time; default: none for a
    /// weather file with its own time zone, else the study file's.
    #[arg(long, value_enum)]
    pub dst: Option<DstRule>,
    /// Study configuration file: service hours, passengers, doors (default:
    /// the first of config/study.toml, /etc/hvac-setpoint/study.toml, the
    /// built-in copy).
    #[arg(long)]
    pub study: Option<PathBuf>,
    /// Bus parameter file (default: the first of config/bus.toml,
    /// /etc/hvac-setpoint/bus.toml, the built-in copy).
    #[arg(long)]
    pub bus: Option<PathBuf>,
    /// Use a weather file that is not a whole year as it is. Without it, a
    /// file of other than 8,760 hourly rows (8,784 with a 29 February) is
    /// refused: a half year would be reported as the year.
    #[arg(long)]
    pub partial_year: bool,
}

impl YearArgs {
    /// Refuse a place or offset that is not one, naming the flag.
    pub fn check(&self) -> anyhow::Result<()> {
        if let Some(lat) = self.lat
            && !(-90.0..=90.0).contains(&lat)
        {
            anyhow::bail!("--lat {lat} is outside −90…90°");
        }
        if let Some(lon) = self.lon
            && !(-180.0..=180.0).contains(&lon)
        {
            anyhow::bail!("--lon {lon} is outside −180…180° (east positive)");
        }
        if let Some(h) = self.utc_offset
            && !(-12.0..=14.0).contains(&h)
        {
            anyhow::bail!("--utc-offset {h} is not a UTC offset in hours (−12…14)");
        }
        Ok(())
    }

    /// Whether any of --lat, --lon, --utc-offset, --dst was given.
    pub fn sets_the_place(&self) -> bool {
        self.lat.is_some() || self.lon.is_some() || self.utc_offset.is_some() || self.dst.is_some()
    }

    /// The study file by the lookup order ([`crate::defaults`]).
    pub fn study_file(&self) -> Found {
        crate::defaults::find("study.toml", self.study.as_deref(), "--study")
    }

    /// The bus file by the lookup order.
    pub fn bus_file(&self) -> Found {
        crate::defaults::find("bus.toml", self.bus.as_deref(), "--bus")
    }

    /// The study options for the year of `weather_file` (the rest default).
    pub fn options(&self, weather_file: Option<PathBuf>) -> StudyOptions {
        StudyOptions {
            study_file: self.study_file().path,
            bus_file: self.bus_file().path,
            weather_file,
            lat_deg: self.lat,
            lon_deg: self.lon,
            utc_offset_h: self.utc_offset,
            dst: self.dst,
            partial_year: self.partial_year,
            ..StudyOptions::default()
        }
    }
}

/// Without --weather, the study file's weather file must be there: it is
/// not built in, and a relative one is relative to the working folder.
pub fn check_weather_file(study: &StudyConfig, study_file: &Found, weather: Option<&Path>) -> anyhow::Result<()> {
    let w = &study.location.weather_file;
    if weather.is_none() && std::fs::symlink_metadata(w).is_err() {
        anyhow::bail!(
            "the study file {} names the weather file {}{}, which is not there: pass --weather FILE (PVGIS CSV, \
             TMY3, TMY2 or EPW), or run from the folder it is relative to (the repository's, for the shipped one)",
            study_file.path.display(),
            w.display(),
            if w.is_relative() {
                " (relative to the working folder)"
            } else {
                ""
            }
        );
    }
    Ok(())
}
