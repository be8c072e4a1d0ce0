//! The same input gives the same bits, whatever the thread count and however the steps are
//! grouped into calls.

mod common;
use common::*;
use lunar_dust::dem::{Vec3, World};

/// 1000 steps of the settling run, once the lower layers have landed and touch (shared prefix
/// of 20 000 steps, then 1000 steps on one and on two threads).
#[test]
fn one_and_two_threads_give_bit_identical_settling() {
    let mut base = settling_box(2000);
    base.run(20000).unwrap();
    let bytes = base.checkpoint_bytes(0).unwrap();
    let mut one = World::from_checkpoint_bytes(&bytes, None, "memory").unwrap();
    one.set_threads(1).unwrap();
    one.run(1000).unwrap();
    let mut two = World::from_checkpoint_bytes(&bytes, None, "memory").unwrap();
    two.set_threads(2).unwrap();
    two.run(1000).unwrap();
    let (a, b) = (common::snapshot(&one), common::snapshot(&two));
    assert_eq!(a.len(), b.len());
    let differing = a.iter().zip(&b).filter(|(x, y)| x != y).count();
    assert_eq!(
        differing,
        0,
        "{differing} of {} state words differ between 1 and 2 threads",
        a.len()
    );
    // The run did something: grains fell and touched.
    let moved = one.bodies().vel.iter().filter(|v| v.norm() > 0.0).count();
    assert!(moved > 1900, "only {moved} bodies moved");
    assert!(
        one.touching_pairs() > 200,
        "too few contacts: {}",
        one.touching_pairs()
    );
}

#[test]
fn stepping_one_at_a_time_equals_one_long_run() {
    let mut a = settling_box(300);
    let mut b = settling_box(300);
    a.run(400).unwrap();
    for _ in 0..400 {
        b.step().unwrap();
    }
    assert_eq!(common::snapshot(&a), common::snapshot(&b));
    assert_eq!(a.time_s(), b.time_s());
    assert!(a.bodies().vel.iter().any(|v| *v != Vec3::zeros()));
}

/// Loose spheres (the free-sphere loop of a run's inner steps) against the same world stepped
/// one step at a time (the general body path of a run's first and last step): a jittered
/// lattice of 400 touching spheres in a closed box whose floor rises, some of them bonded into
/// chains, one with an applied force. Every state word must agree, bit for bit.
#[test]
fn loose_spheres_in_a_long_run_equal_single_steps() {
    use lunar_dust::dem::{BodyId, BodyInit, BondParams, Wall};
    let build = |bonded: bool| {
        let mut w = World::new(lunar_dust::dem::WorldParams::default()).unwrap();
        let mat = w.add_material(material(0.7, 0.3, 0.3)).unwrap();
        // A closed box the lattice just fills, so that its contacts persist.
        let hi = Vec3::new(
            2e-3 + 9.0 * 1.99e-3,
            2e-3 + 9.0 * 1.99e-3,
            1.99e-3 + 3.0 * 1.99e-3,
        );
        for wall in Wall::container(Vec3::zeros(), hi, false, mat) {
            w.add_wall(wall).unwrap();
        }
        let mut ids: Vec<BodyId> = Vec::new();
        for i in 0..400 {
            let (x, y, z) = ((i % 10) as f64, ((i / 10) % 10) as f64, (i / 100) as f64);
            // Neighbours overlap by 10-22 µm: the lattice pushes itself apart at once.
            let jitter = ((i * 7919) % 13) as f64 * 1e-6;
            let mut init = BodyInit::at(Vec3::new(
                1e-3 + 1.99e-3 * x + jitter,
                1e-3 + 1.99e-3 * y,
                0.995e-3 + 1.99e-3 * z,
            ));
            init.velocity_mps = Vec3::new(0.01 * jitter / 1e-6, -0.02, -0.05);
            ids.push(w.add_sphere(R, mat, init).unwrap());
        }
        if bonded {
            for i in (0..40).step_by(2) {
                let p = BondParams {
                    normal_stiffness_n_per_m: 1e4,
                    shear_stiffness_n_per_m: 1e4,
                    damping_ratio: 0.5,
                };
                w.add_bond(ids[i], ids[i + 1], p).unwrap();
            }
        }
        w.set_applied_force(ids[123], Vec3::new(1e-5, 0.0, 2e-5))
            .unwrap();
        // The floor (the container's first wall) rises slowly.
        w.set_wall_velocity(0, Vec3::new(0.0, 0.0, 0.01)).unwrap();
        w
    };
    for bonded in [false, true] {
        let (mut a, mut b) = (build(bonded), build(bonded));
        a.run(600).unwrap();
        for _ in 0..600 {
            b.step().unwrap();
        }
        assert_eq!(
            common::snapshot(&a),
            common::snapshot(&b),
            "bonded: {bonded}"
        );
        assert!(
            a.touching_pairs() > 100,
            "too few contacts: {}",
            a.touching_pairs()
        );
        assert!(a.touching_wall_pairs() > 50, "{}", a.touching_wall_pairs());
    }
}

