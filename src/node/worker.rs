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

/// The job slot: a newer job replaces a pending one, so no stale work queues.
#[derive(Default)]
pub(super) struct Slot {
    pub(super) job: Option<Job>,
    pub(super) stop: bool,
}

pub(super) enum WorkerEvent {
    State(WorkerState),
    /// A DEM run starts for this job.
    Started(Job),
    Done(Job, Box<Result<crate::predict::Prediction, String>>, f64),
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
            let job = {
                let (lock, cv) = &*slot;
                let mut s = lock.lock().unwrap_or_else(|e| e.into_inner());
                while s.job.is_none() && !s.stop {
                    s = cv.wait(s).unwrap_or_else(|e| e.into_inner());
                }
                if s.stop {
                    return;
                }
                s.job.take()
            };
            let Some(job) = job else { continue };
            let _ = events.send(WorkerEvent::State(WorkerState::Predicting));
            let _ = events.send(WorkerEvent::Started(job.clone()));
            let t = Instant::now();
            let r = predictor
                .predict(&job.0.touchdown, &Overrides::default(), &mut |_| {})
                .map_err(|e| e.to_string());
            let wall = t.elapsed().as_secs_f64();
            let _ = events.send(WorkerEvent::Done(job, Box::new(r), wall));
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
