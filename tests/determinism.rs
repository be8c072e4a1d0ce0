//! The same input gives the same bits, whatever the thread count and however the steps are
//! grouped into calls.

mod common;
use common::*;
use lunar_dust::dem::{Vec3, World};

fn snapshot(w: &World) -> Vec<u64> {
    let b = w.bodies();
    let mut out = Vec::new();
    for i in 0..w.body_count() {
        for v in [b.com[i], b.vel[i], b.ang_mom[i]] {
            out.extend(v.iter().map(|c| c.to_bits()));
        }
        out.extend(b.orient[i].coords.iter().map(|c| c.to_bits()));
    }
    out
}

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
    let (a, b) = (snapshot(&one), snapshot(&two));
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
    assert_eq!(snapshot(&a), snapshot(&b));
    assert_eq!(a.time_s(), b.time_s());
    assert!(a.bodies().vel.iter().any(|v| *v != Vec3::zeros()));
}
