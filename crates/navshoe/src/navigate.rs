//! A whole recording through the navigator: find the first rest phase, level there, run.

use crate::config::Config;
use crate::navigator::{Navigation, Navigator};
use crate::sample::{Recording, Warning};
use crate::units::first_quiet_window;

/// Why a recording cannot be navigated.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum NavError {
    #[error("the recording has fewer than 2 samples")]
    TooShort,
    #[error(
        "the sensor never rests in {seconds:.1} s of samples: the attitude cannot be levelled (a rest of 0.25 s with a steady accelerometer is needed)"
    )]
    NeverRests { seconds: f64 },
}

/// Runs the navigator over a recording from its first rest phase to its end.
pub fn navigate(recording: &Recording, config: &Config) -> Result<Navigation, NavError> {
    let samples = &recording.samples;
    if samples.len() < 2 {
        return Err(NavError::TooShort);
    }
    let dt = recording.median_dt();
    let rest = first_quiet_window(samples, dt).ok_or(NavError::NeverRests {
        seconds: recording.duration(),
    })?;
    let mut navigator = Navigator::start(*config, &samples[rest.start..rest.end], dt);
    for s in &samples[rest.start..] {
        navigator.push(*s);
    }
    let mut navigation = navigator.finish();
    let mut warnings = recording.warnings.clone();
    if rest.start > 0 {
        warnings.push(Warning::SkippedBeforeRest {
            seconds: samples[rest.start].t - samples[0].t,
        });
    }
    warnings.append(&mut navigation.warnings);
    navigation.warnings = warnings;
    Ok(navigation)
}
