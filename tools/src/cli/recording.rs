//! The Rerun recording of one filter run, as `lantern track --rerun` and `lantern eval --rerun`
//! drive it. Without the `rerun` cargo feature there is nothing to record with: asking for a
//! recording is refused with a clear error, and `Recorder` has no values (zero cost).

use std::path::Path;

use footslam::{Estimate, FilterConfig, FootSlam, InputError, NavShoeMessage, PriorMap, StartPose};
use sim::evaluate::GtpError;
use sim::walks::{GtpVisit, TrueWalk};

/// Options shared by the commands that record.
#[derive(clap::Args, Clone, Debug)]
pub struct RecordingArgs {
    /// In the Rerun recording, the particle cloud every K fused messages (1: every message).
    #[arg(long, default_value_t = 1, value_name = "K")]
    pub rerun_every: u64,
    /// In the Rerun recording, the best particle's learned hexagons every M fused messages.
    #[arg(long, default_value_t = 120, value_name = "M")]
    pub rerun_map_every: u64,
}

impl RecordingArgs {
    pub fn check(&self) -> anyhow::Result<()> {
        anyhow::ensure!(self.rerun_every >= 1, "--rerun-every must be at least 1");
        anyhow::ensure!(self.rerun_map_every >= 1, "--rerun-map-every must be at least 1");
        Ok(())
    }
}

/// What a run's recording starts with, besides the filter itself.
#[cfg_attr(not(feature = "rerun"), allow(dead_code))]
#[derive(Default)]
pub struct Static<'a> {
    pub plan: Option<&'a floorplan::FloorPlan>,
    pub prior: Option<&'a PriorMap>,
    pub walk: Option<&'a TrueWalk>,
    pub visits: &'a [GtpVisit],
}

#[cfg(feature = "rerun")]
pub struct Recorder(lantern_server::rerun::FilterRecorder);

#[cfg(not(feature = "rerun"))]
pub enum Recorder {}

/// A recorder writing to `path` when one is asked for.
#[cfg(feature = "rerun")]
pub fn open(
    path: Option<&Path>,
    args: &RecordingArgs,
    name: &str,
    slam: &FootSlam,
    start: &StartPose,
    config: &FilterConfig,
    known: Static,
) -> anyhow::Result<Option<Recorder>> {
    use super::truth;
    use lantern_server::rerun::{FilterRecorder, RecorderOptions, plan};
    args.check()?;
    let Some(path) = path else { return Ok(None) };
    let options = RecorderOptions {
        every: args.rerun_every,
        map_every: args.rerun_map_every,
    };
    let recorder = FilterRecorder::new(lantern_server::rerun::save(path, name)?, start, config, options);
    if let Some(p) = known.plan {
        plan::log(recorder.stream(), p)?;
    }
    if let Some(p) = known.prior {
        recorder.log_prior(p, slam)?;
    }
    if let Some(w) = known.walk {
        truth::log_walk(recorder.stream(), w)?;
    } else if !known.visits.is_empty() {
        truth::log_gtps(recorder.stream(), known.visits)?;
    }
    Ok(Some(Recorder(recorder)))
}

#[cfg(not(feature = "rerun"))]
pub fn open(
    path: Option<&Path>,
    args: &RecordingArgs,
    _name: &str,
    _slam: &FootSlam,
    _start: &StartPose,
    _config: &FilterConfig,
    _known: Static,
) -> anyhow::Result<Option<Recorder>> {
    args.check()?;
    anyhow::ensure!(
        path.is_none(),
        "--rerun needs a lantern built with the `rerun` feature (cargo build --release -p lantern --features rerun)"
    );
    Ok(None)
}

#[cfg(feature = "rerun")]
impl Recorder {
    pub fn message(
        &mut self,
        slam: &FootSlam,
        m: &NavShoeMessage,
        result: &Result<Estimate, InputError>,
    ) -> anyhow::Result<()> {
        self.0.message(slam, m, result)
    }

    /// Ends the recording: the paths, the errors at GTP visits (stamps: (seq, t) of the fused
    /// messages), everything written out.
    pub fn finish(self, slam: &FootSlam, errors: &[GtpError], stamps: &[(u64, f64)]) -> anyhow::Result<()> {
        let rec = self.0.finish(slam)?;
        super::truth::log_gtp_errors(&rec, errors, stamps)?;
        rec.flush_blocking()?;
        Ok(())
    }
}

#[cfg(not(feature = "rerun"))]
impl Recorder {
    pub fn message(
        &mut self,
        _: &FootSlam,
        _: &NavShoeMessage,
        _: &Result<Estimate, InputError>,
    ) -> anyhow::Result<()> {
        match *self {}
    }

    pub fn finish(self, _: &FootSlam, _: &[GtpError], _: &[(u64, f64)]) -> anyhow::Result<()> {
        match self {}
    }
}

/// A floor plan in Lantern GeoJSON, for drawing in a recording.
pub fn read_plan(path: &Path) -> anyhow::Result<floorplan::FloorPlan> {
    use anyhow::Context;
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    floorplan::FloorPlan::from_geojson_str(&text).map_err(|e| anyhow::anyhow!("floor plan {}: {e}", path.display()))
}

/// One of `lantern eval`'s filter runs, as named in its recording.
pub struct EvalRun<'a> {
    pub walk: &'a TrueWalk,
    pub sensor: &'a str,
    pub prior: &'a str,
    pub seed: u64,
}

impl EvalRun<'_> {
    /// The recording file's name in the `--rerun` folder: `WALK_sensorN_PRIOR.rrd`.
    pub fn file_name(&self) -> String {
        let sensor: String = self.sensor.chars().take_while(|c| c.is_ascii_digit()).collect();
        format!("{}_sensor{sensor}_{}.rrd", self.walk.name, self.prior)
    }

    /// A recorder for this run when `dir` is given and the run is one of the table's (seed 1; the
    /// convergence seeds are not recorded: they would multiply the size by the seed count). It
    /// starts with the simulated office's plan, the prior, the true path and the GTPs.
    pub fn open(
        &self,
        dir: Option<&Path>,
        args: &RecordingArgs,
        slam: &FootSlam,
        start: &StartPose,
        prior: Option<std::sync::Arc<PriorMap>>,
    ) -> anyhow::Result<Option<Recorder>> {
        let Some(dir) = dir.filter(|_| self.seed == 1) else {
            return open(None, args, "", slam, start, slam.config(), Static::default());
        };
        let plan = sim::building::office();
        let known = Static {
            plan: Some(&plan),
            prior: prior.as_deref(),
            walk: Some(self.walk),
            visits: &[],
        };
        let name = format!(
            "lantern eval {} walk, sensor {}, prior {}",
            self.walk.name, self.sensor, self.prior
        );
        open(
            Some(&dir.join(self.file_name())),
            args,
            &name,
            slam,
            start,
            slam.config(),
            known,
        )
    }
}