/// The travel bound that lets the body pass skip most rebuild-trigger checks changes nothing.
/// A bed of loose spheres at rest (where the bound rules the checks out); then one sphere in
/// twenty shaken sideways at 1 m/s, the direction reversed every 20 steps, so that their path
/// soon exceeds half the skin while they stay near where the lists were built (the bound
/// fails, and a rebuild called on it would come too early: measured, see below); then the
/// same spheres thrown up at 5 m/s, so that the exact check must call rebuilds. The same bits
/// and the same rebuilds as checking every sphere every step.
#[test]
fn rebuild_trigger_bound_changes_nothing() {
    let run = |exact: bool| {
        let mut w = lunar_dust::bench::settle_world(2000).unwrap();
        w.debug_exact_rebuild_trigger(exact);
        w.run(300).unwrap();
        let set = |w: &mut World, v: Vec3| {
            for i in (0..2000).step_by(20) {
                let id = w.bodies().id[i];
                w.set_velocity(id, v).unwrap();
            }
        };
        let rebuilds = |w: &World| w.counters().rebuilds;
        let quiet = rebuilds(&w);
        for k in 0..10 {
            let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
            set(&mut w, Vec3::new(sign, 0.0, 0.0));
            w.run(20).unwrap();
        }
        let shaken = rebuilds(&w);
        set(&mut w, Vec3::new(0.1, -0.2, 5.0));
        w.run(600).unwrap();
        (common::snapshot(&w), [quiet, shaken, rebuilds(&w)])
    };
    let (bound, exact) = (run(false), run(true));
    assert_eq!(bound.1, exact.1, "rebuilds at rest, shaken, thrown");
    // (A rebuild called on the bound, skipping regardless, gave 5 rebuilds by the end of the
    // shaking instead of 3: the equality above is what catches it.)
    let [_, shaken, thrown] = exact.1;
    assert!(
        thrown >= shaken + 2,
        "the thrown spheres should call rebuilds: {:?}",
        exact.1
    );
    let differing = bound.0.iter().zip(&exact.0).filter(|(x, y)| x != y).count();
    assert_eq!(differing, 0, "{differing} state words differ");
}

/// An interrupt flag ends a run after the step under way, leaving the world as a run of that
/// many steps would (so an abandoned prediction is a consistent world); a flag that stays
/// false changes nothing.
#[test]
fn an_interrupted_run_ends_as_a_shorter_run() {
    use std::sync::Arc;
    use std::sync::atomic::AtomicBool;
    let mut a = settling_box(300);
    let mut b = settling_box(300);
    let mut c = settling_box(300);
    a.run(120).unwrap();
    let flag = Arc::new(AtomicBool::new(false));
    b.set_interrupt(Some(flag.clone()));
    b.run(100).unwrap();
    flag.store(true, std::sync::atomic::Ordering::Relaxed);
    let e = b.run(1000).unwrap_err();
    assert!(
        matches!(e, lunar_dust::dem::DemError::Interrupted { step: 101, .. }),
        "{e}"
    );
    c.run(101).unwrap();
    assert_eq!(
        common::snapshot(&b),
        common::snapshot(&c),
        "interrupted = 101 steps"
    );
    flag.store(false, std::sync::atomic::Ordering::Relaxed);
    b.run(19).unwrap();
    assert_eq!(
        common::snapshot(&a),
        common::snapshot(&b),
        "an unset flag changes nothing"
    );
}
