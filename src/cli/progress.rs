//! Every progress bar of the command line, on stderr: the bed's settling and the landing
//! (`Bars`), the triaxial phases (`TriaxialBars`), and plain counters (`bar`).

use indicatif::{ProgressBar, ProgressStyle};

use lunar_dust::predict::Progress;
use lunar_dust::scenario::bed::BedProgress;
use lunar_dust::scenario::triaxial::TriaxialProgress;

/// A bar of `len` steps labelled `msg`.
pub fn bar(len: u64, msg: &str) -> ProgressBar {
    let b = ProgressBar::new(len);
    b.set_style(
        ProgressStyle::with_template(
            "{msg:>24} [{bar:40}] {percent:>3}% {elapsed_precise} {wide_msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    b.set_message(msg.to_string());
    b
}

/// Progress bars for bed building and the landing.
pub struct Bars {
    bed: Option<ProgressBar>,
    landing: Option<ProgressBar>,
    quiet: bool,
}

impl Bars {
    /// Bars that draw nothing when `quiet`.
    pub fn new(quiet: bool) -> Self {
        Bars {
            bed: None,
            landing: None,
            quiet,
        }
    }

    /// Shows one progress report of a prediction.
    pub fn update(&mut self, p: Progress) {
        if self.quiet {
            return;
        }
        match p {
            Progress::Bed(BedProgress::Cached(path)) => {
                eprintln!("using the settled bed cached at {}", path.display());
            }
            Progress::Bed(BedProgress::Building { grains, spheres }) => {
                eprintln!(
                    "building the settled bed ({grains} grains, {spheres} spheres): done once per configuration, then cached"
                );
                self.bed = Some(bar(1000, "settling bed"));
            }
            Progress::Bed(BedProgress::Settling {
                time_s,
                over_threshold,
                max_time_s,
                awake,
            }) => {
                if let Some(b) = &self.bed {
                    b.set_position((1000.0 * time_s / max_time_s) as u64);
                    b.set_message(format!("settling bed t={time_s:.3}s KE/threshold={over_threshold:.1e} awake={awake}"));
                }
            }
            Progress::Bed(BedProgress::Saved(path)) => {
                if let Some(b) = self.bed.take() {
                    b.finish_and_clear();
                }
                eprintln!("settled bed cached at {}", path.display());
            }
            Progress::Blowing {
                done_s,
                total_s,
                awake,
            } => {
                let b = self
                    .bed
                    .get_or_insert_with(|| bar(1000, "plume on the bed"));
                b.set_position((1000.0 * done_s / total_s.max(1e-9)) as u64);
                b.set_message(format!("t={done_s:.3}s of {total_s:.3}s awake={awake}"));
                if done_s >= total_s {
                    b.finish_and_clear();
                    self.bed = None;
                }
            }
            Progress::Landing {
                time_s,
                horizon_s,
                levitated,
                awake,
                ..
            } => {
                let b = self.landing.get_or_insert_with(|| bar(1000, "landing"));
                b.set_position((1000.0 * time_s / horizon_s) as u64);
                b.set_message(format!(
                    "t={time_s:.3}s levitated={levitated} awake={awake}"
                ));
            }
        }
    }

    /// Clears the bars.
    pub fn finish(&mut self) {
        for b in [self.bed.take(), self.landing.take()].into_iter().flatten() {
            b.finish_and_clear();
        }
    }
}

/// Progress bars for a triaxial run.
pub struct TriaxialBars {
    bar: Option<ProgressBar>,
    quiet: bool,
    /// Put before each message (say, which run of a grid).
    pub prefix: String,
}

impl TriaxialBars {
    /// Bars that draw nothing when `quiet`.
    pub fn new(quiet: bool) -> Self {
        TriaxialBars {
            bar: None,
            quiet,
            prefix: String::new(),
        }
    }

    /// Shows one progress report of a triaxial run.
    pub fn update(&mut self, p: TriaxialProgress) {
        if self.quiet {
            return;
        }
        match p {
            TriaxialProgress::Cached(path) => {
                eprintln!("using the compacted specimen cached at {}", path.display());
            }
            TriaxialProgress::Stored(path) => {
                eprintln!("{}done before: {}", self.prefix, path.display());
            }
            TriaxialProgress::Compacting { height_m, target_m } => {
                let b = self
                    .bar
                    .get_or_insert_with(|| bar(1000, "compacting specimen"));
                b.set_message(format!(
                    "{}height {:.1} mm -> {:.1} mm",
                    self.prefix,
                    1e3 * height_m,
                    1e3 * target_m
                ));
                b.tick();
            }
            TriaxialProgress::Consolidating { sigma1_kpa } => {
                let b = self.bar.get_or_insert_with(|| bar(1000, "consolidating"));
                b.set_message(format!("{}sigma1 {sigma1_kpa:.1} kPa", self.prefix));
                b.tick();
            }
            TriaxialProgress::Shearing { strain, max_strain } => {
                if self.bar.as_ref().is_some_and(|b| b.length() != Some(1001)) {
                    self.finish();
                }
                let b = self.bar.get_or_insert_with(|| {
                    let b = bar(1001, "shearing");
                    b.set_length(1001);
                    b
                });
                b.set_position((1000.0 * strain / max_strain) as u64);
                b.set_message(format!("{}strain {:.2} %", self.prefix, 100.0 * strain));
            }
        }
    }

    /// Clears the bar.
    pub fn finish(&mut self) {
        if let Some(b) = self.bar.take() {
            b.finish_and_clear();
        }
    }
}
