//! The contact law against closed-form results for a head-on collision of two equal spheres
//! (Lu et al. 2011, `docs/method.md#contact-law`; Schwager & Pöschel 2007 for the no-tension
//! dashpot).

mod common;
use common::*;
use lunar_dust::dem::contact::{
    contact_duration_tensile, restitution_no_tension, restitution_tensile,
};
use lunar_dust::dem::{BodyInit, NormalDashpot, Vec3};

/// Outcome of one head-on impact.
struct Impact {
    restitution: f64,
    contact_duration_s: f64,
    kinetic_energy_ratio: f64,
}

/// Two spheres approaching head-on along x at ±v0 from just apart; runs until they separate.
/// The result is averaged over eight starting gaps a fraction of a step apart, so that where in
/// a step the contact begins does not alias into the comparison.
fn head_on(beta: f64, mu: f64, dt_over_t0: f64, law: NormalDashpot) -> Impact {
    let runs: Vec<Impact> = (0..8)
        .map(|k| head_on_once(beta, mu, dt_over_t0, law, k as f64 / 8.0))
        .collect();
    let mean = |f: &dyn Fn(&Impact) -> f64| runs.iter().map(f).sum::<f64>() / runs.len() as f64;
    Impact {
        restitution: mean(&|r| r.restitution),
        contact_duration_s: mean(&|r| r.contact_duration_s),
        kinetic_energy_ratio: mean(&|r| r.kinetic_energy_ratio),
    }
}

fn head_on_once(beta: f64, mu: f64, dt_over_t0: f64, law: NormalDashpot, phase: f64) -> Impact {
    let mut w = world(dt_over_t0, Vec3::zeros(), law);
    let m = w.add_material(material(beta, 0.0, mu)).unwrap();
    let v0 = 0.05;
    let t0 = (sphere_mass() / KN).sqrt();
    // Half the approach distance per step times (1 + phase): the contact begins `phase` of a
    // step later than with the plain gap.
    let gap = 1e-7 + phase * v0 * dt_over_t0 * t0;
    let mut a = BodyInit::at(Vec3::new(-R - gap, 0.0, 0.0));
    a.velocity_mps = Vec3::new(v0, 0.0, 0.0);
    let mut b = BodyInit::at(Vec3::new(R + gap, 0.0, 0.0));
    b.velocity_mps = Vec3::new(-v0, 0.0, 0.0);
    let ia = w.add_sphere(R, m, a).unwrap();
    let ib = w.add_sphere(R, m, b).unwrap();
    w.prepare().unwrap();
    let dt = w.dt_s();
    let ke0 = w.kinetic_energy().0;
    let mut touching_steps = 0u64;
    let mut touched = false;
    for _ in 0..10_000_000u64 {
        w.step().unwrap();
        let d = (w.position(ia) - w.position(ib)).norm();
        if d < 2.0 * R {
            touching_steps += 1;
            touched = true;
        } else if touched {
            break;
        }
    }
    assert!(touched, "the spheres never met");
    let v_rel = (w.velocity(ia) - w.velocity(ib)).x;
    Impact {
        restitution: v_rel / (-2.0 * v0),
        contact_duration_s: touching_steps as f64 * dt,
        kinetic_energy_ratio: w.kinetic_energy().0 / ke0,
    }
}

#[test]
fn restitution_no_tension_matches_schwager_poschel_within_2_percent() {
    for beta in [0.1, 0.3, 0.7] {
        let e = head_on(beta, 0.0, 0.01, NormalDashpot::NoTension).restitution;
        let exact = restitution_no_tension(beta);
        let err = (e - exact).abs() / exact;
        println!(
            "beta = {beta}: e = {e:.5}, closed form {exact:.5}, error {:.3} %",
            100.0 * err
        );
        assert!(err < 0.02, "beta = {beta}: e = {e}, expected {exact}");
    }
    // The closed form itself, at the paper's damping ratio.
    assert!((restitution_no_tension(0.7) - 0.2103).abs() < 5e-4);
}

