//! Mass properties of clumps: the union of their spheres, overlaps counted once.

use lunar_dust::dem::Vec3;
use lunar_dust::dem::shape::{ScaledClump, ShapeLibrary, TEMPLATE_COLUMNS, union_mass_properties};
use rand::{Rng, SeedableRng};
use std::f64::consts::PI;

#[test]
fn single_sphere_is_exact() {
    let (r, rho) = (1.3e-3, 2770.0);
    let c = ScaledClump::sphere(r, rho);
    let m = rho * 4.0 / 3.0 * PI * r.powi(3);
    assert_eq!(c.mass_kg, m);
    assert_eq!(c.principal_inertia_kg_m2, Vec3::repeat(0.4 * m * r * r));
    let u = union_mass_properties(&[(Vec3::new(1.0, 2.0, 3.0), r)], 64);
    assert_eq!(u.volume, 4.0 / 3.0 * PI * r.powi(3));
    assert_eq!(u.centroid, Vec3::new(1.0, 2.0, 3.0));
}

/// Volume of a spherical cap of height h on a sphere of radius r, and the distance of its
/// centroid from the sphere's centre.
fn cap(r: f64, h: f64) -> (f64, f64) {
    let v = PI * h * h * (3.0 * r - h) / 3.0;
    let z = 3.0 * (2.0 * r - h).powi(2) / (4.0 * (3.0 * r - h));
    (v, z)
}

#[test]
fn two_overlapping_spheres_match_the_lens_closed_form() {
    let (r1, r2, d) = (1.0, 0.7, 1.1);
    // Plane of the intersection circle, from sphere 1's centre.
    let xp = (d * d - r2 * r2 + r1 * r1) / (2.0 * d);
    let (v1cap, z1) = cap(r1, r1 - xp);
    let (v2cap, z2) = cap(r2, r2 - (d - xp));
    let lens = v1cap + v2cap;
    let lens_closed = PI
        * (r1 + r2 - d).powi(2)
        * (d * d + 2.0 * d * r2 - 3.0 * r2 * r2 + 2.0 * d * r1 + 6.0 * r1 * r2 - 3.0 * r1 * r1)
        / (12.0 * d);
    assert!(
        (lens - lens_closed).abs() < 1e-12,
        "cap sum {lens} vs lens formula {lens_closed}"
    );
    let (v1, v2) = (4.0 / 3.0 * PI * r1.powi(3), 4.0 / 3.0 * PI * r2.powi(3));
    let volume = v1 + v2 - lens;
    // Union centroid on the axis: spheres minus the lens counted twice.
    let lens_moment = v1cap * z1 + v2cap * (d - z2);
    let centroid = (v2 * d - lens_moment) / volume;
    let u = union_mass_properties(
        &[(Vec3::zeros(), r1), (Vec3::new(d, 0.0, 0.0), r2)],
        TEMPLATE_COLUMNS,
    );
    let ev = (u.volume - volume).abs() / volume;
    let ec = (u.centroid.x - centroid).abs() / d;
    println!(
        "volume {:.8} vs {volume:.8} ({ev:.2e}), centroid {:.8} vs {centroid:.8} ({ec:.2e})",
        u.volume, u.centroid.x
    );
    assert!(ev < 1e-5, "volume error {ev}");
    assert!(ec < 1e-5, "centroid error {ec}");
    assert!(u.centroid.y.abs() < 1e-12 && u.centroid.z.abs() < 1e-12);
    // Summing the spheres would be wrong by the lens: make sure the test can tell.
    assert!((v1 + v2 - volume) / volume > 0.05);
}

#[test]
fn elongated_template_inertia_matches_monte_carlo_within_1_percent() {
    let lib = ShapeLibrary::paper();
    let t = lib.get("elongated").expect("elongated template");
    let unit = t.unit_shape().unwrap();
    // Monte Carlo over the bounding box of the normalised template, in the template frame.
    let base = Vec3::from(t.spheres[0].center);
    let r1 = t
        .spheres
        .iter()
        .map(|s| (Vec3::from(s.center) - base).norm() + s.radius)
        .fold(0.0, f64::max);
    let spheres: Vec<(Vec3, f64)> = t
        .spheres
        .iter()
        .map(|s| ((Vec3::from(s.center) - base) / r1, s.radius / r1))
        .collect();
    let (mut lo, mut hi) = (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY));
    for (c, r) in &spheres {
        lo = lo.inf(&(c - Vec3::repeat(*r)));
        hi = hi.sup(&(c + Vec3::repeat(*r)));
    }
    let box_v = (hi - lo).product();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let n = 4_000_000;
    let (mut hits, mut m1, mut m2) = (0u64, Vec3::zeros(), nalgebra::Matrix3::<f64>::zeros());
    for _ in 0..n {
        let p = Vec3::new(
            rng.random_range(lo.x..hi.x),
            rng.random_range(lo.y..hi.y),
            rng.random_range(lo.z..hi.z),
        );
        if spheres.iter().any(|(c, r)| (p - c).norm_squared() < r * r) {
            hits += 1;
            m1 += p;
            m2 += p * p.transpose();
        }
    }
    let vol = box_v * hits as f64 / n as f64;
    let c = m1 / hits as f64;
    let second = m2 / hits as f64 - c * c.transpose();
    let inertia = (nalgebra::Matrix3::identity() * second.trace() - second) * vol;
    let mut mc: Vec<f64> = inertia.symmetric_eigenvalues().iter().copied().collect();
    mc.sort_by(f64::total_cmp);
    let ours = unit.principal_inertia_per_density;
    println!("volume {:.5} vs MC {vol:.5}", unit.volume);
    for k in 0..3 {
        let err = (ours[k] - mc[k]).abs() / mc[k];
        println!(
            "I{k}: {:.6} vs MC {:.6} ({:.3} %)",
            ours[k],
            mc[k],
            100.0 * err
        );
        assert!(
            err < 0.01,
            "principal moment {k}: {} vs Monte Carlo {}",
            ours[k],
            mc[k]
        );
    }
    assert!((unit.volume - vol).abs() / vol < 0.01);
    // The elongated shape is a prolate rod: one small, two equal large moments.
    assert!(ours[0] < 0.6 * ours[1] && (ours[1] - ours[2]).abs() < 1e-3 * ours[2]);
}

#[test]
fn every_paper_template_is_normalised_and_has_a_valid_frame() {
    let lib = ShapeLibrary::paper();
    let names: Vec<&str> = lib.shapes.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(
        names,
        ["angular", "sub-angular", "elongated", "sub-rounded"]
    );
    for t in &lib.shapes {
        let u = t.unit_shape().unwrap();
        // Centred on the centre of mass: the volume-weighted mean of the offsets is not zero in
        // general (overlaps), but the body frame is principal and the moments positive.
        assert!(
            u.principal_inertia_per_density.iter().all(|&i| i > 0.0),
            "{}",
            t.name
        );
        assert!(
            u.bounding_radius > 0.5 && u.bounding_radius < 1.5,
            "{}",
            t.name
        );
        assert!(
            u.volume < 4.0 / 3.0 * PI,
            "{}: a clump fits in its circumscribed sphere",
            t.name
        );
    }
}
