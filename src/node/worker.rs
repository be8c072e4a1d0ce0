//! The prediction worker: one thread that owns the predictor (the DEM runs on rayon inside
//! it) and takes one job at a time from a slot where a newer touchdown replaces a pending one.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::Instant;

use tokio::sync::mpsc;

use crate::config::LandingConfig;
use crate::plume::config::PlumeConfig;
use crate::predict::{Overrides, Predictor};
use crate::ros::blown::{DemAnswer, DemJob};
pub(super) use crate::ros::diagnostics::WorkerState;
use crate::ros::input::Candidate;

/// A DEM job: the touchdown, a note for its message, and on the blown-bed path the descent.
pub(super) type Job = DemJob;

/// A what-if request of the `~/predict` service: answered to its caller, never published.
pub(super) type WhatIf = (ros2_client::RmwRequestId, Candidate);

/// A goal of the `~/predict_touchdown` action: its touchdown, its cancel flag, and where its
/// feedback and end go (the goal's own task, [`super::action`]).
pub(super) struct Goal {
    pub(super) candidate: Candidate,
    pub(super) cancel: Arc<AtomicBool>,
    pub(super) updates: mpsc::UnboundedSender<super::action::GoalUpdate>,
}

/// The job slot: a newer job replaces a pending one, so no stale work queues. What-if requests
/// and action goals queue (each has a caller waiting) and go first.
#[derive(Default)]
pub(super) struct Slot {
    pub(super) job: Option<Job>,
    pub(super) what_if: std::collections::VecDeque<WhatIf>,
    pub(super) goals: std::collections::VecDeque<Goal>,
    pub(super) stop: bool,
}

/// What the worker takes next.
enum Work {
    Job(Job),
    WhatIf(WhatIf),
    Goal(Goal),
}

/// Feedback of a goal at most this often, s (a sample of the tiny test bed is milliseconds).
const FEEDBACK_EVERY_S: f64 = 0.1;

pub(super) enum WorkerEvent {
    State(WorkerState),
    /// A DEM run starts for this job.
    Started(Job),
    Done(Job, Box<Result<DemAnswer, String>>, f64),
    /// A what-if DEM run is done.
    WhatIfDone(WhatIf, Box<Result<crate::predict::Prediction, String>>, f64),
    /// An action goal's DEM run is done, failed or was cancelled.
    GoalDone(
        Goal,
        Box<Result<crate::predict::Prediction, crate::predict::PredictError>>,
        f64,
    ),
}

