//! The prediction worker: one thread that owns the predictor (the DEM runs on rayon inside
//! it) and takes one job at a time from a slot where a newer touchdown replaces a pending one.

use std::sync::{Arc, Condvar, Mutex};
use std::time::Instant;

use tokio::sync::mpsc;

use crate::config::LandingConfig;
use crate::predict::{Overrides, Predictor};
use crate::ros::input::Candidate;

/// What the worker is doing.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum WorkerState {
    LoadingBed,
    Idle,
    Predicting,
    Failed(String),
}

/// The job slot: a newer job replaces a pending one, so no stale work queues.
#[derive(Default)]
pub(super) struct Slot {
    pub(super) job: Option<Candidate>,
    pub(super) stop: bool,
}

pub(super) enum WorkerEvent {
    State(WorkerState),
    Done(
        Candidate,
        Box<Result<crate::predict::Prediction, String>>,
        f64,
    ),
}

pub(super) fn spawn_worker(
    cfg: LandingConfig,
    slot: Arc<(Mutex<Slot>, Condvar)>,
    events: mpsc::UnboundedSender<WorkerEvent>,
) -> std::thread::JoinHandle<()> {
    std::thread::spawn(move || {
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
            let t = Instant::now();
            let r = predictor
                .predict(&job.touchdown, &Overrides::default(), &mut |_| {})
                .map_err(|e| e.to_string());
            let wall = t.elapsed().as_secs_f64();
            let _ = events.send(WorkerEvent::Done(job, Box::new(r), wall));
            let _ = events.send(WorkerEvent::State(WorkerState::Idle));
        }
    })
}