/// The tensile variant's restitution at β = 0.7 is small (0.046), so the half-step lag of the
/// dashpot velocity weighs more in relative terms: at 0.01·sqrt(m/kn) the error is 3.0 %, at
/// 0.005·sqrt(m/kn) 1.5 % (first order in the step). The test uses the latter.
#[test]
fn restitution_and_duration_of_the_tensile_dashpot_within_2_percent() {
    let m_eff = sphere_mass() / 2.0;
    for beta in [0.1, 0.3, 0.7] {
        let r = head_on(beta, 0.0, 0.005, NormalDashpot::Tensile);
        let e_exact = restitution_tensile(beta);
        let tc_exact = contact_duration_tensile(KN, m_eff, beta);
        let e_err = (r.restitution - e_exact).abs() / e_exact;
        let tc_err = (r.contact_duration_s - tc_exact).abs() / tc_exact;
        println!(
            "beta = {beta}: e = {:.5} (exact {e_exact:.5}, {:.2} %), t_c = {:.4e} s (exact {tc_exact:.4e}, {:.2} %)",
            r.restitution,
            100.0 * e_err,
            r.contact_duration_s,
            100.0 * tc_err
        );
        assert!(
            e_err < 0.02,
            "beta = {beta}: e = {}, expected {e_exact}",
            r.restitution
        );
        assert!(
            tc_err < 0.02,
            "beta = {beta}: duration {}, expected {tc_exact}",
            r.contact_duration_s
        );
    }
    assert!((restitution_tensile(0.7) - 0.0460).abs() < 5e-4);
}

#[test]
fn restitution_converges_as_the_step_shrinks() {
    // The default step of this material, as a fraction of sqrt(m/kn).
    let mut w = world(0.01, Vec3::zeros(), NormalDashpot::NoTension);
    let mat = w.add_material(material(0.7, 0.0, 0.0)).unwrap();
    w.add_sphere(R, mat, BodyInit::at(Vec3::zeros())).unwrap();
    let t0 = (sphere_mass() / KN).sqrt();
    let default_frac = w.estimate_time_step().default_s / t0;
    let exact = restitution_no_tension(0.7);
    let mut errors = Vec::new();
    println!("dt/sqrt(m/kn)   e        error");
    for frac in [0.005, 0.01, 0.02, 0.05, 0.1, default_frac] {
        let e = head_on(0.7, 0.0, frac, NormalDashpot::NoTension).restitution;
        let err = (e - exact).abs() / exact;
        println!("{frac:>12.4}  {e:.5}  {:>6.2} %", 100.0 * err);
        errors.push((frac, err));
    }
    // The error shrinks with the step, to under 1 % at the finest; at the default step the
    // restitution is still within 10 % of the closed form.
    assert!(
        errors[0].1 < errors[3].1 && errors[1].1 < errors[4].1,
        "{errors:?}"
    );
    assert!(errors[0].1 < 0.01, "{errors:?}");
    assert!(errors.last().unwrap().1 < 0.10, "{errors:?}");
}

#[test]
fn undamped_frictionless_impact_conserves_kinetic_energy() {
    let r = head_on(0.0, 0.0, 0.01, NormalDashpot::NoTension);
    println!("KE after / before = {:.8}", r.kinetic_energy_ratio);
    assert!(
        (r.kinetic_energy_ratio - 1.0).abs() < 1e-3,
        "{}",
        r.kinetic_energy_ratio
    );
    assert!((r.restitution - 1.0).abs() < 1e-3);
}

