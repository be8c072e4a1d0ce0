//! A dense bed of clumps settles to rest at the default step with βn = βs = 0.7: the proof that
//! the default step is stable where it matters (many contacts per body, heavy damping).

mod common;
use common::*;

#[test]
fn box_of_clumps_settles_to_rest_at_the_default_step() {
    let mut w = settling_box(2000);
    let est = w.step_estimate().unwrap().clone();
    println!(
        "{} clumps, {} spheres; dt = {:.3e} s (stable bound {:.3e} s: {}; critical {:.3e} s: {})",
        w.body_count(),
        w.sphere_count(),
        w.dt_s(),
        est.stable_bound_s,
        est.bound_mode,
        est.critical_s,
        est.critical_mode
    );
    assert_eq!(w.body_count(), 2000);
    let pe0 = w.potential_energy();
    let top0 = w.bodies().com.iter().map(|x| x.z).fold(0.0, f64::max);
    let mut ratio = f64::INFINITY;
    let check_every = (0.05 / w.dt_s()) as u64;
    let max_steps = (3.0 / w.dt_s()) as u64;
    let steps = w
        .run_until(max_steps, check_every, |w| {
            let (t, r) = w.kinetic_energy();
            let released = pe0 - w.potential_energy();
            ratio = (t + r) / released;
            ratio < 1e-6
        })
        .unwrap();
    let released = pe0 - w.potential_energy();
    println!(
        "settled after {steps} steps ({:.2} s): KE / PE released = {ratio:.2e}, PE released {released:.3e} J",
        w.time_s()
    );
    assert!(
        ratio < 1e-6,
        "still moving after {:.2} s: KE/PE = {ratio}",
        w.time_s()
    );
    assert!(released > 0.0);
    // Nobody left the box, nothing is NaN, and the bed is lower than the loose stack was.
    let eps = 1e-3;
    for (b, x) in w.bodies().com.iter().enumerate() {
        assert!(x.iter().all(|c| c.is_finite()), "body {b} is not finite");
        assert!(
            x.x > -eps
                && x.x < BOX + eps
                && x.y > -eps
                && x.y < BOX + eps
                && x.z > 0.0
                && x.z < top0,
            "body {b} escaped: {x:?}"
        );
    }
    for s in 0..w.sphere_count() {
        let k = w.spheres().kin[s];
        assert!(
            k.pos.z - k.radius > -0.05 * k.radius,
            "sphere {s} sank through the floor"
        );
    }
    // Grains rest on each other, not inside each other: the bed's solid fraction (solid volume
    // over the volume below the mean height of the top layer) is that of a loose random pack.
    let solid: f64 = w.bodies().mass.iter().sum::<f64>() / RHO;
    let mut tops: Vec<f64> = (0..w.sphere_count())
        .map(|s| w.spheres().kin[s].pos.z + w.spheres().kin[s].radius)
        .collect();
    tops.sort_by(f64::total_cmp);
    let height = tops[tops.len() * 98 / 100];
    let fraction = solid / (BOX * BOX * height);
    println!(
        "bed height {height:.4} m, solid fraction {fraction:.3}, {} touching pairs",
        w.touching_pairs()
    );
    assert!(
        (0.35..0.72).contains(&fraction),
        "solid fraction {fraction}"
    );
    assert!(
        w.touching_pairs() > w.body_count(),
        "too few contacts for a stacked bed"
    );
}
