//! Sensor and prior profiles: the filter defaults plus, per sensor grade and prior kind, the
//! three parameters the paper tunes (its Table 4): sigma_heading, sigma_scale and PMWF. The values
//! live in `config/filter.toml`; this is their typed form (parsing TOML is the caller's job).

use serde::{Deserialize, Serialize};

use crate::config::FilterConfig;

/// The parameters of one (sensor grade, prior kind) pair.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Profile {
    /// `mtw` or `mti600`.
    pub grade: String,
    /// `none`, `plan` (known floor plan), `scan` (building scan) or `learned` (an earlier walk).
    pub prior: String,
    pub sigma_heading: f64,
    pub sigma_scale: f64,
    /// Absent for `none`.
    #[serde(default)]
    pub pmwf: Option<f64>,
    /// The uninformed pseudo-count on a prism the prior knows (absent: the filter's).
    #[serde(default)]
    pub prior_alpha0: Option<f64>,
    /// The fixed-lag smoother's lag in kept poses (absent: the filter's).
    #[serde(default)]
    pub smoothing_lag: Option<u32>,
}

/// The whole filter configuration file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FilterFile {
    #[serde(default)]
    pub filter: FilterConfig,
    #[serde(default, rename = "profile")]
    pub profiles: Vec<Profile>,
}

impl Profile {
    /// Sets the tuned parameters of `config` to this profile's (PMWF, `prior_alpha0` and the
    /// smoothing lag only if it has them).
    pub fn apply_to(&self, config: &mut FilterConfig) {
        config.sigma_heading = self.sigma_heading;
        config.sigma_scale = self.sigma_scale;
        if let Some(pmwf) = self.pmwf {
            config.pmwf = pmwf;
        }
        if let Some(alpha0) = self.prior_alpha0 {
            config.prior_alpha0 = alpha0;
        }
        if let Some(lag) = self.smoothing_lag {
            config.smoothing_lag = lag;
        }
    }
}

impl FilterFile {
    /// The profile of a sensor grade and a prior kind.
    pub fn profile(&self, grade: &str, prior: &str) -> Result<&Profile, String> {
        self.profiles
            .iter()
            .find(|p| p.grade == grade && p.prior == prior)
            .ok_or_else(|| {
                let known: Vec<String> = self
                    .profiles
                    .iter()
                    .map(|p| format!("{}/{}", p.grade, p.prior))
                    .collect();
                format!(
                    "no profile for grade `{grade}` with prior `{prior}` (known: {})",
                    known.join(", ")
                )
            })
    }

    /// The filter configuration for a sensor grade and a prior kind.
    pub fn config_for(&self, grade: &str, prior: &str) -> Result<FilterConfig, String> {
        let mut config = self.filter.clone();
        self.profile(grade, prior)?.apply_to(&mut config);
        Ok(config)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn profile(prior: &str, smoothing_lag: Option<u32>) -> Profile {
        Profile {
            grade: "mtw".into(),
            prior: prior.into(),
            sigma_heading: 0.4,
            sigma_scale: 0.0,
            pmwf: None,
            prior_alpha0: None,
            smoothing_lag,
        }
    }

    /// A profile's optional keys replace the filter's only where it gives them.
    #[test]
    fn a_profile_sets_the_smoothing_lag_only_where_it_gives_one() {
        let file = FilterFile {
            filter: FilterConfig {
                smoothing_lag: 4,
                ..FilterConfig::default()
            },
            profiles: vec![profile("none", Some(32)), profile("plan", None)],
        };
        assert_eq!(file.config_for("mtw", "none").unwrap().smoothing_lag, 32);
        assert_eq!(file.config_for("mtw", "plan").unwrap().smoothing_lag, 4);
    }
}