/// Starts the worker over the landing `cfg`; with `bed_plume` (the blown-bed path), a job with
/// a descent lands on the bed that plume has blown.
pub(super) fn spawn_worker(
    cfg: LandingConfig,
    bed_plume: Option<PlumeConfig>,
    frame_id: String,
    slot: Arc<(Mutex<Slot>, Condvar)>,
    events: mpsc::UnboundedSender<WorkerEvent>,
) -> std::thread::JoinHandle<()> {
    std::thread::spawn(move || {
        lower_priority();
        let _ = events.send(WorkerEvent::State(WorkerState::LoadingBed));
        let predictor = match Predictor::new(cfg, &mut |_| {}) {
            Ok(p) => p,
            Err(e) => {
                let _ = events.send(WorkerEvent::State(WorkerState::Failed(format!(
                    "settled bed: {e}"
                ))));
                return;
            }
        };
        let _ = events.send(WorkerEvent::State(WorkerState::Idle));
        loop {
            let work = {
                let (lock, cv) = &*slot;
                let mut s = lock.lock().unwrap_or_else(|e| e.into_inner());
                while s.job.is_none() && s.what_if.is_empty() && s.goals.is_empty() && !s.stop {
                    s = cv.wait(s).unwrap_or_else(|e| e.into_inner());
                }
                if s.stop {
                    return;
                }
                if let Some(w) = s.what_if.pop_front() {
                    Work::WhatIf(w)
                } else if let Some(g) = s.goals.pop_front() {
                    Work::Goal(g)
                } else if let Some(j) = s.job.take() {
                    Work::Job(j)
                } else {
                    continue;
                }
            };
            if let Work::Goal(g) = work {
                let _ = events.send(WorkerEvent::State(WorkerState::Predicting));
                let t = Instant::now();
                let r = run_goal(&predictor, &g, t);
                let _ = events.send(WorkerEvent::GoalDone(
                    g,
                    Box::new(r),
                    t.elapsed().as_secs_f64(),
                ));
                let _ = events.send(WorkerEvent::State(WorkerState::Idle));
                continue;
            }
            let _ = events.send(WorkerEvent::State(WorkerState::Predicting));
            let t = Instant::now();
            let _ = events.send(match work {
                Work::Job(job) => {
                    let _ = events.send(WorkerEvent::Started(job.clone()));
                    let r = job.run(&predictor, bed_plume.as_ref(), &frame_id, &mut |_| {});
                    WorkerEvent::Done(job, Box::new(r), t.elapsed().as_secs_f64())
                }
                Work::WhatIf(w) => {
                    let r = predictor
                        .predict(&w.1.touchdown, &Overrides::default(), &mut |_| {})
                        .map_err(|e| e.to_string());
                    WorkerEvent::WhatIfDone(w, Box::new(r), t.elapsed().as_secs_f64())
                }
                Work::Goal(_) => unreachable!("goals are run above"),
            });
            let _ = events.send(WorkerEvent::State(WorkerState::Idle));
        }
    })
}

/// Runs a goal's DEM prediction, sending its feedback as it goes; a set cancel flag stops it
/// at the end of the DEM step under way.
fn run_goal(
    predictor: &Predictor,
    g: &Goal,
    started: Instant,
) -> Result<crate::predict::Prediction, crate::predict::PredictError> {
    if g.cancel.load(Ordering::Relaxed) {
        return Err(crate::predict::PredictError::Cancelled { simulated_s: 0.0 });
    }
    let mut peak = 0u32;
    let mut last_s = f64::NEG_INFINITY;
    let mut progress = |p: crate::predict::Progress| {
        if let crate::predict::Progress::Landing {
            time_s,
            horizon_s,
            levitated,
            ..
        } = p
        {
            let levitated = u32::try_from(levitated).unwrap_or(u32::MAX);
            peak = peak.max(levitated);
            let wall = started.elapsed().as_secs_f64();
            if wall - last_s >= FEEDBACK_EVERY_S {
                last_s = wall;
                let _ = g.updates.send(super::action::GoalUpdate::Feedback(
                    crate::ros::msgs::PredictTouchdownFeedback {
                        simulated_time_s: time_s,
                        horizon_s,
                        levitated_count: levitated,
                        peak_levitated_count: peak,
                        wall_time_s: wall,
                    },
                ));
            }
        }
    };
    predictor.predict_until_cancelled(
        &g.candidate.touchdown,
        &Overrides::default(),
        &mut progress,
        Some(g.cancel.clone()),
    )
}

/// Nice value of the DEM worker (and of the engine's threads, which it starts and which inherit
/// it): a DEM run keeps every core busy for minutes, and must not delay the node's input
/// handling and atlas answers, which run at the default priority.
const WORKER_NICE: i32 = 10;

/// Lowers the calling thread's scheduling priority by [`WORKER_NICE`] (Linux keeps a nice
/// value per thread; elsewhere this does nothing). A refusal is logged, not fatal.
fn lower_priority() {
    #[cfg(target_os = "linux")]
    {
        // SAFETY: gettid and setpriority take and return plain integers.
        let r = unsafe {
            let tid = libc::gettid();
            libc::setpriority(libc::PRIO_PROCESS, tid as libc::id_t, WORKER_NICE)
        };
        if r != 0 {
            tracing::warn!(
                "could not lower the DEM worker's priority: {}",
                std::io::Error::last_os_error()
            );
        }
    }
}
