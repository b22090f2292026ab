//! The weather year's place and files, one set of flags for `study` and
//! `curve`: where the hours fall (latitude, longitude, the local civil
//! time's standard UTC offset and summer-time rule, each defaulting to the
//! weather file's header or the study file) and which study and bus files
//! the year's scenarios are built from; checked before any file is read.

use std::path::PathBuf;

use crate::study::StudyOptions;
use crate::study::config::DstRule;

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
    /// Study configuration file (service hours, passengers, doors).
    #[arg(long, default_value = crate::study::config::DEFAULT_STUDY_FILE)]
    pub study: PathBuf,
    /// Bus parameter file.
    #[arg(long, default_value = crate::physics::config::DEFAULT_BUS_FILE)]
    pub bus: PathBuf,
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

    /// The study options for the year of `weather_file` (the rest default).
    pub fn options(&self, weather_file: Option<PathBuf>) -> StudyOptions {
        StudyOptions {
            study_file: self.study.clone(),
            bus_file: self.bus.clone(),
            weather_file,
            lat_deg: self.lat,
            lon_deg: self.lon,
            utc_offset_h: self.utc_offset,
            dst: self.dst,
            ..StudyOptions::default()
        }
    }
}
