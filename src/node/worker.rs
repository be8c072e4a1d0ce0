//! The prediction worker: one thread that owns the predictor (the DEM runs on rayon inside
//! it) and takes one job at a time from a slot where a newer touchdown replaces a pending one.

use std::sync::{Arc, Condvar, Mutex};
use std::time::Instant;

use tokio::sync::mpsc;

use crate::config::LandingConfig;
use crate::predict::{Overrides, Predictor};
pub(super) use crate::ros::diagnostics::WorkerState;
use crate::ros::input::Candidate;

/// A DEM job: the touchdown, and a note for its message (why the DEM answers).
pub(super) type Job = (Candidate, String);

/// A what-if request of the `~/predict` service: answered to its caller, never published.
pub(super) type WhatIf = (ros2_client::RmwRequestId, Candidate);

/// The job slot: a newer job replaces a pending one, so no stale work queues. What-if requests
/// queue (each has a caller waiting) and go first.
#[derive(Default)]
pub(super) struct Slot {
    pub(super) job: Option<Job>,
    pub(super) what_if: std::collections::VecDeque<WhatIf>,
    pub(super) stop: bool,
}

/// What the worker takes next.
enum Work {
    Job(Job),
    WhatIf(WhatIf),
}

pub(super) enum WorkerEvent {
    State(WorkerState),
    /// A DEM run starts for this job.
    Started(Job),
    Done(Job, Box<Result<crate::predict::Prediction, String>>, f64),
    /// A what-if DEM run is done.
    WhatIfDone(WhatIf, Box<Result<crate::predict::Prediction, String>>, f64),
}

pub(super) fn spawn_worker(
    cfg: LandingConfig,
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
                while s.job.is_none() && s.what_if.is_empty() && !s.stop {
                    s = cv.wait(s).unwrap_or_else(|e| e.into_inner());
                }
                if s.stop {
                    return;
                }
                match s.what_if.pop_front() {
                    Some(w) => Work::WhatIf(w),
                    None => match s.job.take() {
                        Some(j) => Work::Job(j),
                        None => continue,
                    },
                }
            };
            let _ = events.send(WorkerEvent::State(WorkerState::Predicting));
            let touchdown = match &work {
                Work::Job(job) => {
                    let _ = events.send(WorkerEvent::Started(job.clone()));
                    job.0.touchdown
                }
                Work::WhatIf((_, c)) => c.touchdown,
            };
            let t = Instant::now();
            let r = predictor
                .predict(&touchdown, &Overrides::default(), &mut |_| {})
                .map_err(|e| e.to_string());
            let wall = t.elapsed().as_secs_f64();
            let _ = events.send(match work {
                Work::Job(job) => WorkerEvent::Done(job, Box::new(r), wall),
                Work::WhatIf(w) => WorkerEvent::WhatIfDone(w, Box::new(r), wall),
            });
            let _ = events.send(WorkerEvent::State(WorkerState::Idle));
        }
    })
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