/// A sphere launched sliding without spin on a floor: Coulomb friction decelerates it at μ·g
/// and spins it up until it rolls without slip at 5/7 of its launch speed (solid sphere,
/// I = 2/5·m·r²), reached at t* = 2·v0 / (7·μ·g).
#[test]
fn sliding_sphere_decelerates_at_mu_g_then_rolls_at_five_sevenths() {
    let g = 1.62;
    let mu = 0.3;
    let mut w = world(0.05, Vec3::new(0.0, 0.0, -g), NormalDashpot::NoTension);
    let mat = w.add_material(material(0.7, 0.7, mu)).unwrap();
    w.add_wall(lunar_dust::dem::Wall::plane(
        "floor",
        Vec3::zeros(),
        Vec3::z(),
        mat,
    ))
    .unwrap();
    // Start at the static overlap m·g/kn so the normal force is m·g from the first step.
    let m = sphere_mass();
    let v0 = 0.02;
    let mut init = BodyInit::at(Vec3::new(0.0, 0.0, R - m * g / KN));
    init.velocity_mps = Vec3::new(v0, 0.0, 0.0);
    let s = w.add_sphere(R, mat, init).unwrap();
    w.prepare().unwrap();
    let dt = w.dt_s();
    let t_roll = 2.0 * v0 / (7.0 * mu * g);
    // Sliding phase: at half of t*, v = v0 − μ·g·t.
    let n_half = (0.5 * t_roll / dt) as u64;
    w.run(n_half).unwrap();
    let t = w.time_s();
    let v_expected = v0 - mu * g * t;
    let v = w.velocity(s).x;
    println!("t = {t:.4} s: v = {v:.6} m/s, v0 - mu g t = {v_expected:.6} m/s");
    assert!(
        (v - v_expected).abs() < 1e-3 * v0,
        "sliding: v = {v}, expected {v_expected}"
    );
    // Rolling phase: well after t*, v = 5/7·v0 and ω·r = v.
    w.run((1.5 * t_roll / dt) as u64).unwrap();
    let v = w.velocity(s).x;
    let spin = w.angular_velocity(s).y * R;
    println!(
        "after {:.4} s: v = {v:.6} m/s (5/7 v0 = {:.6}), omega r = {spin:.6}",
        w.time_s(),
        5.0 / 7.0 * v0
    );
    assert!((v - 5.0 / 7.0 * v0).abs() < 5e-3 * v0, "rolling speed {v}");
    assert!(
        (spin - v).abs() < 5e-3 * v0,
        "no slip: omega r = {spin}, v = {v}"
    );
}

/// Before it touches anything, a thrown sphere follows the free-flight parabola
/// x(t) = x0 + v0·t + g·t²/2: velocity Verlet is exact for a constant force.
#[test]
fn thrown_sphere_follows_the_free_flight_parabola_until_contact() {
    let g = Vec3::new(0.0, 0.0, -1.62);
    let mut w = world(0.1, g, NormalDashpot::NoTension);
    let mat = w.add_material(material(0.7, 0.0, 0.3)).unwrap();
    w.add_wall(lunar_dust::dem::Wall::plane(
        "floor",
        Vec3::zeros(),
        Vec3::z(),
        mat,
    ))
    .unwrap();
    let x0 = Vec3::new(0.0, 0.0, 0.01);
    let v0 = Vec3::new(0.03, -0.01, 0.05);
    let mut init = BodyInit::at(x0);
    init.velocity_mps = v0;
    let s = w.add_sphere(R, mat, init).unwrap();
    w.prepare().unwrap();
    let mut worst: f64 = 0.0;
    let mut steps = 0;
    loop {
        w.step().unwrap();
        let t = w.time_s();
        let exact = x0 + v0 * t + g * (0.5 * t * t);
        let x = w.position(s);
        if x.z - R <= 0.0 {
            break;
        }
        worst = worst.max((x - exact).norm());
        let v_exact = v0 + g * t;
        assert!(
            (w.velocity(s) - v_exact).norm() < 1e-12,
            "velocity off the parabola at t = {t}"
        );
        steps += 1;
    }
    println!("{steps} steps of free flight, largest position error {worst:.3e} m");
    assert!(steps > 1000);
    assert!(
        worst < 1e-12,
        "largest deviation from the parabola {worst} m"
    );
}
